"""The sheet's colours say how it bends; the camera view shows what vision found."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from paperviz.paper.model import build_model
from paperviz.paper.spec import paper_preset
from paperviz.sim.config import TrialConfig
from paperviz.sim.trial import Trial
from paperviz.view.overlay import BLUE, GREEN, RED, camera_overlay, encode_jpeg
from paperviz.view.sheet import BAND_COLORS, BAND_EDGES_PER_M, band_faces, node_curvature, triangle_bands


@pytest.fixture(scope="module")
def model():
    return build_model(paper_preset("A4"))


def rolled(model, radius_m: float, along: int) -> np.ndarray:
    """The flat sheet rolled onto a cylinder: convex toward +z (the top side) for radius > 0."""
    q = model.particle_q_rest.copy()
    s = q[:, along].copy()
    q[:, along] = radius_m * np.sin(s / radius_m)
    q[:, 2] = radius_m * np.cos(s / radius_m) - radius_m
    return q


def test_flat_paper_has_no_curvature_and_is_all_in_the_flat_band(model):
    k = node_curvature(model, model.particle_q_rest)
    np.testing.assert_allclose(k, 0.0, atol=1e-9)
    assert set(triangle_bands(model, model.particle_q_rest)) == {len(BAND_COLORS) // 2}


@pytest.mark.parametrize("along", [0, 1])
def test_a_roll_reads_as_one_over_its_radius_with_its_sign(model, along):
    for radius in (0.25, -0.25, 0.08, -0.08):
        k = node_curvature(model, rolled(model, radius, along))
        np.testing.assert_allclose(k, 1.0 / radius, rtol=0.02)
    convex = triangle_bands(model, rolled(model, 0.05, along))  # 20 1/m: the strongest convex band
    concave = triangle_bands(model, rolled(model, -0.05, along))
    assert set(convex) == {len(BAND_COLORS) - 1} and set(concave) == {0}
    assert len(BAND_EDGES_PER_M) == len(BAND_COLORS) - 1


def test_the_bands_share_out_every_triangle_once(model):
    q = rolled(model, 0.12, 0) + np.random.default_rng(0).normal(0, 0.002, (model.particle_count, 3))
    faces = band_faces(model, q)
    assert len(faces) == len(BAND_COLORS)
    together = np.concatenate(faces)
    assert len(together) == len(model.triangles)
    assert {tuple(sorted(f)) for f in together.tolist()} == {tuple(sorted(f)) for f in model.triangles.tolist()}


@pytest.fixture(scope="module")
def seen():
    """A camera frame of the one-handed trial with what vision found in it."""
    trial = Trial(TrialConfig("one-handed", "vision", "A4"))
    frames = trial.frames()
    f = next(f for f in frames if f.vision is not None and f.time_s >= 1.0)
    frames.close()
    return f


def test_the_overlay_rings_found_markers_green_and_draws_the_spline(seen):
    rgb = camera_overlay(seen.frame, seen.vision, scale=0.5)
    assert rgb.shape == (300, 400, 3) and rgb.dtype == np.uint8
    (edge,) = seen.vision.edges
    assert edge.track.all_found
    for u, v in edge.track.uv * 0.5:
        ring = rgb[int(v) - 7:int(v) + 8, int(u) - 7:int(u) + 8].reshape(-1, 3)
        assert np.any(np.all(np.abs(ring.astype(int) - GREEN) < 40, axis=1)), "no green ring at a found marker"
    blue = np.all(np.abs(rgb.astype(int) - BLUE) < 50, axis=2)
    assert blue.sum() > 50  # the spline between them


def test_a_lost_marker_gets_a_red_ring_and_no_spline(seen):
    from dataclasses import replace

    edge = seen.vision.edges[0]
    found = edge.track.found.copy()
    found[1] = False
    lost = replace(seen.vision, edges=(replace(edge, track=replace(edge.track, found=found), fit=None),))
    rgb = camera_overlay(seen.frame, lost, scale=0.5)
    u, v = edge.track.uv[1] * 0.5
    ring = rgb[int(v) - 7:int(v) + 8, int(u) - 7:int(u) + 8].reshape(-1, 3)
    assert np.any(np.all(np.abs(ring.astype(int) - RED) < 40, axis=1))
    assert not np.any(np.all(np.abs(rgb.astype(int) - BLUE) < 50, axis=2))  # no spline through a lost marker


def test_the_jpeg_decodes_to_the_image(seen):
    rgb = camera_overlay(seen.frame, seen.vision, scale=0.5)
    back = cv2.cvtColor(cv2.imdecode(np.frombuffer(encode_jpeg(rgb, 90), np.uint8), cv2.IMREAD_COLOR),
                        cv2.COLOR_BGR2RGB)
    assert back.shape == rgb.shape and np.abs(back.astype(int) - rgb).mean() < 4
    with pytest.raises(ValueError, match="quality"):
        encode_jpeg(rgb, 0)
    with pytest.raises(ValueError, match="frame"):
        camera_overlay(np.zeros((4, 4, 3), np.uint8), None)
