"""Marker tracking on synthetic frames: what a user sees is whether each dot is followed."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from paperviz.errors import FrameError, InvalidParameter
from paperviz.vision.tracking.acquire import acquire, acquire_edges
from paperviz.vision.tracking.baseline import ConnectedComponentsTracker
from paperviz.vision.tracking.order import order_along_line
from paperviz.vision.tracking.self_window import SelfWindowTracker
from paperviz.vision.tracking.settings import TrackerSettings, check_frame

PAPER, BACKGROUND, DOT = 200, 40, 25
PAPER_BOX = (100, 100, 700, 500)  # u0, v0, u1, v1: the bright sheet
RADIUS = 7.0
BASE = np.array([[220.3, 300.6], [340.8, 292.1], [460.2, 291.7], [580.5, 301.4]])


def render(
    dots: np.ndarray,
    radius: float = RADIUS,
    hidden: tuple[int, ...] = (),
    paper_box: tuple[int, int, int, int] = PAPER_BOX,
) -> np.ndarray:
    """An 800×600 frame: a bright sheet on a dark background with anti-aliased dark dots.

    Dots are drawn analytically (pixel coverage falls linearly over the one pixel around
    the rim), so the true centre of each is exactly its given (u, v); a dot may be partly
    or wholly off the frame. A hidden dot is painted over with the paper grey.
    """
    img = np.full((600, 800), float(BACKGROUND))
    u0, v0, u1, v1 = paper_box
    img[v0:v1, u0:u1] = PAPER
    for k, (u, v) in enumerate(np.asarray(dots, dtype=float)):
        x0, x1 = max(int(u - radius) - 2, 0), min(int(u + radius) + 3, 800)
        y0, y1 = max(int(v - radius) - 2, 0), min(int(v + radius) + 3, 600)
        if x1 <= x0 or y1 <= y0:
            continue
        yy, xx = np.mgrid[y0:y1, x0:x1]
        cover = np.clip(radius + 0.5 - np.hypot(xx - u, yy - v), 0.0, 1.0)
        patch = img[y0:y1, x0:x1]
        patch[:] = patch * (1.0 - cover) + DOT * cover
        if k in hidden:
            patch[:] = PAPER
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def moving_dots(frame: int) -> np.ndarray:
    """4 dots drifting and flexing by up to ≈2.5 px per frame (a 100-frame cycle)."""
    phase = 2 * np.pi * frame / 100
    shift = np.array([40 * np.sin(phase), 20 * np.sin(2 * phase + 0.3)])
    flex = 6 * np.sin(phase) * np.array([0.0, 1.0, 1.0, 0.0])  # the middle dots bow
    dots = BASE + shift
    dots[:, 1] += flex
    return dots


def errors(result, truth: np.ndarray) -> np.ndarray:
    return np.linalg.norm(result.uv - truth, axis=1)


# --- frames the tracker must refuse ----------------------------------------------------


@pytest.mark.parametrize(
    ("frame", "words"),
    [
        (np.zeros((600, 800), np.float32), "float32"),
        (np.zeros((600, 800), np.uint16), "uint16"),
        (np.zeros((600, 800, 3), np.uint8), "3-D"),
        (np.zeros((480, 640), np.uint8), "(480, 640)"),
        (np.zeros((0, 800), np.uint8), "empty"),
        (np.zeros((0,), np.uint8), "empty"),
        (np.zeros(800, np.uint8), "1-D"),
        ([[0] * 800] * 600, "list"),
    ],
    ids=["float32", "uint16", "rgb", "wrong-size", "empty-2d", "empty-1d", "1d", "list"],
)
def test_bad_frames_raise_frame_error_saying_what_is_wrong(frame, words):
    for call in (
        lambda: check_frame(frame),
        lambda: SelfWindowTracker(BASE).update(frame),
        lambda: ConnectedComponentsTracker(BASE).update(frame),
        lambda: acquire(frame, 4),
    ):
        with pytest.raises(FrameError, match="bad frame") as err:
            call()
        assert words in str(err.value)
        assert "expected" in str(err.value)


def test_a_non_contiguous_frame_is_copied_not_refused():
    big = np.ascontiguousarray(render(BASE).T).T  # same pixels, Fortran order
    assert not big.flags.c_contiguous
    frame = check_frame(big)
    assert frame.flags.c_contiguous and np.array_equal(frame, big)
    assert SelfWindowTracker(BASE).update(big).all_found


def test_frames_of_another_camera_size_work_when_configured():
    settings = TrackerSettings(frame_shape=(480, 640))
    frame = render(BASE)[:480, :640].copy()
    result = SelfWindowTracker(BASE, settings).update(frame)
    assert result.all_found and errors(result, BASE).max() < 0.3
    with pytest.raises(FrameError):
        SelfWindowTracker(BASE, settings).update(render(BASE))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"window_px": 2},
        {"search_px": 16},
        {"threshold": 0},
        {"threshold": 300},
        {"min_area_px": 0},
        {"min_area_px": 50, "max_area_px": 10},
        {"min_contrast": -1},
        {"dark_percentile": 95.0},
        {"bright_percentile": 101.0},
        {"frame_shape": (600,)},
    ],
)
def test_bad_settings_raise_invalid_parameter(kwargs):
    with pytest.raises(InvalidParameter):
        TrackerSettings(**kwargs)


@pytest.mark.parametrize("initial", [np.zeros((4, 3)), np.zeros((0, 2)), [[np.nan, 1.0]], np.zeros(4)])
def test_bad_initial_positions_raise_invalid_parameter(initial):
    with pytest.raises(InvalidParameter, match="initial_uv"):
        SelfWindowTracker(initial)


# --- blank frames ----------------------------------------------------------------------


@pytest.mark.parametrize("grey", [0, 128, 255])
def test_a_blank_frame_finds_nothing_and_never_raises(grey):
    blank = np.full((600, 800), grey, np.uint8)
    for tracker in (SelfWindowTracker(BASE), ConnectedComponentsTracker(BASE)):
        first = tracker.update(blank)
        assert not first.found.any() and not first.all_found
        assert first.newly_lost == (0, 1, 2, 3)
        np.testing.assert_array_equal(first.uv, BASE)  # last positions are kept
        second = tracker.update(blank)  # now the wide search runs on the blank frame
        assert not second.found.any() and second.newly_lost == ()
        back = tracker.update(render(BASE))
        assert back.all_found and back.reacquired == (0, 1, 2, 3)
    assert np.isnan(acquire(blank, 4)).all()


def test_a_blank_frame_with_a_fixed_threshold_finds_nothing():
    settings = TrackerSettings(threshold=100)
    for grey in (0, 255):
        result = SelfWindowTracker(BASE, settings).update(np.full((600, 800), grey, np.uint8))
        assert not result.found.any()


# --- tracking ----------------------------------------------------------------------------


@pytest.mark.parametrize("tracker_class", [SelfWindowTracker, ConnectedComponentsTracker])
def test_moving_dots_are_tracked_with_subpixel_accuracy(tracker_class):
    tracker = tracker_class(moving_dots(0) + [1.5, -1.0])  # a rough first guess
    worst = 0.0
    for k in range(100):
        truth = moving_dots(k)
        result = tracker.update(render(truth))
        assert result.all_found, f"frame {k}: lost {np.flatnonzero(~result.found)}"
        worst = max(worst, errors(result, truth).max())
    assert worst < 0.3


def test_dots_drawn_with_cv2_circle_at_subpixel_centres_are_tracked():
    shift = 8
    scale = 1 << shift
    frame = np.full((600, 800), BACKGROUND, np.uint8)
    frame[100:500, 100:700] = PAPER
    for u, v in BASE:
        cv2.circle(frame, (round(u * scale), round(v * scale)), round(6.5 * scale), DOT, -1, cv2.LINE_AA, shift)
    result = SelfWindowTracker(BASE + 2.0).update(frame)
    assert result.all_found and errors(result, BASE).max() < 0.3


def test_sensor_noise_and_blur_still_track_within_half_a_pixel():
    rng = np.random.default_rng(7)
    tracker = SelfWindowTracker(moving_dots(0))
    worst = 0.0
    for k in range(60):
        truth = moving_dots(k)
        clean = cv2.GaussianBlur(render(truth), (0, 0), 1.0)
        noisy = np.clip(clean + rng.normal(0.0, 10.0, clean.shape), 0, 255).astype(np.uint8)
        result = tracker.update(noisy)
        assert result.all_found, f"frame {k}"
        worst = max(worst, errors(result, truth).max())
    assert worst < 0.5


def test_a_fixed_threshold_tracks_too():
    tracker = SelfWindowTracker(moving_dots(0), TrackerSettings(threshold=110))
    for k in range(20):
        truth = moving_dots(k)
        result = tracker.update(render(truth))
        assert result.all_found and errors(result, truth).max() < 0.3


@pytest.mark.parametrize("tracker_class", [SelfWindowTracker, ConnectedComponentsTracker])
def test_a_hidden_dot_is_lost_at_once_and_reacquired_when_it_reappears(tracker_class):
    tracker = tracker_class(moving_dots(0))
    hidden = range(20, 25)
    lost_at = []
    reacquired_at = []
    for k in range(40):
        truth = moving_dots(k)
        result = tracker.update(render(truth, hidden=(2,) if k in hidden else ()))
        if 2 in result.newly_lost:
            lost_at.append(k)
        if 2 in result.reacquired:
            reacquired_at.append(k)
        if k in hidden:
            assert not result.found[2]
            np.testing.assert_array_equal(result.found[[0, 1, 3]], True)
        elif k > 27 or k < 20:
            assert result.all_found and errors(result, truth).max() < 0.3
    assert lost_at == [20]
    assert len(reacquired_at) == 1 and 25 <= reacquired_at[0] <= 27


def test_a_lost_dot_is_found_again_after_it_moved_with_its_last_velocity():
    """Hidden while moving 3 px per frame: the wide window follows the predicted position."""
    step = np.array([3.0, 1.0])
    tracker = SelfWindowTracker(BASE)
    for k in range(30):
        truth = BASE.copy()
        truth[1] += step * k
        result = tracker.update(render(truth, hidden=(1,) if 10 <= k < 22 else ()))
    assert result.all_found and errors(result, truth).max() < 0.3


def test_markers_keep_their_order_when_two_windows_overlap():
    """Dots 1 and 2 only 22 px apart: each window also sees the other's dot."""
    close = BASE.copy()
    close[2] = close[1] + [22.0, 0.7]
    tracker = SelfWindowTracker(close)
    for k in range(30):
        truth = close + [1.3 * k, 0.4 * k]
        result = tracker.update(render(truth))
        assert result.all_found and errors(result, truth).max() < 0.3
    # Hide dot 2: its window still contains dot 1, but marker 2 must not jump onto it.
    last = result.uv.copy()
    for _ in range(3):
        result = tracker.update(render(truth, hidden=(2,)))
        assert not result.found[2]
        assert result.found[1] and errors(result, truth)[1] < 0.3
        np.testing.assert_array_equal(result.uv[2], last[2])
    result = tracker.update(render(truth))
    assert result.all_found and errors(result, truth).max() < 0.3


def test_two_markers_never_share_one_dot():
    """Markers 1 and 2 both start on dot 1: only one of them may report it, and the other
    is then found on its own dot where its neighbours put it."""
    start = BASE.copy()
    start[2] = BASE[1] + [3.0, 0.0]
    tracker = SelfWindowTracker(start)
    result = tracker.update(render(BASE))
    assert result.found.tolist() == [True, True, False, True]
    assert np.linalg.norm(result.uv[1] - BASE[1]) < 0.3
    result = tracker.update(render(BASE))
    assert result.reacquired == (2,)
    assert result.all_found and errors(result, BASE).max() < 0.3


def test_a_marker_out_of_order_is_dropped():
    """Start with markers 1 and 2 swapped: the result must not list them out of order."""
    start = BASE[[0, 2, 1, 3]]
    result = SelfWindowTracker(start).update(render(BASE))
    assert result.found.sum() == 3
    kept = result.uv[result.found]
    direction = kept[-1] - kept[0]
    assert np.all(np.diff(kept @ direction) > 0)


def test_a_dot_near_the_frame_border_and_leaving_it_never_raises():
    """The sheet fills the picture; dot 0 starts 9 px from the left border and walks off."""
    whole_sheet = (0, 0, 800, 600)
    dots = BASE.copy()
    dots[0] = [9.0, 300.0]
    tracker = SelfWindowTracker(dots)
    for k in range(12):
        truth = dots.copy()
        truth[0, 0] -= 2.0 * k
        result = tracker.update(render(truth, paper_box=whole_sheet))
        assert result.found[1:].all()
        if k == 0:
            assert result.found[0] and errors(result, truth)[0] < 0.3
    assert not result.found[0]  # the dot has left the picture
    assert 0 < tracker.update(render(truth, paper_box=whole_sheet)).found.sum() == 3


# --- acquisition ----------------------------------------------------------------------


def test_acquire_finds_the_dots_in_edge_order():
    shuffled = BASE[[2, 0, 3, 1]]
    uv = acquire(render(shuffled), 4)
    assert np.abs(uv - BASE).max() < 0.3


def test_acquire_orders_a_steep_edge_top_to_bottom():
    steep = np.array([[400.2, 130.5], [395.1, 230.3], [402.7, 340.8], [398.3, 450.1]])
    uv = acquire(render(steep[::-1]), 4)
    assert np.abs(uv - steep).max() < 0.3


def test_acquire_reports_nan_when_fewer_dots_are_visible():
    uv = acquire(render(BASE, hidden=(1,)), 4)
    assert uv.shape == (4, 2) and np.isnan(uv).all()
    assert not np.isnan(acquire(render(BASE, hidden=(1,)), 3)).any()
    with pytest.raises(InvalidParameter):
        acquire(render(BASE), 0)


def test_acquire_edges_gives_each_edge_its_dots_the_way_its_known_dots_run():
    # Two edges of two dots each in one frame; the second edge's known dots run right to left.
    first, second = BASE[:2], BASE[2:]
    known = [first + 3.0, second[::-1] - 3.0]  # near where they are, a few px off
    starts = acquire_edges(render(BASE), [2, 2], known)
    assert np.abs(starts[0] - first).max() < 0.3
    assert np.abs(starts[1] - second[::-1]).max() < 0.3
    assert acquire_edges(render(BASE, hidden=(1,)), [2, 2], known) is None


def test_order_along_line_follows_a_given_direction():
    uv = BASE[[2, 0, 3, 1]]
    assert np.array_equal(uv[order_along_line(uv)], BASE)  # toward +u by default
    assert np.array_equal(uv[order_along_line(uv, np.array([-1.0, 0.0]))], BASE[::-1])


def test_acquire_then_track_from_a_noisy_frame():
    rng = np.random.default_rng(3)
    frame = np.clip(render(BASE) + rng.normal(0, 10, (600, 800)), 0, 255).astype(np.uint8)
    uv = acquire(frame, 4)
    assert np.abs(uv - BASE).max() < 0.5
    assert SelfWindowTracker(uv).update(frame).all_found


def test_small_and_foreshortened_dots_are_tracked():
    """Dots of 4 px radius (5 % of a 32 px window) and 12×4 px ellipses (an oblique view)."""
    small = render(BASE, radius=4.0)
    result = SelfWindowTracker(BASE + 1.0).update(small)
    assert result.all_found and errors(result, BASE).max() < 0.3
    frame = np.full((600, 800), BACKGROUND, np.uint8)
    frame[100:500, 100:700] = PAPER
    for u, v in BASE:
        cv2.ellipse(frame, ((u, v), (12.0, 4.0), 30.0), DOT, -1, cv2.LINE_AA)
    tracker = SelfWindowTracker(BASE + 1.0)
    tracker.update(frame)
    result = tracker.update(frame)
    assert result.all_found and errors(result, BASE).max() < 0.3
    assert np.abs(acquire(frame, 4) - BASE).max() < 0.3


def test_tiny_dots_need_a_fixed_threshold():
    """Under ``dark_percentile`` % of the window (a 2 px dot: 1.3 %) there is no automatic
    threshold (that percentile is paper grey); a fixed threshold tracks it."""
    tiny = render(BASE, radius=2.0)
    assert not SelfWindowTracker(BASE).update(tiny).found.any()
    result = SelfWindowTracker(BASE + 0.5, TrackerSettings(threshold=110)).update(tiny)
    assert result.all_found and errors(result, BASE).max() < 0.3


def test_a_dot_at_the_paper_edge_is_not_confused_with_the_background():
    """The window reaches past the paper's edge: the dark background must not pull the centroid."""
    near_edge = BASE.copy()
    near_edge[:, 1] = 100.0 + 11.0  # 11 px below the sheet's top edge, dot radius 7
    frame = render(near_edge)
    result = SelfWindowTracker(near_edge + [0.7, 0.0]).update(frame)
    assert result.all_found and errors(result, near_edge).max() < 0.3
    hidden = SelfWindowTracker(near_edge).update(render(near_edge, hidden=(1,)))
    assert not hidden.found[1]  # the background corner is not taken for the dot


def test_a_dot_beside_a_darker_shaded_facet_of_the_paper_is_found():
    """A facet at grey 90 touches dot 1: darker than midway, so it merges with the dot there."""
    frame = render(BASE)
    u, v = BASE[1]
    frame[int(v) - 12 : int(v) + 13, int(u) - 22 : int(u) - 6] = 90  # up to the dot's rim
    result = SelfWindowTracker(BASE + [0.6, -0.4]).update(frame)
    assert result.all_found and errors(result, BASE).max() < 0.3
    lost_first = SelfWindowTracker(BASE + [[0, 0], [60, 0], [0, 0], [0, 0]])  # dot 1 far from its window
    lost_first.update(frame)
    result = lost_first.update(frame)  # the wide search, beside the same facet
    assert result.all_found and errors(result, BASE).max() < 0.3


def test_noisy_shaded_paper_without_its_dot_gives_no_false_dot():
    rng = np.random.default_rng(5)
    tracker = SelfWindowTracker(BASE)
    u, v = BASE[1]
    for _ in range(6):
        frame = render(BASE, hidden=(1,)).astype(float)
        frame[int(v) - 60 : int(v) + 60, int(u) - 60 : int(u)] = 150.0  # a shaded facet
        frame = np.clip(frame + rng.normal(0, 10, frame.shape), 0, 255).astype(np.uint8)
        result = tracker.update(frame)
        assert not result.found[1]
        assert result.found[[0, 2, 3]].all()


def test_a_marker_lost_far_from_its_dot_is_found_where_its_neighbours_put_it():
    """Marker 3 starts 70 px off (beyond its own wide window): the others place it."""
    start = BASE.copy()
    start[3] += [0.0, 70.0]
    tracker = SelfWindowTracker(start)
    assert tracker.update(render(BASE)).newly_lost == (3,)
    result = tracker.update(render(BASE))
    assert result.reacquired == (3,) and result.all_found and errors(result, BASE).max() < 0.3


def test_a_lost_marker_does_not_take_a_lost_neighbours_dot():
    """Dots 36 px apart, 0 and 1 hidden; dot 1 returns first, inside marker 0's wide window:
    marker 0 must not take it (that would shift every index by one)."""
    dots = np.array([[300.2, 300.4], [336.6, 301.1], [372.3, 302.2], [408.7, 301.5]])
    tracker = SelfWindowTracker(dots)
    for _ in range(3):
        result = tracker.update(render(dots, hidden=(0, 1)))
        assert result.found.tolist() == [False, False, True, True]
    for _ in range(3):
        result = tracker.update(render(dots, hidden=(0,)))
        assert result.found.tolist() == [False, True, True, True]
        assert errors(result, dots)[1] < 0.3
    result = tracker.update(render(dots))
    assert result.all_found and errors(result, dots).max() < 0.3


@pytest.mark.parametrize("scenario, noisy", [("precurve-down", False), ("swing-fast", True)])
def test_the_one_call_shortcut_tracks_exactly_as_the_steps_do(scenario, noisy):
    """update() takes a kernel shortcut on the usual frame; it must be the same as the steps."""
    from paperviz.vision.render import RenderOptions
    from scenario_watch import watch

    options = RenderOptions(noise_sigma=10.0, blur_sigma_px=1.0) if noisy else None
    w = watch(scenario, 0, options, keep_frames=True)
    assert len(w.frames) > 100
    for edge in w.results[0].edges:
        fast, steps = SelfWindowTracker(edge.track.uv), SelfWindowTracker(edge.track.uv)
        for frame in w.frames[1:]:
            a, b = fast.update(frame), steps._update_steps(frame)
            np.testing.assert_array_equal(a.uv, b.uv)
            np.testing.assert_array_equal(a.found, b.found)
            assert (a.newly_lost, a.reacquired) == (b.newly_lost, b.reacquired)
