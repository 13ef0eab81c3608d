"""Marker layouts as data: black dots printed along an edge of the sheet, and where they are.

A layout places `count` dots of `diameter_m` on the sheet's top side, `inset_m` in from an
edge, at equal intervals between `margin_m` from either corner. On a deformed sheet a printed
point follows the bilinear interpolation of the four particles of the grid cell it was
printed in (rest coordinates → deformed positions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from paperviz.errors import InvalidParameter
from paperviz.paper.model import SheetModel

EDGES = ("alpha", "beta")


def _length(name: str, value: object, allowed: str) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidParameter(name, value, allowed)
    v = float(value)
    if not math.isfinite(v):
        raise InvalidParameter(name, value, allowed)
    return v


@dataclass(frozen=True)
class MarkerLayout:
    """Dots printed along one edge.

    edge: "alpha" (parallel to x) or "beta" (parallel to y).
    side: 0 for the α edge at y min / the β edge at x min, 1 for the other one.
    count: number of dots (≥ 4, the fewest a cubic spline needs), ordered by increasing x
        (α) or y (β).
    diameter_m: dot diameter (m). inset_m: dot centres' distance in from the edge (m).
    margin_m: distance of the first and last dot centres from the corners along the edge (m).
    """

    edge: str
    side: int
    count: int = 4
    diameter_m: float = 0.008
    inset_m: float = 0.012
    margin_m: float = 0.02

    def __post_init__(self) -> None:
        if self.edge not in EDGES:
            raise InvalidParameter("edge", self.edge, "'alpha' or 'beta'")
        if isinstance(self.side, (bool, np.bool_)) or self.side not in (0, 1):
            raise InvalidParameter("side", self.side, "0 (y min for α, x min for β) or 1")
        c = self.count
        if isinstance(c, (bool, np.bool_)) or not isinstance(c, (int, np.integer)) or not 4 <= c <= 256:
            raise InvalidParameter("count", c, "an integer from 4 (a cubic spline's minimum) to 256")
        if _length("diameter_m", self.diameter_m, "a finite diameter > 0 m") <= 0.0:
            raise InvalidParameter("diameter_m", self.diameter_m, "a finite diameter > 0 m")
        r = 0.5 * self.diameter_m
        for name in ("inset_m", "margin_m"):
            value = getattr(self, name)
            if _length(name, value, f"a finite distance ≥ the dot radius {r} m") < r:
                raise InvalidParameter(name, value, f"a finite distance ≥ the dot radius {r} m (the dot must be on the paper)")

    @property
    def radius_m(self) -> float:
        return 0.5 * self.diameter_m

    def rest_positions(self, model: SheetModel) -> np.ndarray:
        """(count, 2) float64 rest (x, y) of the dot centres (m) on this model's sheet.

        Raises InvalidParameter if the dots do not fit on the sheet or would overlap.
        """
        x0, x1, y0, y1 = sheet_extent(model)
        along = (x0, x1) if self.edge == "alpha" else (y0, y1)
        across = (y0, y1) if self.edge == "alpha" else (x0, x1)
        length = along[1] - along[0]
        spacing = (length - 2.0 * self.margin_m) / (self.count - 1)
        if spacing <= self.diameter_m or self.inset_m + self.radius_m > across[1] - across[0]:
            raise InvalidParameter(
                "layout", self, f"dots that fit apart on a {x1 - x0:.4g} m × {y1 - y0:.4g} m sheet"
            )
        s = np.linspace(along[0] + self.margin_m, along[1] - self.margin_m, self.count)
        t = np.full(self.count, across[0] + self.inset_m if self.side == 0 else across[1] - self.inset_m)
        return np.stack([s, t] if self.edge == "alpha" else [t, s], axis=1)


def sheet_extent(model: SheetModel) -> tuple[float, float, float, float]:
    """(x min, x max, y min, y max) of the flat rest sheet (m)."""
    q = model.particle_q_rest
    return float(q[:, 0].min()), float(q[:, 0].max()), float(q[:, 1].min()), float(q[:, 1].max())


@dataclass(frozen=True, eq=False)
class SurfaceMap:
    """Fixed rest points (x, y) carried on the deformed sheet by bilinear interpolation.

    ids: (K, 4) int32 particles of each point's grid cell (x0y0, x1y0, x0y1, x1y1).
    weights: (K, 4) float64 bilinear weights; du, dv: (K, 4) float64 weights of the surface
    derivatives along the cell's x and y (the top-side normal is du·q × dv·q).
    """

    ids: np.ndarray
    weights: np.ndarray
    du: np.ndarray
    dv: np.ndarray

    def points(self, q: np.ndarray) -> np.ndarray:
        """(K, 3) deformed positions (m) for particle positions q: (N, 3)."""
        return np.einsum("kj,kjd->kd", self.weights, q[self.ids])

    def normals(self, q: np.ndarray) -> np.ndarray:
        """(K, 3) unit top-side normals for particle positions q: (N, 3)."""
        g = q[self.ids]
        n = np.cross(np.einsum("kj,kjd->kd", self.du, g), np.einsum("kj,kjd->kd", self.dv, g))
        return n / np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]


def surface_map(model: SheetModel, xy: np.ndarray) -> SurfaceMap:
    """The bilinear map of rest points xy: (K, 2) m (clamped into the sheet) onto the grid."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    q0 = model.particle_q_rest
    hx, hy = model.spec.spacing_x_m, model.spec.spacing_y_m
    fx = (xy[:, 0] - q0[0, 0]) / hx
    fy = (xy[:, 1] - q0[0, 1]) / hy
    ix = np.clip(np.floor(fx).astype(np.int64), 0, model.nx - 2)
    iy = np.clip(np.floor(fy).astype(np.int64), 0, model.ny - 2)
    u = np.clip(fx - ix, 0.0, 1.0)
    v = np.clip(fy - iy, 0.0, 1.0)
    a = iy * model.nx + ix
    ids = np.stack([a, a + 1, a + model.nx, a + model.nx + 1], axis=1).astype(np.int32)
    weights = np.stack([(1 - u) * (1 - v), u * (1 - v), (1 - u) * v, u * v], axis=1)
    du = np.stack([-(1 - v), 1 - v, -v, v], axis=1)
    dv = np.stack([-(1 - u), -u, 1 - u, u], axis=1)
    return SurfaceMap(ids, weights, du, dv)


def _check_q(model: SheetModel, q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=np.float64)
    if q.shape != (model.particle_count, 3):
        raise InvalidParameter("q", q.shape, f"a ({model.particle_count}, 3) array of particle positions (m)")
    return q


def marker_points(model: SheetModel, q: np.ndarray, layout: MarkerLayout) -> np.ndarray:
    """(count, 3) float64 world positions (m) of the dot centres on the deformed sheet q: (N, 3)."""
    return surface_map(model, layout.rest_positions(model)).points(_check_q(model, q))


def marker_normals(model: SheetModel, q: np.ndarray, layout: MarkerLayout) -> np.ndarray:
    """(count, 3) float64 unit normals of the sheet's top side at the dot centres, q: (N, 3)."""
    return surface_map(model, layout.rest_positions(model)).normals(_check_q(model, q))


MARKER_PRESETS: dict[str, tuple[MarkerLayout, ...]] = {
    # The corner dots of two edges must stay ≥ 25 px apart for 32×32 tracking windows: with the
    # default 20 mm margin the nearest α and β dots are only 11 mm apart, so these use 30 mm.
    "two-handed": (
        MarkerLayout("alpha", 0, margin_m=0.03),
        MarkerLayout("beta", 1, margin_m=0.03),
    ),
    "one-handed": (MarkerLayout("beta", 1),),
}


def marker_preset(name: str) -> tuple[MarkerLayout, ...]:
    """The tracked marker layouts of an operation: "two-handed" or "one-handed"."""
    if name not in MARKER_PRESETS:
        raise InvalidParameter("markers", name, "one of " + ", ".join(MARKER_PRESETS))
    return MARKER_PRESETS[name]
