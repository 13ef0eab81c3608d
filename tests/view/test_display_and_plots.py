"""Display frames carry everything a page needs, and miss no sample or event between redraws."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from paperviz.sim.what_if import what_if
from paperviz.sim.config import TrialConfig
from paperviz.sim.trial import Trial
from paperviz.view.display import DisplayFrames, SceneSetup
from paperviz.view.plots import PlotHistory
from paperviz.view.sheet import BAND_COLORS, area_m2


def displayed(trial: Trial, every: int = 15):
    d = DisplayFrames(trial.setup)
    out = []
    for i, f in enumerate(trial.frames()):
        d.add(f)
        if i % every == 0:
            out.append(d.emit(with_image=i % (2 * every) == 0))
    out.append(d.emit())
    return out


@pytest.fixture(scope="module")
def one_handed():
    trial = Trial(TrialConfig("one-handed", "vision", "A4"))
    return trial, displayed(trial)


def test_every_camera_frame_and_event_reaches_exactly_one_display_frame(one_handed):
    trial, shown = one_handed
    r = trial.result
    t = np.concatenate([d.samples.time_s for d in shown])
    assert len(t) == r.frames and np.all(np.diff(t) > 0)
    switches = [e["phase"] for d in shown for e in d.events if e["kind"] == "switch"]
    assert switches == [s.phase for s in r.switches]
    assert all("message" in e and "time_s" in e for d in shown for e in d.events)


def test_a_display_frame_is_small_and_draws_the_sheet_hand_and_markers(one_handed):
    trial, shown = one_handed
    d = shown[len(shown) // 2]
    assert d.particle_q.dtype == np.float32 and d.particle_q.shape == (trial.setup.model.particle_count, 3)
    assert len(d.sheet_bands) == len(BAND_COLORS)  # the bands share out the whole sheet
    assert sum(area_m2(v, f) for v, f in d.sheet_bands if len(f)) == pytest.approx(
        area_m2(d.particle_q, trial.setup.model.triangles), rel=1e-4)
    assert d.markers.shape == (4, 3) and d.marker_edge == ("beta",) * 4 and d.marker_found.shape == (4,)
    assert sum(s.marker_found.all() for s in shown) > 0.8 * len(shown)  # the camera sees the dots most of the time
    assert set(d.pads) == set(trial.setup.finger_names) and d.fingers.shape == (3, 3, 3)
    w, x, y, z = d.pads["middle"][0]
    assert w * w + x * x + y * y + z * z == pytest.approx(1.0)
    assert len(pickle.dumps(d)) < 40_000  # what crosses the pipe 30 times a second
    with_image = [s for s in shown if s.image_jpeg is not None]
    assert with_image and with_image[0].image_jpeg[:2] == b"\xff\xd8"
    assert shown[-1].shape == "A" and trial.result.success


def test_creases_and_slips_are_drawn_where_they_happened():
    preset = what_if("skip-flat")
    config = preset.trial_config()
    trial = Trial(config, preset.program(config.spec()))
    shown = displayed(trial)
    assert trial.result.failure == "crease"
    last = shown[-1]
    assert last.creases.shape[1:] == (2, 3) and len(last.creases) == len(trial.result.creases)
    # each drawn crease is a grid edge of the sheet as it is now: its two particles
    spacing = max(trial.setup.spec.spacing_x_m, trial.setup.spec.spacing_y_m)
    assert np.all(np.linalg.norm(last.creases[:, 1] - last.creases[:, 0], axis=1) < 1.2 * spacing)
    # with the sheet's top normal there, so the line is drawn just off both sides of the paper
    assert last.crease_normals.shape == (len(last.creases), 3)
    np.testing.assert_allclose(np.linalg.norm(last.crease_normals, axis=1), 1.0, atol=0.05)
    assert shown[0].creases.shape == (0, 2, 3)


def test_the_scene_setup_describes_the_camera_and_the_hand():
    s = SceneSetup.of(Trial(TrialConfig("two-handed", "vision", "A4")).setup)
    assert s.grid == (13, 18) and s.finger_names == ("left-outer", "left-inner", "right-outer", "right-inner")
    assert s.watched_edges == ("alpha", "beta") and 0.5 < s.camera_fov_rad < 0.9
    assert s.phases[0] == "grasp" and "pull" in s.phases
    open_loop = SceneSetup.of(Trial(TrialConfig("two-handed", "open-loop", "A4")).setup)
    assert open_loop.watched_edges == ()


def test_the_plot_keeps_the_whole_run_and_draws_it_decimated(one_handed):
    trial, shown = one_handed
    h = PlotHistory(0.02, ("beta",))
    for d in shown:
        h.add(d.samples, d.events)
    assert len(h) == trial.result.frames
    series = h.bend_series(max_points=200)
    assert len(series) == 10 and all(len(s) == len(series[0]) for s in series) and len(series[0]) <= 201
    t, marks = series[0], series[7]
    fired = [time for time, edge in h.triggers]
    assert fired and np.count_nonzero(np.isfinite(marks)) == len({int(np.argmin(np.abs(t - f))) for f in fired})
    assert np.all(series[5] == 0.02) and np.all(series[6] == -0.02)
    # The one switch that waited for the camera (swing-down, on β) is marked, on β, at its time.
    (switched,) = np.flatnonzero(np.isfinite(series[8]))
    down = trial.result.trigger_times["swing-down"]
    assert abs(t[switched] - down) <= 0.02 and np.isfinite(series[8][switched])
    shapes = h.shape_series(max_points=200)
    rows = np.stack(shapes[1:])
    assert np.all(np.sum(np.isfinite(rows), axis=0) == 1)  # one shape at every time
    assert np.isfinite(shapes[1][-1])  # ends in A, the top row


def test_an_edge_the_camera_did_not_see_is_marked():
    from paperviz.view.display import PlotSamples

    h = PlotHistory(0.02, ("beta",))
    nan = np.nan
    h.add(PlotSamples(np.array([0.1, 0.2, 0.3]), np.array([nan] * 3), np.array([0.5, nan, 0.4]),
                      np.zeros(3), np.zeros(3), np.array([3.0, 3.0, 3.0])))
    not_seen = h.bend_series()[9]
    lo, hi = h.bend_range_rad()
    assert np.isnan(not_seen[0]) and lo < not_seen[1] < lo + 0.1 * (hi - lo) and np.isnan(not_seen[2])  # at the bottom
    empty = PlotHistory(0.02).bend_series()
    assert all(len(s) == 1 for s in empty)  # a chart starts from one (empty) point


def test_a_trial_set_up_is_shown_before_it_runs_and_built_once():
    from paperviz.view.preview import preview

    config = TrialConfig("two-handed", "predictive", "A4")
    setup, first = preview(config)
    assert setup.grid == (13, 18) and len(setup.finger_names) == 4 and setup.watched_edges == ("alpha", "beta")
    assert first.time_s < 0.01 and first.shape in "CD" and not len(first.creases)
    assert sum(area_m2(v, f) for v, f in first.sheet_bands if len(f)) == pytest.approx(0.21 * 0.297, rel=0.02)
    assert preview(config)[1] is first  # every tab opening the page gets the one kept set-up
