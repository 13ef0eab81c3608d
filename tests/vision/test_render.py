"""Frames of the sheet and its printed markers: what the vision pipeline will be looking at."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from paperviz.control.scripted import scenario_spec
from paperviz.errors import InvalidParameter
from paperviz.paper.model import build_model
from paperviz.vision.camera import Camera, CameraPose, Intrinsics, camera_preset
from paperviz.vision.markers import (
    MARKER_PRESETS,
    MarkerLayout,
    marker_normals,
    marker_points,
    marker_preset,
)
from paperviz.vision.render import BACK_SIDE_FACTOR, FrameRenderer, Occluder, RenderOptions

DARK = 32  # between the dots (25) and the background (40)


@pytest.fixture(scope="module")
def model():
    return build_model(scenario_spec())


@pytest.fixture(scope="module")
def camera():
    return camera_preset("two-handed")


@pytest.fixture(scope="module")
def layouts():
    return MARKER_PRESETS["two-handed"]


@pytest.fixture(scope="module")
def renderer(model, camera, layouts):
    return FrameRenderer(model, camera, layouts)


def blobs(frame: np.ndarray) -> np.ndarray:
    """(B, 2) centroids (u, v) of the dark blobs of a frame."""
    n, _labels, _stats, centroids = cv2.connectedComponentsWithStats((frame < DARK).astype(np.uint8), connectivity=8)
    return centroids[1:]


def projected_markers(model, camera, layouts, q) -> np.ndarray:
    return np.concatenate([camera.project(marker_points(model, q, layout))[0] for layout in layouts])


def turned(q: np.ndarray, angle: float, axis: str) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    r = {"x": [[1, 0, 0], [0, c, -s], [0, s, c]], "y": [[c, 0, s], [0, 1, 0], [-s, 0, c]]}[axis]
    return q @ np.asarray(r).T


def square(centre, normal, half_m: float) -> np.ndarray:
    """(4, 3) corners of a square of side 2·half_m centred at `centre`, facing `normal`."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    a = np.cross(n, [0.0, 0.0, 1.0] if abs(n[2]) < 0.9 else [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    c = np.asarray(centre, float)
    return np.array([c + half_m * (a + b), c + half_m * (a - b), c + half_m * (-a - b), c + half_m * (-a + b)])


# --- markers as data ----------------------------------------------------------------------


def test_marker_layouts_place_equal_intervals_inset_from_their_edge(model):
    a = MarkerLayout("alpha", 0).rest_positions(model)
    np.testing.assert_allclose(a[:, 1], -0.09 + 0.012)
    np.testing.assert_allclose(a[:, 0], np.linspace(-0.07, 0.07, 4))
    b = MarkerLayout("beta", 1, count=5, margin_m=0.03).rest_positions(model)
    np.testing.assert_allclose(b[:, 0], 0.09 - 0.012)
    np.testing.assert_allclose(b[:, 1], np.linspace(-0.06, 0.06, 5))
    assert [(lay.edge, lay.side) for lay in marker_preset("two-handed")] == [("alpha", 0), ("beta", 1)]
    assert [(lay.edge, lay.side) for lay in marker_preset("one-handed")] == [("beta", 1)]


def test_printed_dots_move_with_the_sheet(model):
    layout = MarkerLayout("beta", 0)
    rest = marker_points(model, model.particle_q_rest, layout)
    np.testing.assert_allclose(rest[:, :2], layout.rest_positions(model))
    np.testing.assert_allclose(rest[:, 2], 0.0)
    np.testing.assert_allclose(marker_normals(model, model.particle_q_rest, layout), [[0, 0, 1]] * 4, atol=1e-12)
    # A rigid motion moves the dots and turns their normals with the sheet.
    q = turned(model.particle_q_rest, 0.7, "x") + [0.01, 0.02, 0.03]
    np.testing.assert_allclose(marker_points(model, q, layout), turned(rest, 0.7, "x") + [0.01, 0.02, 0.03], atol=1e-12)
    np.testing.assert_allclose(marker_normals(model, q, layout), turned(np.array([[0.0, 0, 1]] * 4), 0.7, "x"), atol=1e-12)


@pytest.mark.parametrize(
    "make",
    [
        lambda m: MarkerLayout("gamma", 0),
        lambda m: MarkerLayout("alpha", 2),
        lambda m: MarkerLayout("alpha", 0, count=3),
        lambda m: MarkerLayout("alpha", 0, diameter_m=0.0),
        lambda m: MarkerLayout("alpha", 0, inset_m=0.001),  # the dot would hang off the edge
        lambda m: MarkerLayout("alpha", 0, count=20, margin_m=0.02).rest_positions(m),  # dots overlap
        lambda m: MarkerLayout("beta", 0, inset_m=0.5).rest_positions(m),
        lambda m: marker_points(m, np.zeros((10, 3)), MarkerLayout("alpha", 0)),
        lambda m: marker_preset("no-such-layout"),
    ],
)
def test_bad_marker_layouts_are_refused(model, make):
    with pytest.raises(InvalidParameter):
        make(model)


# --- what a frame shows -------------------------------------------------------------------


def test_a_flat_sheet_shows_bright_paper_and_each_dot_where_it_projects(model, camera, layouts, renderer):
    q = model.particle_q_rest
    frame = renderer.render(q)
    assert frame.shape == (600, 800) and frame.dtype == np.uint8
    options = RenderOptions()
    assert frame[0, 0] == frame[-1, -1] == options.background  # corners see no paper
    paper = frame[frame > options.background]
    assert paper.size > 50_000 and np.median(paper) > options.background + 100
    found = blobs(frame)
    truth = projected_markers(model, camera, layouts, q)
    assert len(found) == sum(layout.count for layout in layouts) == 8
    dist = np.linalg.norm(found[:, None] - truth[None], axis=-1)
    assert np.all(dist.min(axis=0) < 0.5), dist.min(axis=0)  # every dot found, centroid unbiased
    assert len(set(dist.argmin(axis=0))) == 8


def test_dots_follow_a_bent_sheet(model, camera, layouts, renderer):
    # An arch along x (α convex toward +z, shape A) of radius 0.12 m.
    q = model.particle_q_rest.copy()
    radius = 0.12
    phi = q[:, 0] / radius
    q[:, 0] = radius * np.sin(phi)
    q[:, 2] = radius * (np.cos(phi) - 1.0)
    found = blobs(renderer.render(q))
    truth = projected_markers(model, camera, layouts, q)
    assert len(found) == 8
    assert np.all(np.linalg.norm(found[:, None] - truth[None], axis=-1).min(axis=0) < 1.0)


def test_an_occluder_in_front_of_a_dot_hides_it_and_one_behind_does_not(model, camera, layouts, renderer):
    q = model.particle_q_rest
    dot = marker_points(model, q, layouts[0])[1]
    toward_camera = (camera.eye - dot) / np.linalg.norm(camera.eye - dot)
    finger = Occluder(square(dot + 0.05 * toward_camera, toward_camera, 0.006), level=90)
    frame = renderer.render(q, [finger])
    uv, _ = camera.project(dot[None])
    u, v = np.rint(uv[0]).astype(int)
    assert frame[v, u] == 90
    assert len(blobs(frame)) == 7
    behind = Occluder(square(dot - 0.05 * toward_camera, toward_camera, 0.006), level=90)
    frame = renderer.render(q, [behind])
    assert len(blobs(frame)) == 8 and frame[v, u] < DARK
    assert not np.any(frame == 90)  # the sheet hides it completely


def test_turning_the_sheet_over_hides_the_dots_and_shows_the_darker_back(model, renderer):
    top = renderer.render(model.particle_q_rest)
    back = renderer.render(turned(model.particle_q_rest, np.pi, "x"))  # the same square, top side down
    assert len(blobs(back)) == 0
    paper = (top > DARK) & (back > RenderOptions().background)
    assert paper.sum() > 50_000
    ratio = np.median(back[paper]) / np.median(top[paper])
    assert ratio == pytest.approx(BACK_SIDE_FACTOR, abs=0.01)


def test_the_z_buffer_shows_the_nearer_of_two_overlapping_surfaces(model, camera, layouts):
    renderer = FrameRenderer(model, camera, ())
    target = np.array([0.0, 0.0, 0.0])
    axis = (camera.eye - target) / np.linalg.norm(camera.eye - target)
    near = Occluder(square(target + 0.10 * axis, axis, 0.02), level=90)
    far = Occluder(square(target + 0.05 * axis, axis, 0.04), level=150)
    uv, _ = camera.project(target[None])
    u, v = np.rint(uv[0]).astype(int)
    for order in ([near, far], [far, near]):
        frame = renderer.render(model.particle_q_rest, order)
        assert frame[v, u] == 90  # drawing order does not matter
        assert np.any(frame == 150)  # the larger, farther square shows around the nearer
    # The sheet folded over itself: the flap (x > 0 turned over onto x < 0, 1 cm up) hides
    # the dots under it and shows its back; its own dots face down.
    q = model.particle_q_rest.copy()
    flap = q[:, 0] > 1e-9
    q[flap, 0] *= -1.0
    q[flap, 2] = 0.01
    dotted = FrameRenderer(model, camera, (MarkerLayout("alpha", 0), MarkerLayout("alpha", 1)))
    frame = dotted.render(q)
    assert len(blobs(frame)) == 0
    flat = dotted.render(model.particle_q_rest)
    assert len(blobs(flat)) == 8
    under = projected_markers(model, camera, [MarkerLayout("alpha", 0)], model.particle_q_rest)[0]
    u, v = np.rint(under).astype(int)
    assert frame[v, u] == pytest.approx(BACK_SIDE_FACTOR * flat[v + 12, u + 12], abs=2)


def test_noise_has_the_requested_spread_and_comes_from_the_seed(model, camera, layouts):
    q = model.particle_q_rest
    clean = FrameRenderer(model, camera, layouts).render(q)
    noisy = FrameRenderer(model, camera, layouts, RenderOptions(noise_sigma=10.0), seed=7)
    first = noisy.render(q)
    second = noisy.render(q)
    paper = clean > 100
    diff = first[paper].astype(float) - clean[paper]
    assert abs(diff.mean()) < 0.5
    assert 8.0 <= diff.std() <= 12.0
    assert not np.array_equal(first, second)  # fresh noise every frame
    again = FrameRenderer(model, camera, layouts, RenderOptions(noise_sigma=10.0), seed=7)
    np.testing.assert_array_equal(again.render(q), first)
    np.testing.assert_array_equal(again.render(q), second)
    other = FrameRenderer(model, camera, layouts, RenderOptions(noise_sigma=10.0), seed=8)
    assert not np.array_equal(other.render(q), first)


def test_gain_and_offset_change_the_brightness(model, camera, layouts):
    q = model.particle_q_rest
    plain = FrameRenderer(model, camera, layouts).render(q)
    dim = FrameRenderer(model, camera, layouts, RenderOptions(gain=0.5, offset=20.0)).render(q)
    paper = plain > 100
    assert dim[paper].mean() == pytest.approx(0.5 * plain[paper].mean() + 20.0, abs=0.6)
    assert dim[0, 0] == 40  # 0.5·40 + 20
    bright = FrameRenderer(model, camera, layouts, RenderOptions(gain=2.0)).render(q)
    assert np.all(bright[paper] == 255)  # saturates, never wraps


def test_blur_softens_the_edges_and_keeps_the_dots(model, camera, layouts):
    q = model.particle_q_rest
    sharp = FrameRenderer(model, camera, layouts).render(q)
    soft = FrameRenderer(model, camera, layouts, RenderOptions(blur_sigma_px=1.5)).render(q)
    step = lambda f: np.abs(np.diff(f.astype(int), axis=1)).max()  # noqa: E731
    assert step(soft) < 0.6 * step(sharp)
    assert len(blobs(soft)) == 8


def test_an_exposure_over_motion_blurs_the_two_positions(model, camera, layouts, renderer):
    q0 = model.particle_q_rest
    q1 = q0 + [0.01, 0.0, 0.0]
    a = renderer.render(q0)
    b = renderer.render(q1)
    mixed = renderer.render_exposure([q0, q1])
    assert not np.array_equal(mixed, a) and not np.array_equal(mixed, b)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    assert np.all((mixed >= lo) & (mixed <= hi))
    differ = a != b
    np.testing.assert_allclose(mixed[differ], (a[differ].astype(float) + b[differ]) / 2, atol=0.5)
    np.testing.assert_array_equal(renderer.render_exposure([q0, q0]), a)


def test_frames_are_new_arrays_unless_an_output_is_given(model, renderer):
    q = model.particle_q_rest
    a = renderer.render(q)
    a[:] = 0  # the caller may scribble on its frame
    b = renderer.render(q)
    assert b is not a and b.max() > 100
    out = np.empty((600, 800), np.uint8)
    assert renderer.render(q, out=out) is out
    np.testing.assert_array_equal(out, b)


def test_a_frame_does_not_depend_on_the_frames_before_it(model, camera, layouts):
    q = model.particle_q_rest
    fresh = FrameRenderer(model, camera, layouts).render(q)
    renderer = FrameRenderer(model, camera, layouts)
    axis = camera.pose.optical_axis
    wall = Occluder(square(camera.eye + 0.05 * axis, -axis, 0.5))  # fills the frame and beyond
    assert np.all(renderer.render(q, [wall]) == 90)
    renderer.render(turned(q, 0.5, "y") + [0.04, 0.03, 0.02])
    np.testing.assert_array_equal(renderer.render(q), fresh)


def reference_render(model, camera, q, options=RenderOptions()):
    """Brute force: for every pixel centre, the nearest triangle under it, shaded (no dots)."""
    height, width = camera.frame_shape
    vs, us = np.mgrid[0:height, 0:width]
    pix = np.stack([us.ravel(), vs.ravel()], axis=1).astype(float)
    uv, depth = camera.project(q)
    best = np.full(len(pix), np.inf)
    level = np.full(len(pix), float(options.background))
    light = options.light_unit
    for tri in model.triangles:
        p = q[tri]
        a, b, c = uv[tri]
        m = np.array([[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]])
        if abs(np.linalg.det(m)) < 1e-12:
            continue
        l12 = np.linalg.solve(m, (pix - a).T).T
        bary = np.column_stack([1 - l12.sum(axis=1), l12])
        inside = np.all(bary >= 0, axis=1)
        z = 1.0 / (bary @ (1.0 / depth[tri]))  # perspective-correct depth
        n = np.cross(p[1] - p[0], p[2] - p[0])
        n /= np.linalg.norm(n)
        shade = options.paper_albedo * (options.ambient + (1 - options.ambient) * abs(n @ light))
        if n @ (camera.eye - p[0]) < 0:
            shade *= BACK_SIDE_FACTOR
        take = inside & (z < best)
        best[take] = z[take]
        level[take] = np.floor(shade + 0.5)
    return level.reshape(height, width)


def test_the_fast_renderer_matches_a_brute_force_reference(model):
    # A small frame of a sheet folded into an S along y, seen so that it hides parts of itself.
    cam = Camera(Intrinsics.from_fov(60.0, width=120, height=90), CameraPose.look_at((0.05, -0.30, 0.10), (0, 0, 0)))
    q = model.particle_q_rest.copy()
    q[:, 2] = 0.04 * np.sin(q[:, 1] / 0.09 * np.pi * 1.5) + 0.02 * np.cos(q[:, 0] / 0.09 * np.pi)
    fast = FrameRenderer(model, cam, ()).render(q).astype(float)
    slow = reference_render(model, cam, q)
    differ = fast != slow
    assert differ.mean() < 0.005, differ.sum()  # only pixel centres on an edge may differ
    assert np.abs(fast - slow)[~differ].max() == 0


@pytest.mark.parametrize(
    "make",
    [
        lambda m, c: FrameRenderer(m, c).render(np.zeros((10, 3))),
        lambda m, c: FrameRenderer(m, c).render(np.zeros((m.particle_count, 2))),
        lambda m, c: FrameRenderer(m, c).render(np.full((m.particle_count, 3), np.nan)),
        lambda m, c: FrameRenderer(m, c).render_exposure([]),
        lambda m, c: FrameRenderer(m, c).render(m.particle_q_rest, out=np.empty((600, 800), np.int16)),
        lambda m, c: FrameRenderer(m, c).render(m.particle_q_rest, ["not an occluder"]),
        lambda m, c: FrameRenderer(m, c, ["alpha"]),
        lambda m, c: RenderOptions(background=300),
        lambda m, c: RenderOptions(ambient=1.5),
        lambda m, c: RenderOptions(light_dir=(0, 0, 0)),
        lambda m, c: RenderOptions(noise_sigma=-1.0),
        lambda m, c: RenderOptions(gain=float("nan")),
        lambda m, c: Occluder(np.zeros((2, 3))),
        lambda m, c: Occluder([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.5]]),  # not planar
        lambda m, c: Occluder([[0, 0, 0], [1, 1, 0], [1, 0, 0], [0, 1, 0]]),  # not convex
        lambda m, c: Occluder(square((0, 0, 0), (0, 0, 1), 0.01), level=256),
    ],
)
def test_bad_render_input_is_refused(model, camera, make):
    with pytest.raises(InvalidParameter):
        make(model, camera)


def test_the_two_pass_fill_draws_exactly_what_fill_triangle_draws():
    """render_scene fills rows SPAN_LANES pixels at a time; every pixel, depth, span and the
    box must be fill_triangle's, for overlapping, clipped, thin and degenerate triangles."""
    from paperviz.vision import render_kernels as rk

    rng = np.random.default_rng(4)
    h, w = 120, 160
    bufs = []
    for _ in range(2):
        bufs.append((np.full((h, w), 40, np.uint8), np.zeros((h, w), np.float32),
                     np.tile(np.array([w, -1], dtype=np.int64), (h, 1)), np.array([w, h, -1, -1], dtype=np.int64)))
    row_lo, row_hi = np.empty(h, dtype=np.int64), np.empty(h, dtype=np.int64)
    for k in range(3000):
        centre = rng.uniform([-20, -20], [w + 20, h + 20])
        size = rng.choice([0.3, 3.0, 20.0, 80.0])
        uv = centre + rng.normal(0.0, size, (3, 2))
        if k % 50 == 0:
            uv[2] = uv[0] + 0.5 * (uv[1] - uv[0])  # degenerate: on a line
        if k % 7 == 0:
            uv[1, 1] = uv[0, 1]  # an edge along a row
        inv_depth = rng.uniform(0.5, 2.0, 3)
        level = np.uint8(rng.integers(0, 256))
        mode = rk.DECAL if k % 5 == 0 else rk.OPAQUE
        args = [a for p in range(3) for a in (uv[p, 0], uv[p, 1], inv_depth[p])]
        rk.fill_triangle(*bufs[0], *args, level, mode)
        rk.fill_triangle_rows(*bufs[1], *args, level, mode, row_lo, row_hi)
    for a, b in zip(*bufs):
        np.testing.assert_array_equal(a, b)
    assert (bufs[0][1] > 0).mean() > 0.5  # most of the frame was drawn, much of it more than once


def test_frames_do_not_depend_on_what_the_renderer_drew_before(model, camera, layouts):
    """Plain frames are drawn straight into their output, exposures into the raster: any
    order of the two gives each frame what a fresh renderer gives."""
    rng = np.random.default_rng(8)
    qs = [model.particle_q_rest + rng.normal(0.0, 0.004, model.particle_q_rest.shape) for _ in range(6)]
    shared = FrameRenderer(model, camera, layouts)
    buf = np.zeros(camera.frame_shape, np.uint8)
    for k, q in enumerate(qs):
        fresh = FrameRenderer(model, camera, layouts)
        if k % 3 == 2:
            got, want = shared.render_exposure([q, qs[k - 1]]), fresh.render_exposure([q, qs[k - 1]])
        elif k % 3 == 1:
            got, want = shared.render(q, out=buf), fresh.render(q)
        else:
            got, want = shared.render(q), fresh.render(q)
        np.testing.assert_array_equal(got, want)
