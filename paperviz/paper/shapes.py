"""The five canonical sheet shapes (seed paper, Fig. 3) from the signed edge curvatures.

Signs are material: an edge's curvature is positive when the sheet's top side (the side
facing +z when it lies flat) is convex along it. For a sheet held roughly level that is
"convex toward +z" as the paper defines the shapes, and it stays meaningful when the sheet
hangs steeply.

| shape | meaning |
| A | α convex toward +z (arched up: the goal, taut along β) |
| B | α convex toward −z |
| C | flat: neither edge curved |
| D | β convex toward +z (sagging from the grip: the start) |
| E | β convex toward −z |
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from paperviz.paper.kernels import edge_curvatures_kernel
from paperviz.paper.model import SheetModel

SHAPES = ("A", "B", "C", "D", "E")

# Below this total turning (rad) along both edges the sheet counts as flat (shape C).
FLAT_BEND_RAD = 0.3


@dataclass(frozen=True)
class EdgeCurvatures:
    """Signed mean curvatures (1/m) and bends (curvature × edge length, rad) of the edges.

    alpha_edges / beta_edges: per edge (α at y min, y max; β at x min, x max).
    alpha, beta: the means of the two edges of each kind.
    """

    alpha_edges: tuple[float, float]
    beta_edges: tuple[float, float]
    alpha_length_m: float
    beta_length_m: float

    @property
    def alpha(self) -> float:
        return 0.5 * (self.alpha_edges[0] + self.alpha_edges[1])

    @property
    def beta(self) -> float:
        return 0.5 * (self.beta_edges[0] + self.beta_edges[1])

    @property
    def alpha_bend(self) -> float:
        return self.alpha * self.alpha_length_m

    @property
    def beta_bend(self) -> float:
        return self.beta * self.beta_length_m

    def to_dict(self) -> dict:
        d = asdict(self)
        d.update(alpha=self.alpha, beta=self.beta, alpha_bend=self.alpha_bend, beta_bend=self.beta_bend)
        return d


def top_normals(model: SheetModel, q: np.ndarray) -> np.ndarray:
    """(N, 3) unit normals of the sheet's top side at every particle."""
    g = q.reshape(model.ny, model.nx, 3)
    tx = np.gradient(g, axis=1)
    ty = np.gradient(g, axis=0)
    n = np.cross(tx, ty).reshape(-1, 3)
    return n / np.maximum(np.linalg.norm(n, axis=1), 1e-12)[:, None]


def signed_edge_curvature(points: np.ndarray, normals: np.ndarray) -> float:
    """Mean signed curvature (1/m) of a polyline (P, 3), positive when convex toward the normals.

    At each interior vertex the discrete curvature vector 2·(t̂₂ − t̂₁)/(|t₁| + |t₂|) points to
    the centre of curvature; convex toward the top side means it points against the normal.
    """
    t = np.diff(points, axis=0)
    seg = np.linalg.norm(t, axis=1)
    t_hat = t / np.maximum(seg, 1e-12)[:, None]
    ell = 0.5 * (seg[:-1] + seg[1:])
    k_vec = (t_hat[1:] - t_hat[:-1]) / np.maximum(ell, 1e-12)[:, None]
    k_signed = -np.sum(k_vec * normals[1:-1], axis=1)
    return float(np.sum(k_signed * ell) / max(np.sum(ell), 1e-12))


def edge_curvatures(model: SheetModel, q: np.ndarray) -> EdgeCurvatures:
    """Signed curvatures of the α and β edges of positions q: (N, 3) (numba fast path)."""
    a0, a1, b0, b1 = edge_curvatures_kernel(q, model.nx, model.ny)
    return EdgeCurvatures((a0, a1), (b0, b1), model.spec.size_x_m, model.spec.size_y_m)


def edge_curvatures_reference(model: SheetModel, q: np.ndarray) -> EdgeCurvatures:
    """The same with numpy, for tests to check the fast path against."""
    normals = top_normals(model, q)
    alpha = tuple(signed_edge_curvature(q[ids], normals[ids]) for ids in (model.edge_alpha(0), model.edge_alpha(1)))
    beta = tuple(signed_edge_curvature(q[ids], normals[ids]) for ids in (model.edge_beta(0), model.edge_beta(1)))
    return EdgeCurvatures(alpha, beta, model.spec.size_x_m, model.spec.size_y_m)  # type: ignore[arg-type]


def classify_bends(alpha_bend: float, beta_bend: float, flat_bend_rad: float = FLAT_BEND_RAD) -> str:
    """Shape letter from the edge bends (rad): the more curved edge and its sign decide."""
    if abs(alpha_bend) < flat_bend_rad and abs(beta_bend) < flat_bend_rad:
        return "C"
    if abs(alpha_bend) >= abs(beta_bend):
        return "A" if alpha_bend > 0 else "B"
    return "D" if beta_bend > 0 else "E"


def classify(model: SheetModel, q: np.ndarray, flat_bend_rad: float = FLAT_BEND_RAD) -> str:
    """Shape letter (A–E) of the sheet at positions q: (N, 3)."""
    c = edge_curvatures(model, q)
    return classify_bends(c.alpha_bend, c.beta_bend, flat_bend_rad)


def compress_sequence(letters: list[str]) -> list[str]:
    """The sequence with consecutive repeats removed: D D B B C A → D B C A."""
    out: list[str] = []
    for s in letters:
        if not out or out[-1] != s:
            out.append(s)
    return out
