"""The sheet drawn coloured by its signed curvature, in a few colour bands.

A 3D viewer that colours whole meshes (viser's) shows a curvature map as one mesh per band:
each triangle goes to the band of its curvature. Curvature here is, at each particle, the
larger in size of the curvatures along its two grid lines (κ_x along α, κ_y along β, from
second differences), with its sign: positive where the top side is convex (an arch seen
from above), negative where it is concave, as the shapes A–E are named by the more curved
edge and its sign. A triangle takes the mean of its corners.
"""

from __future__ import annotations

import numpy as np

from paperviz.paper.model import SheetModel
from paperviz.paper.shapes import top_normals

# Band edges (1/m) of |κ|: flat paper, gently, clearly and strongly bent (a 10 cm radius is
# 10 1/m; the sagging A4 sheet bends ≈ 5–15 1/m, a crease far more).
BAND_EDGES_PER_M = (-15.0, -6.0, -2.0, 2.0, 6.0, 15.0)
# One colour per band, concave (blue) through flat (paper white) to convex (red).
BAND_COLORS = (
    (33, 102, 172),
    (103, 169, 207),
    (190, 220, 235),
    (245, 245, 240),
    (250, 205, 180),
    (239, 138, 98),
    (178, 24, 43),
)
BAND_LABELS = ("concave, strongly", "concave", "concave, gently", "flat", "convex, gently", "convex", "convex, strongly")


def node_curvature(model: SheetModel, q: np.ndarray) -> np.ndarray:
    """(N,) signed curvature (1/m) at every particle of positions q: (N, 3), the larger of κ_x
    and κ_y in size.

    κ along a grid line is −(q₊ − 2q + q₋)·n / h² with n the top normal; the border rows and
    columns take their inner neighbour's value.
    """
    nx, ny = model.nx, model.ny
    hx, hy = model.spec.spacing_x_m, model.spec.spacing_y_m
    g = np.asarray(q, dtype=np.float64).reshape(ny, nx, 3)
    n = top_normals(model, q).reshape(ny, nx, 3)
    kx = np.zeros((ny, nx))
    ky = np.zeros((ny, nx))
    if nx >= 3:
        d2 = g[:, 2:] - 2.0 * g[:, 1:-1] + g[:, :-2]
        kx[:, 1:-1] = -np.sum(d2 * n[:, 1:-1], axis=2) / (hx * hx)
        kx[:, 0], kx[:, -1] = kx[:, 1], kx[:, -2]
    if ny >= 3:
        d2 = g[2:] - 2.0 * g[1:-1] + g[:-2]
        ky[1:-1] = -np.sum(d2 * n[1:-1], axis=2) / (hy * hy)
        ky[0], ky[-1] = ky[1], ky[-2]
    return np.where(np.abs(kx) >= np.abs(ky), kx, ky).reshape(-1)


def triangle_bands(model: SheetModel, q: np.ndarray) -> np.ndarray:
    """(T,) int band index (0 … len(BAND_COLORS) − 1) of every triangle of model.triangles."""
    k = node_curvature(model, q)[model.triangles].mean(axis=1)
    return np.searchsorted(np.asarray(BAND_EDGES_PER_M), k)


def band_faces(model: SheetModel, q: np.ndarray) -> list[np.ndarray]:
    """One (T_b, 3) uint32 face array per band: the triangles whose curvature falls in it."""
    bands = triangle_bands(model, q)
    tris = model.triangles.astype(np.uint32)
    return [tris[bands == b] for b in range(len(BAND_COLORS))]
