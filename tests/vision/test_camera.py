"""The pinhole camera and its presets: where things land in the image."""

from __future__ import annotations

import math

import numpy as np
import pytest

from paperviz.control.scripted import (
    ONE_HAND_SCRIPTS,
    TWO_HAND_SCRIPTS,
    one_hand_control,
    scenario_spec,
    two_hand_control,
)
from paperviz.errors import InvalidParameter
from paperviz.paper.model import build_model
from paperviz.paper.runner import perturbed_rest, simulate
from paperviz.vision.camera import CAMERA_PRESETS, Camera, CameraPose, Intrinsics, camera_preset
from paperviz.vision.markers import MARKER_PRESETS, marker_normals, marker_points


def test_a_point_on_the_optical_axis_projects_to_the_principal_point():
    cam = Camera(Intrinsics(fx=700.0, fy=710.0, cx=390.0, cy=310.0), CameraPose.look_at((0.3, -0.4, 0.5), (0.0, 0.1, 0.0)))
    p = cam.eye + 0.7 * cam.pose.optical_axis
    uv, depth = cam.project(p[None])
    np.testing.assert_allclose(uv[0], [390.0, 310.0], atol=1e-9)
    assert depth[0] == pytest.approx(0.7)


@pytest.mark.parametrize(
    "eye, target",
    [((0.12, -0.42, 0.22), (0.02, 0.0, -0.03)), ((0.55, -0.05, 0.02), (0.0, -0.05, -0.05)), ((0.0, 0.0, 1.0), (0.2, 0.0, 0.0))],
)
def test_look_at_puts_the_target_at_the_image_centre(eye, target):
    cam = Camera(Intrinsics.from_fov(50.0), CameraPose.look_at(eye, target))
    uv, depth = cam.project(np.array([target]))
    np.testing.assert_allclose(uv[0], [399.5, 299.5], atol=1e-9)
    assert depth[0] == pytest.approx(np.linalg.norm(np.subtract(target, eye)))


def test_projection_of_a_known_point_matches_a_hand_calculation():
    # Looking along +y with z up: camera x = world x (right), camera y = −world z (down).
    k = Intrinsics(width=800, height=600, fx=800.0, fy=810.0, cx=400.0, cy=300.0)
    cam = Camera(k, CameraPose.look_at((0.0, 0.0, 0.0), (0.0, 1.0, 0.0)))
    np.testing.assert_allclose(cam.pose.rotation, [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-12)
    uv, depth = cam.project(np.array([[0.1, 2.0, 0.05], [0.0, -1.0, 0.0]]))
    np.testing.assert_allclose(uv[0], [400.0 + 800.0 * 0.1 / 2.0, 300.0 - 810.0 * 0.05 / 2.0])
    assert depth[0] == pytest.approx(2.0)
    assert np.all(np.isnan(uv[1])) and depth[1] == pytest.approx(-1.0)  # behind the camera


def test_world_up_is_image_up_and_world_right_is_image_right():
    cam = Camera(Intrinsics(), CameraPose.look_at((0.0, -1.0, 0.0), (0.0, 0.0, 0.0)))
    uv, _ = cam.project(np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, 0.1]]))
    assert uv[1, 0] > uv[0, 0]  # +x to the right
    assert uv[2, 1] < uv[0, 1]  # +z up, so smaller v


def test_field_of_view_sets_the_focal_length():
    k = Intrinsics.from_fov(90.0, width=800, height=600)
    assert k.fx == pytest.approx(400.0) and k.fy == pytest.approx(400.0)
    assert (k.cx, k.cy) == (399.5, 299.5)
    assert k.hfov_deg == pytest.approx(90.0)
    assert Camera(k, CameraPose.look_at((0, -1, 0), (0, 0, 0))).frame_shape == (600, 800)


@pytest.mark.parametrize(
    "make",
    [
        lambda: Intrinsics(width=0),
        lambda: Intrinsics(height=-3),
        lambda: Intrinsics(width=800.5),
        lambda: Intrinsics(fx=-1.0),
        lambda: Intrinsics(fy=float("nan")),
        lambda: Intrinsics(cx=float("inf")),
        lambda: Intrinsics.from_fov(0.0),
        lambda: Intrinsics.from_fov(180.0),
        lambda: Intrinsics.from_fov(float("nan")),
        lambda: CameraPose.look_at((0, 0, 1), (0, 0, 1)),
        lambda: CameraPose.look_at((0, 0, 1), (0, 0, 0)),  # straight down the up vector
        lambda: CameraPose.look_at((0, 0, 1), (0, 0, 0), up=(0, 0, 0)),
        lambda: CameraPose(np.zeros(3), 2.0 * np.eye(3)),
        lambda: CameraPose(np.zeros(3), np.diag([1.0, 1.0, -1.0])),  # a reflection
        lambda: CameraPose(np.zeros(2), np.eye(3)),
        lambda: camera_preset("no-such-camera"),
        lambda: CAMERA_PRESETS["two-handed"].project(np.zeros((4, 2))),
    ],
)
def test_bad_camera_parameters_are_refused(make):
    with pytest.raises(InvalidParameter):
        make()


def test_there_is_a_preset_for_each_operation():
    assert set(CAMERA_PRESETS) == {"two-handed", "one-handed"} == set(MARKER_PRESETS)
    assert camera_preset("one-handed") is CAMERA_PRESETS["one-handed"]


# --- the presets see the tracked markers of the scripted scenarios -----------------------


@pytest.fixture(scope="module")
def model():
    return build_model(scenario_spec())


def _states(model, table, make_control, name, every_steps):
    """Positions every `every_steps` steps of a scripted scenario (seed 0), with the rest sheet."""
    script = table[name]
    control = make_control(model, script)
    state = perturbed_rest(model, np.random.default_rng(0), 0.001, 0.004)
    qs = [model.particle_q_rest.copy()]
    simulate(model, state, control, script.poses[-1].time_s,
             on_step=lambda s: qs.append(s.particle_q.copy()) if s.step % every_steps == 0 else None)
    return qs


@pytest.fixture(scope="module")
def scenario_states(model):
    return {
        # The shortest two-handed script goes D-free straight to A: the steep arch is the hard case.
        "two-handed": _states(model, TWO_HAND_SCRIPTS, two_hand_control, "precurve-up", 20),
        # The fast swing sweeps the sheet through its whole range and flips the free end.
        "one-handed": _states(model, ONE_HAND_SCRIPTS, one_hand_control, "swing-fast", 20),
    }


@pytest.mark.parametrize("kind", ["two-handed", "one-handed"])
def test_presets_keep_every_tracked_marker_in_frame_and_apart(model, scenario_states, kind):
    cam = camera_preset(kind)
    for q in scenario_states[kind]:
        pts = np.concatenate([marker_points(model, q, layout) for layout in MARKER_PRESETS[kind]])
        uv, depth = cam.project(pts)
        assert np.all(depth > 0.1)
        assert np.all(cam.inside(uv, margin_px=20.0)), uv
        gaps = np.linalg.norm(uv[:, None] - uv[None], axis=-1) + np.eye(len(uv)) * 1e9
        assert gaps.min() >= 25.0  # room for a 32×32 tracking window around each


def test_the_two_handed_preset_sees_the_printed_side_of_every_dot(model, scenario_states):
    cam = camera_preset("two-handed")
    for q in scenario_states["two-handed"]:
        for layout in MARKER_PRESETS["two-handed"]:
            p = marker_points(model, q, layout)
            view = (cam.eye - p) / np.linalg.norm(cam.eye - p, axis=1)[:, None]
            assert np.all(np.sum(marker_normals(model, q, layout) * view, axis=1) > 0.1)


@pytest.mark.parametrize("kind", ["two-handed", "one-handed"])
def test_presets_view_the_tracked_edges_obliquely(model, kind):
    # A bend of an edge out of the sheet shows in the image only if the camera is off the
    # plane the edge bends in; it shows as a 2D curve only if the camera is not straight above.
    cam = camera_preset(kind)
    for layout in MARKER_PRESETS[kind]:
        mid = np.append(layout.rest_positions(model).mean(axis=0), 0.0)
        view = (cam.eye - mid) / np.linalg.norm(cam.eye - mid)
        off_plane = abs(view[1]) if layout.edge == "alpha" else abs(view[0])
        assert off_plane > math.sin(math.radians(15.0)), (layout, view)
        assert abs(view[2]) < math.cos(math.radians(20.0)), (layout, view)
