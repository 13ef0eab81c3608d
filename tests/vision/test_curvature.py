"""Spline curvature of 4 image points: straight reads 0, circles read 1/R, signs mean a side."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from paperviz.errors import InvalidParameter
from paperviz.vision.curvature import END_CORRECTION, SplineFit, fit_spline, fit_spline_reference


def on_circle(radius: float, span_rad: float, start_rad: float = 0.0, centre=(400.0, 300.0)) -> np.ndarray:
    """4 equally spaced points on a circle, at angles start … start + span (signed span)."""
    angles = start_rad + span_rad * np.arange(4) / 3
    return np.column_stack((centre[0] + radius * np.cos(angles), centre[1] + radius * np.sin(angles)))


def rotate(points: np.ndarray, angle: float, shift=(0.0, 0.0)) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return points @ np.array([[c, s], [-s, c]]) + np.asarray(shift)


@pytest.mark.parametrize("angle", [0.0, 0.3, math.pi / 2, 2.5, -1.0])
def test_straight_points_have_no_bend(angle):
    line = np.array([[0.0, 0.0], [97.0, 0.0], [230.0, 0.0], [310.0, 0.0]])  # unequal gaps
    fit = fit_spline(rotate(line, angle, (400.0, 300.0)))
    assert abs(fit.bend) < 1e-9
    assert np.abs(fit.curvature_px).max() < 1e-12
    assert fit.length_px == pytest.approx(310.0)


@pytest.mark.parametrize("radius", [40.0, 150.0, 600.0, 5000.0])
@pytest.mark.parametrize("start", [0.0, 0.8, 2.0, 4.4])
@pytest.mark.parametrize("span", [0.1, 0.5, 1.0])
@pytest.mark.parametrize("direction", [1, -1])
def test_points_on_a_circle_read_one_over_the_radius_with_the_traversal_sign(radius, start, span, direction):
    """Angles increasing in (u, v) = clockwise on screen (v down) = positive curvature."""
    fit = fit_spline(on_circle(radius, direction * span, start))
    np.testing.assert_allclose(fit.curvature_px * radius, direction, rtol=0.05)
    assert fit.bend == pytest.approx(direction * span, rel=0.05)
    # d²r/ds² points from each interior marker to the centre and has length 1/R.
    towards_centre = (np.array([400.0, 300.0]) - fit.points[1:3]) / radius**2
    np.testing.assert_allclose(fit.curvature_vectors, towards_centre, rtol=0.05, atol=0.05 / radius)


def test_the_residual_at_large_spans_is_what_the_docstring_says():
    for span, high in [(0.5, 0.005), (1.0, 0.019), (1.5, 0.044), (2.0, 0.080), (math.pi, 0.219)]:
        reading = fit_spline(on_circle(100.0, span)).curvature_px[0] * 100.0
        assert reading == pytest.approx(1.0 + high, abs=0.002)


def test_an_edge_bulging_up_on_screen_is_positive_when_ordered_left_to_right():
    """The caller's mapping: left→right markers, κ > 0 bulges toward −v (up, ∩)."""
    u = np.array([200.0, 320.0, 440.0, 560.0])
    arch = np.column_stack((u, 300.0 + 0.001 * (u - 380.0) ** 2))  # ends lower on screen: a ∩
    cup = np.column_stack((u, 300.0 - 0.001 * (u - 380.0) ** 2))  # ends higher on screen: a ∪
    assert fit_spline(arch).bend > 0 and np.all(fit_spline(arch).curvature_px > 0)
    assert fit_spline(cup).bend < 0 and np.all(fit_spline(cup).curvature_px < 0)
    # Top→bottom markers: κ > 0 bulges toward +u (right on screen).
    v = u - 100.0
    bulge_right = np.column_stack((400.0 - 0.001 * (v - 280.0) ** 2, v))
    assert fit_spline(bulge_right).bend > 0


def test_flipping_the_bend_flips_the_sign():
    points = on_circle(250.0, 0.7, 1.1)
    chord = points[3] - points[0]
    axis = chord / np.linalg.norm(chord)
    relative = points - points[0]
    mirrored = points[0] + 2 * np.outer(relative @ axis, axis) - relative  # across the chord
    a, b = fit_spline(points), fit_spline(mirrored)
    np.testing.assert_allclose(b.curvature_px, -a.curvature_px, rtol=1e-9)
    assert b.bend == pytest.approx(-a.bend, rel=1e-9)


def test_reversing_the_marker_order_flips_the_sign():
    points = np.array([[210.0, 300.0], [330.0, 281.0], [452.0, 279.0], [570.0, 296.0]])
    forward, backward = fit_spline(points), fit_spline(points[::-1])
    np.testing.assert_allclose(backward.curvature_px, -forward.curvature_px[::-1], rtol=1e-9)
    assert backward.bend == pytest.approx(-forward.bend, rel=1e-9)
    np.testing.assert_allclose(backward.curvature_vectors, forward.curvature_vectors[::-1], rtol=1e-9)


def test_the_natural_spline_inflates_a_parabola_by_six_fifths_and_the_fit_undoes_it():
    c = 1e-4
    x = np.array([-150.0, -50.0, 50.0, 150.0])
    fit = fit_spline(np.column_stack((x, c * x**2)))
    np.testing.assert_allclose(fit.curvature_px / END_CORRECTION, 2.4 * c, rtol=2e-3)
    np.testing.assert_allclose(fit.curvature_px, 2.0 * c, rtol=2e-3)


@pytest.mark.parametrize("seed", range(20))
def test_the_closed_form_equals_scipy_natural_cubic_spline(seed):
    rng = np.random.default_rng(seed)
    points = np.cumsum(rng.normal([100.0, 0.0], [30.0, 40.0], (4, 2)), axis=0) + [100.0, 300.0]
    fast, slow = fit_spline(points), fit_spline_reference(points)
    np.testing.assert_allclose(fast.curvature_px / END_CORRECTION, slow.curvature_px / END_CORRECTION, rtol=1e-9)
    np.testing.assert_allclose(fast.curvature_vectors, slow.curvature_vectors, rtol=1e-9, atol=1e-15)
    assert fast.bend == pytest.approx(slow.bend, rel=1e-9)
    assert fast.length_px == pytest.approx(slow.length_px, rel=1e-12)


@pytest.mark.parametrize(
    "points",
    [
        [[0.0, 0.0], [0.0, 0.0], [20.0, 5.0], [40.0, 0.0]],
        [[0.0, 0.0], [10.0, 1.0], [20.0, 5.0], [20.0, 5.0]],
        [[0.0, np.nan], [10.0, 1.0], [20.0, 5.0], [30.0, 0.0]],
        [[0.0, 0.0], [np.inf, 1.0], [20.0, 5.0], [30.0, 0.0]],
    ],
    ids=["first-two-coincide", "last-two-coincide", "nan", "inf"],
)
def test_degenerate_points_give_nan_bend_not_an_exception(points):
    for fit in (fit_spline(points), fit_spline_reference(points)):
        assert isinstance(fit, SplineFit)
        assert math.isnan(fit.bend) and not fit.is_valid
        assert np.isnan(fit.curvature_px).all() and np.isnan(fit.curvature_vectors).all()


@pytest.mark.parametrize("points", [np.zeros((3, 2)), np.zeros((4, 3)), np.zeros(8), [[1, 2], [3, 4]]])
def test_points_of_the_wrong_shape_raise_invalid_parameter(points):
    with pytest.raises(InvalidParameter, match="points"):
        fit_spline(points)


coordinate = st.floats(-2000.0, 2000.0, allow_nan=False, allow_infinity=False)
four_points = st.lists(st.tuples(coordinate, coordinate), min_size=4, max_size=4).map(np.array)


@settings(max_examples=300, deadline=None)
@given(four_points)
def test_finite_distinct_points_never_raise(points):
    assume(np.all(np.linalg.norm(np.diff(points, axis=0), axis=1) >= 1e-3))
    fit = fit_spline(points)
    assert fit.is_valid
    assert np.isfinite(fit.curvature_px).all() and np.isfinite(fit.curvature_vectors).all()


@st.composite
def edge_points(draw) -> np.ndarray:
    """Marker-like points: advancing along u by 5–300 px, with a sideways scatter."""
    gaps = draw(st.lists(st.floats(5.0, 300.0), min_size=3, max_size=3))
    u = np.concatenate(([0.0], np.cumsum(gaps)))
    v = np.array([draw(st.floats(-0.5, 0.5)) * g for g in [gaps[0], *gaps]])
    return np.column_stack((u, v)) + [draw(coordinate), draw(coordinate)]


@settings(max_examples=200, deadline=None)
@given(edge_points(), st.floats(-math.pi, math.pi), coordinate, coordinate)
def test_rotating_and_translating_the_points_leaves_curvature_unchanged(points, angle, du, dv):
    a = fit_spline(points)
    b = fit_spline(rotate(points, angle, (du, dv)))
    scale = 1.0 / a.length_px
    np.testing.assert_allclose(b.curvature_px, a.curvature_px, rtol=1e-6, atol=1e-9 * scale)
    assert b.bend == pytest.approx(a.bend, rel=1e-6, abs=1e-9)
    assert b.length_px == pytest.approx(a.length_px, rel=1e-9)


def test_the_sampled_spline_passes_through_the_markers_and_bows_like_the_edge():
    from paperviz.vision.curvature import sample_spline

    # Four dots on an arc bulging up on screen (toward −v).
    x = np.array([0.0, 100.0, 200.0, 300.0])
    pts = np.stack([x, 50.0 + 0.002 * (x - 150.0) ** 2], axis=1)
    curve = sample_spline(pts, 31)
    assert curve.shape == (31, 2)
    np.testing.assert_allclose(curve[0], pts[0])
    np.testing.assert_allclose(curve[-1], pts[-1])
    dense = sample_spline(pts, 601)  # ≈ 0.5 px apart
    for p in pts[1:3]:  # it passes through the inner dots too
        assert np.min(np.hypot(*(dense - p).T)) < 0.5
    middle = curve[15]
    assert middle[1] < 50.0 + 0.002 * 50.0 ** 2  # above the chord between the inner dots: it bows
    np.testing.assert_allclose(sample_spline(np.zeros((4, 2))), np.zeros((4, 2)))  # degenerate: the dots
