"""The sheet drawn coloured by its signed curvature: a smooth field of contour bands.

A 3D viewer that colours whole meshes (viser's: one colour a mesh, no vertex colours) shows
a colour field as one mesh per colour band. Whole triangles put into bands read as a
sawtooth of triangles that looks like creases, so `SheetColouring` cuts each triangle of the
sheet along the iso-curvature lines between bands (marching triangles on the curvature
interpolated linearly between particles): a band's edge is a contour line across the
triangles, never a triangle's edge, and its vertices are shared within the band so the
viewer shades it smoothly.

Why not a finer display mesh: every band's vertices and faces go to every browser with
every frame (bench/serve.py: ≤ 1 MB/s a client); a 2× finer A4 sheet's faces alone are
≈ 20 KB a frame, 0.6 MB/s at 30 frames a second before any contour or camera image.

Curvature here is, at each particle, the larger in size of the curvatures along its two grid
lines (κ_x along α, κ_y along β, from second differences), with its sign: positive where the
top side is convex (an arch seen from above), negative where it is concave, as the shapes
A–E are named by the more curved edge and its sign.
"""

from __future__ import annotations

import numpy as np

from paperviz.paper.model import SheetModel
from paperviz.paper.shapes import top_normals

# Band edges (1/m): bands 5 1/m wide centred on −25 … 25, the outer two open (a 10 cm radius
# is 10 1/m; the sheets of the two operations bend up to ≈ ±30 1/m, a crease far more).
BAND_STEP_PER_M = 5.0
BAND_EDGES_PER_M = tuple(BAND_STEP_PER_M * (i + 0.5) for i in range(-5, 5))
# One colour per band, concave (blue) through flat (paper) to convex (red): ColorBrewer's
# 11-class RdBu, its white centre toned to cream paper so a flat sheet stands out of a white
# page and its grey floor grid (lit, it still reads as paper, not as a curvature).
BAND_COLORS = (
    (5, 48, 97),
    (33, 102, 172),
    (67, 147, 195),
    (146, 197, 222),
    (209, 229, 240),
    (226, 216, 186),
    (253, 219, 199),
    (244, 165, 130),
    (214, 96, 77),
    (178, 24, 43),
    (103, 0, 31),
)
FLAT_BAND = len(BAND_COLORS) // 2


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


def band_of(k: np.ndarray) -> np.ndarray:
    """Band index (0 … len(BAND_COLORS) − 1) of curvatures k (1/m); a value on an edge goes up."""
    return np.searchsorted(np.asarray(BAND_EDGES_PER_M), k, side="right")


def area_m2(vertices: np.ndarray, faces: np.ndarray) -> float:
    """The area (m²) of a triangle mesh: vertices (V, 3), faces (F, 3) (what a band covers)."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    return 0.5 * float(np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1).sum())


class SheetColouring:
    """The curvature bands of a sheet of `model`, as meshes to draw (see the module docstring).

    `bands(q)` gives one (vertices (V, 3) float32, faces (F, 3) uint32) pair per band of
    BAND_COLORS, an empty pair for a band the sheet does not reach. Each band's vertices are
    shared by its triangles, so a viewer's smooth shading works within it.
    """

    def __init__(self, model: SheetModel) -> None:
        self.model = model
        self.triangles = model.triangles.astype(np.int64)
        # Every undirected edge of the sheet once; each triangle's edges (a→b, b→c, c→a) by id.
        directed = np.stack([self.triangles, np.roll(self.triangles, -1, axis=1)], axis=2).reshape(-1, 2)
        self.edges, tri_edges = np.unique(np.sort(directed, axis=1), axis=0, return_inverse=True)
        self._tri_edges = tri_edges.reshape(-1, 3)

    def smoothed(self, k: np.ndarray) -> np.ndarray:
        """(N,) curvatures k averaged with their grid neighbours ([1 2 1] / 4 along each grid
        line, the border repeated): second differences of positions amplify their noise (a
        recording's rounding, the solver's last iterations) into specks of colour on a flat
        sheet; a bend spread over cells keeps its value, a crease is drawn as a line anyway."""
        g = np.pad(np.asarray(k, dtype=np.float64).reshape(self.model.ny, self.model.nx), 1, mode="edge")
        g = (g[:-2] + 2.0 * g[1:-1] + g[2:]) / 4.0
        g = (g[:, :-2] + 2.0 * g[:, 1:-1] + g[:, 2:]) / 4.0
        return g.reshape(-1)

    def bands(self, q: np.ndarray, curvature: np.ndarray | None = None) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        """The band meshes of positions q: (N, 3) (see the class docstring), coloured by their
        node_curvature, smoothed, or by the (N,) curvature (1/m) given."""
        p = np.asarray(q, dtype=np.float64)
        k = (self.smoothed(node_curvature(self.model, p)) if curvature is None
             else np.asarray(curvature, dtype=np.float64))
        faces, band = self._band_faces(k)
        # Number each band's points from 0 at once: a point's key is (band, point id).
        n_bands = len(BAND_COLORS)
        span = len(p) + len(self.edges) * len(BAND_EDGES_PER_M)
        keys, local = np.unique(band[:, None] * span + faces, return_inverse=True)
        point_band, ids = np.divmod(keys, span)
        first = np.searchsorted(point_band, np.arange(n_bands + 1))
        points = self._points(ids, p, k).astype(np.float32)
        local = local.reshape(-1, 3) - first[band][:, None]
        face_first = np.searchsorted(band, np.arange(n_bands + 1))
        return tuple((points[first[b]:first[b + 1]], local[face_first[b]:face_first[b + 1]].astype(np.uint32))
                     for b in range(n_bands))

    def _points(self, ids: np.ndarray, p: np.ndarray, k: np.ndarray) -> np.ndarray:
        """Positions of point ids: a particle (id < N) or where an edge crosses a level
        (id = N + edge · L + level)."""
        levels = np.asarray(BAND_EDGES_PER_M)
        n_nodes = len(p)
        out = np.empty((len(ids), 3))
        node = ids < n_nodes
        out[node] = p[ids[node]]
        edge, level = np.divmod(ids[~node] - n_nodes, len(levels))
        a, b = self.edges[edge, 0], self.edges[edge, 1]
        t = np.clip((levels[level] - k[a]) / (k[b] - k[a]), 0.0, 1.0)
        out[~node] = p[a] + t[:, None] * (p[b] - p[a])
        return out

    def _band_faces(self, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(F, 3) point ids (see _points) and (F,) band of every face, sorted by band: the
        triangles inside a band whole, and the pieces of those the bands' edges cross
        (marching triangles)."""
        tris = self.triangles
        corner_band = band_of(k)[tris]
        lo, hi = corner_band.min(axis=1), corner_band.max(axis=1)
        cut = np.flatnonzero(lo != hi)
        # Each cut triangle once for every band it spans.
        spans = hi[cut] - lo[cut] + 1
        pair = np.repeat(cut, spans)
        pair_band = lo[pair] + np.arange(len(pair)) - np.repeat(np.cumsum(spans) - spans, spans)
        pieces, piece_band = _clip(pair_band, tris[pair], k[tris[pair]], self._tri_edges[pair], corner_band[pair],
                                   len(k))
        whole = lo == hi
        faces = np.concatenate([tris[whole], pieces])
        band = np.concatenate([lo[whole], piece_band])
        order = np.argsort(band, kind="stable")
        return faces[order], band[order]


def _clip(band: np.ndarray, tris: np.ndarray, kt: np.ndarray, tri_edges: np.ndarray, corner_band: np.ndarray,
          n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """The part of each triangle tris[i] between its band[i]'s two levels, fan-triangulated:
    (F, 3) point ids and (F,) their bands.

    Walking each triangle's edges in order, its polygon is every corner inside the band and
    every crossing of the band's lower and upper level, in the order met: convex, ≤ 5 points.
    """
    levels = np.asarray(BAND_EDGES_PER_M)
    n_levels = len(levels)
    s = len(tris)
    ids = np.zeros((s, 9), dtype=np.int64)
    valid = np.zeros((s, 9), dtype=bool)
    for e in range(3):
        a, b = e, (e + 1) % 3
        ids[:, 3 * e] = tris[:, a]
        valid[:, 3 * e] = corner_band[:, a] == band
        ends = []
        for level in (band - 1, band):  # the band's lower and upper edge
            inside = (level >= 0) & (level < n_levels)
            value = levels[np.clip(level, 0, n_levels - 1)]
            crosses = inside & ((kt[:, a] >= value) != (kt[:, b] >= value))
            ends.append((n_nodes + tri_edges[:, e] * n_levels + level, crosses))
        rising = kt[:, b] > kt[:, a]  # the lower level is met first
        (lo_id, lo_ok), (hi_id, hi_ok) = ends
        ids[:, 3 * e + 1] = np.where(rising, lo_id, hi_id)
        valid[:, 3 * e + 1] = np.where(rising, lo_ok, hi_ok)
        ids[:, 3 * e + 2] = np.where(rising, hi_id, lo_id)
        valid[:, 3 * e + 2] = np.where(rising, hi_ok, lo_ok)
    row, slot = np.nonzero(valid)
    polygon = np.zeros((s, 5), dtype=np.int64)  # the valid points, in order, to the left
    polygon[row, np.cumsum(valid, axis=1)[row, slot] - 1] = ids[row, slot]
    count = valid.sum(axis=1)
    fans = [(j, count > j + 1) for j in range(1, 4)]  # a polygon of ≤ 5 points: ≤ 3 triangles
    faces = np.concatenate([np.stack([polygon[m, 0], polygon[m, j], polygon[m, j + 1]], axis=1) for j, m in fans])
    return faces, np.concatenate([band[m] for _, m in fans])
