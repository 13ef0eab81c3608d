"""Curvature of the marked edge in the image: a parametric natural cubic spline through 4 dots.

The spline r(t) = (u(t), v(t)) passes through the 4 marker centres with the chord-length
parameter t (t_0 = 0, t_{i+1} = t_i + |P_{i+1} − P_i|), so t is close to arc length in
pixels. Its curvature at the two interior markers says how, and which way, the edge is
bent as the camera sees it (perspective turns a 3-D bend into a 2-D curvature).

Sign convention: κ = (u'v'' − v'u'') / |r'|³ in image coordinates (u right, v down).
Because v points down, κ > 0 means the curve turns clockwise on screen: it bulges to the
left of the direction of travel (first → last marker) and its centre of curvature is on
the right. With markers ordered by increasing u (left to right, as ``tracker.acquire``
orders a near-horizontal edge), κ > 0 is an edge bulging up on screen (toward −v, a ∩);
ordered by increasing v (top to bottom), κ > 0 bulges right (toward +u). Reversing the
marker order flips the sign.

Natural end conditions force the spline's curvature to 0 at the end markers, so on a
uniformly curved edge the interior curvature comes out 6/5 too large in the small-arc
limit (equally spaced points on y = c·x² give second derivatives 2.4·c instead of 2·c).
Reported curvatures are multiplied by 5/6 (``END_CORRECTION``) so 4 equally spaced points
on a circle of radius R read 1/R. The residual reads high and grows with the turning angle
between the first and last marker: +0.5 % at 0.5 rad, +1.9 % at 1 rad, +4.4 % at 1.5 rad,
+8 % at 2 rad, +13 % at 2.5 rad, +22 % at π rad (a half circle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from paperviz.errors import InvalidParameter

# Undoes the 6/5 inflation of interior curvature by the natural end conditions (see above).
END_CORRECTION = 5.0 / 6.0
# Consecutive markers closer than this (pixels) make the chord-length parameter degenerate.
MIN_CHORD_PX = 1e-6


@dataclass(frozen=True)
class SplineFit:
    """The spline through 4 marker centres and its curvature at the interior markers.

    Attributes
    ----------
    points : (4, 2) float64
        The marker centres ``(u, v)`` in pixels, in the order given.
    curvature_px : (2,) float64
        Signed curvature at markers 1 and 2 in 1/px, × ``END_CORRECTION`` (see the
        module docstring for the sign). NaN for degenerate input.
    bend : float
        Dimensionless: mean of ``curvature_px`` × ``length_px``; about the edge's turning
        angle in radians between the first and last marker. NaN for degenerate input.
    length_px : float
        Sum of the three chord lengths, pixels.
    curvature_vectors : (2, 2) float64
        d²r/ds² at markers 1 and 2 (s = arc length), 1/px, × ``END_CORRECTION``: it
        points to the centre of curvature and its length is ``|curvature_px|``.
    """

    points: np.ndarray
    curvature_px: np.ndarray
    bend: float
    length_px: float
    curvature_vectors: np.ndarray

    @property
    def is_valid(self) -> bool:
        """False when the input was degenerate (non-finite or coincident points)."""
        return math.isfinite(self.bend)


def _as_points(points: object) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.shape != (4, 2):
        raise InvalidParameter("points", getattr(p, "shape", points), "a (4, 2) array of (u, v) pixel positions")
    return p


def _degenerate(p: np.ndarray, length: float) -> SplineFit:
    nan2 = np.full(2, np.nan)
    return SplineFit(p, nan2, math.nan, length, np.full((2, 2), np.nan))


def fit_spline(points: object) -> SplineFit:
    """Fit the parametric natural cubic spline through 4 points in closed form (≈10 µs).

    The natural spline's second derivatives M_1, M_2 at the interior knots (M_0 = M_3 = 0)
    solve, per coordinate, the 2×2 system
    ``2(h0+h1)·M1 + h1·M2 = 6(d1 − d0)``, ``h1·M1 + 2(h1+h2)·M2 = 6(d2 − d1)``
    with chord lengths h_i and unit chord directions d_i.

    Parameters
    ----------
    points : (4, 2) float64
        Marker centres ``(u, v)`` in pixels, ordered along the edge.

    Returns
    -------
    SplineFit
        For degenerate input (any coordinate not finite, or two consecutive points
        closer than ``MIN_CHORD_PX``) the curvatures and ``bend`` are NaN (and a
        curvature is NaN at a knot where the spline has a cusp, r' = 0); nothing is
        raised, so a per-frame caller treats that frame as "not measured".

    Raises
    ------
    InvalidParameter
        ``points`` is not of shape (4, 2).
    """
    p = _as_points(points)
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = p.tolist()
    ax, ay = x1 - x0, y1 - y0
    bx, by = x2 - x1, y2 - y1
    cx, cy = x3 - x2, y3 - y2
    h0 = math.hypot(ax, ay)
    h1 = math.hypot(bx, by)
    h2 = math.hypot(cx, cy)
    length = h0 + h1 + h2
    if not (h0 >= MIN_CHORD_PX and h1 >= MIN_CHORD_PX and h2 >= MIN_CHORD_PX and math.isfinite(length)):
        return _degenerate(p, length)
    # Unit chord directions (the divided differences of a chord-length parametrisation).
    ax, ay, bx, by, cx, cy = ax / h0, ay / h0, bx / h1, by / h1, cx / h2, cy / h2
    r1x, r1y = 6.0 * (bx - ax), 6.0 * (by - ay)
    r2x, r2y = 6.0 * (cx - bx), 6.0 * (cy - by)
    a = 2.0 * (h0 + h1)
    c = 2.0 * (h1 + h2)
    det = a * c - h1 * h1  # >= 3·h1² > 0: the system is diagonally dominant
    m1x = (c * r1x - h1 * r2x) / det
    m1y = (c * r1y - h1 * r2y) / det
    m2x = (a * r2x - h1 * r1x) / det
    m2y = (a * r2y - h1 * r1y) / det
    # r'(t_i) from the segment starting at knot i: d_i − h_i·(2·M_i + M_{i+1})/6, M_3 = 0.
    t1x = bx - h1 * (2.0 * m1x + m2x) / 6.0
    t1y = by - h1 * (2.0 * m1y + m2y) / 6.0
    t2x = cx - h2 * m2x / 3.0
    t2y = cy - h2 * m2y / 3.0
    k1, v1x, v1y = _curvature(t1x, t1y, m1x, m1y)
    k2, v2x, v2y = _curvature(t2x, t2y, m2x, m2y)
    k1 *= END_CORRECTION
    k2 *= END_CORRECTION
    return SplineFit(
        points=p,
        curvature_px=np.array((k1, k2)),
        bend=0.5 * (k1 + k2) * length,
        length_px=length,
        curvature_vectors=np.array(((v1x, v1y), (v2x, v2y))) * END_CORRECTION,
    )


def _curvature(tx: float, ty: float, mx: float, my: float) -> tuple[float, float, float]:
    """Signed curvature and d²r/ds² from r' = (tx, ty) and r'' = (mx, my) (any parameter)."""
    speed2 = tx * tx + ty * ty
    if not speed2 > 0.0:  # a cusp: the spline stops at the knot, curvature is undefined
        return math.nan, math.nan, math.nan
    kappa = (tx * my - ty * mx) / (speed2 * math.sqrt(speed2))
    # The part of r'' normal to r', divided by |r'|², is d²r/ds².
    along = (mx * tx + my * ty) / speed2
    return kappa, (mx - along * tx) / speed2, (my - along * ty) / speed2


def fit_spline_reference(points: object) -> SplineFit:
    """Slow, obviously correct twin of ``fit_spline`` built on scipy (for tests).

    ``scipy.interpolate.CubicSpline(t, points, bc_type="natural")`` on the chord-length
    parameter, differentiated at the interior knots; same corrections and conventions.
    """
    from scipy.interpolate import CubicSpline

    p = _as_points(points)
    h = np.linalg.norm(np.diff(p, axis=0), axis=1)
    length = float(h.sum())
    if not (np.all(h >= MIN_CHORD_PX) and np.isfinite(length)):
        return _degenerate(p, length)
    t = np.concatenate(([0.0], np.cumsum(h)))
    spline = CubicSpline(t, p, bc_type="natural", axis=0)
    d1 = spline(t[1:3], 1)
    d2 = spline(t[1:3], 2)
    speed = np.linalg.norm(d1, axis=1)
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed**3
    unit = d1 / speed[:, None]
    normal_part = d2 - np.sum(d2 * unit, axis=1)[:, None] * unit
    vectors = normal_part / speed[:, None] ** 2
    kappa = kappa * END_CORRECTION
    return SplineFit(
        points=p,
        curvature_px=kappa,
        bend=float(kappa.mean() * length),
        length_px=length,
        curvature_vectors=vectors * END_CORRECTION,
    )


def sample_spline(points: object, n: int = 24) -> np.ndarray:
    """(n, 2) points along the same natural spline through the 4 markers (for drawing it).

    Degenerate input (see fit_spline) gives the markers themselves, joined straight.
    """
    from scipy.interpolate import CubicSpline

    p = _as_points(points)
    h = np.hypot(*np.diff(p, axis=0).T)
    if not np.all(np.isfinite(p)) or np.any(h < MIN_CHORD_PX):
        return p.copy()
    t = np.concatenate([[0.0], np.cumsum(h)])
    return CubicSpline(t, p, bc_type="natural")(np.linspace(0.0, t[-1], max(2, int(n))))
