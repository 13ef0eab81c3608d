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
from paperviz.view.sheet import (BAND_COLORS, BAND_EDGES_PER_M, FLAT_BAND, SheetColouring, area_m2, band_of,
                                 node_curvature)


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


def band_areas(model, q) -> np.ndarray:
    return np.array([area_m2(v, f) if len(f) else 0.0 for v, f in SheetColouring(model).bands(q)])


def test_flat_paper_has_no_curvature_and_is_all_in_the_flat_band(model):
    k = node_curvature(model, model.particle_q_rest)
    np.testing.assert_allclose(k, 0.0, atol=1e-9)
    areas = band_areas(model, model.particle_q_rest)
    assert areas[FLAT_BAND] == pytest.approx(area_m2(model.particle_q_rest, model.triangles))
    assert np.count_nonzero(areas) == 1


@pytest.mark.parametrize("along", [0, 1])
def test_a_roll_reads_as_one_over_its_radius_with_its_sign(model, along):
    for radius in (0.25, -0.25, 0.08, -0.08):
        k = node_curvature(model, rolled(model, radius, along))
        np.testing.assert_allclose(k, 1.0 / radius, rtol=0.02)
    for radius in (0.05, -0.05):  # ±20 1/m: all of the sheet in the band of ±20
        areas = band_areas(model, rolled(model, radius, along))
        assert np.flatnonzero(areas).tolist() == [band_of(np.array([1.0 / radius]))[0]]
    assert len(BAND_EDGES_PER_M) == len(BAND_COLORS) - 1


def test_an_arch_is_red_and_a_trough_blue(model):
    """The colours follow the sign: convex toward the top side (shape A's arch) warm red,
    concave (a trough) blue, flat paper neither."""
    def colour(radius):
        areas = band_areas(model, rolled(model, radius, 0))
        return np.array(BAND_COLORS[int(np.argmax(areas))], dtype=int)

    arch, trough, flat = colour(0.1), colour(-0.1), np.array(BAND_COLORS[FLAT_BAND])
    assert arch[0] > arch[2] + 60 and trough[2] > trough[0] + 60
    assert abs(int(flat[0]) - int(flat[2])) < min(arch[0] - arch[2], trough[2] - trough[0])  # paper, less tinted


def fan(model, gain_per_m2: float = 200.0) -> np.ndarray:
    """A smooth sheet whose curvature runs from concave to convex along β: each row of
    particles rolled along α onto a circle of curvature κ = g·y (1/m), so every band's edge is
    crossed between two rows of particles."""
    q = model.particle_q_rest.copy()
    s, k = q[:, 0].copy(), gain_per_m2 * q[:, 1]
    bent = np.abs(k) > 1e-9
    kb = np.where(bent, k, 1.0)
    q[:, 0] = np.where(bent, np.sin(kb * s) / kb, s)
    q[:, 2] = np.where(bent, (np.cos(kb * s) - 1.0) / kb, 0.0)
    return q


def boundary_edges(faces: np.ndarray) -> np.ndarray:
    """The edges used by one triangle only: a band's outline."""
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    unique, counts = np.unique(e, axis=0, return_counts=True)
    return unique[counts == 1]


def band_meetings(bands) -> list[tuple[np.ndarray, np.ndarray]]:
    """The edges where two bands meet (an edge of both outlines; the sheet's own border is in
    one outline only), as their two end points."""
    outlines = {}
    for band, (v, f) in enumerate(bands):
        for a, b in boundary_edges(f) if len(f) else ():
            pa, pb = v[a].astype(np.float64), v[b].astype(np.float64)
            outlines.setdefault(tuple(np.round((pa + pb) / 2, 6)), []).append((band, pa, pb))
    met = [seen for seen in outlines.values() if len(seen) == 2]
    assert all(a[0] != b[0] for a, b in met)
    return [(pa, pb) for (_, pa, pb), _ in met]


def triangle_edge_middles(model, q) -> set:
    return {tuple(np.round((q[a] + q[b]) / 2, 6)) for t in model.triangles.tolist()
            for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}


def test_band_edges_follow_the_curvature_levels_across_the_triangles(model):
    """A curvature rising smoothly along β (κ = g·y, on the flat sheet) puts every band edge on
    its level's line y = level / g, across the triangles: never along a triangle's edge."""
    q = model.particle_q_rest
    gain = 200.0
    met = band_meetings(SheetColouring(model).bands(q, curvature=gain * q[:, 1]))
    assert len(met) > 50
    middles = triangle_edge_middles(model, q)
    levels = np.asarray(BAND_EDGES_PER_M)
    for pa, pb in met:
        assert tuple(np.round((pa + pb) / 2, 6)) not in middles, "two bands meet along a triangle's edge"
        assert np.min(np.abs(gain * pa[1] - levels)) < 1e-3 and abs(pa[1] - pb[1]) < 1e-6


def test_a_smoothly_bent_sheet_has_no_band_edge_along_a_triangle(model):
    q = fan(model)
    k = node_curvature(model, q)
    assert k.min() < BAND_EDGES_PER_M[0] and k.max() > BAND_EDGES_PER_M[-1]
    met = band_meetings(SheetColouring(model).bands(q))
    middles = triangle_edge_middles(model, q)
    assert len(met) > 50 and not any(tuple(np.round((pa + pb) / 2, 6)) in middles for pa, pb in met)


def test_the_bands_share_out_the_sheet_once(model):
    q = rolled(model, 0.12, 0) + np.random.default_rng(0).normal(0, 0.002, (model.particle_count, 3))
    bands = SheetColouring(model).bands(q)
    assert len(bands) == len(BAND_COLORS)
    assert sum(area_m2(v, f) for v, f in bands if len(f)) == pytest.approx(area_m2(q, model.triangles), rel=1e-5)
    for v, f in bands:
        assert v.dtype == np.float32 and f.dtype == np.uint32 and (not len(f) or f.max() < len(v))
        assert len(np.unique(f)) == len(v)  # every vertex sent is used: shared, not repeated


def test_what_a_frame_sends_of_the_sheet_stays_small(model):
    """Every band's vertices and faces go to every browser with every frame: the most curved
    sheet (every band on it) stays within 48 KB, 1.4 MB/s at 30 frames a second at worst; a
    sheet of one or two bands within about twice what the old whole-triangle bands sent."""
    worst = sum(v.nbytes + f.nbytes for v, f in SheetColouring(model).bands(fan(model, 400.0)))
    assert worst < 48_000
    plain = sum(v.nbytes + f.nbytes for v, f in SheetColouring(model).bands(rolled(model, 0.12, 0)))
    assert plain < 2 * model.particle_count * 12 + len(model.triangles) * 12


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


def test_a_flat_sheet_with_noisy_positions_reads_flat_not_speckled(model):
    """Second differences amplify a sub-millimetre jitter of the particles (a recording's
    rounding, the solver) into curvature: the smoothed field keeps a flat sheet in the flat
    band instead of specks of colour."""
    q = model.particle_q_rest + np.random.default_rng(1).normal(0.0, 0.0002, (model.particle_count, 3))
    raw = node_curvature(model, q)
    assert np.mean(np.abs(raw) > BAND_EDGES_PER_M[FLAT_BAND]) > 0.05  # unsmoothed: specks
    areas = band_areas(model, q)
    assert areas[FLAT_BAND] > 0.97 * areas.sum()
