"""Creases: a fold concentrated on one grid line becomes plastic.

A smooth bend of radius R spreads an angle h/R over every grid line it crosses; a fold is
sub-grid, so its angle piles up on one line while the parallel lines beside it stay nearly
flat. Each step the fold angle of every interior grid edge (the mean of its two hinges) is
compared with its neighbours; an edge past both thresholds creases: its rest angle moves to
most of the fold, its stiffness drops, and an event records where and when.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from paperviz.paper.hinge import hinge_angles, wrap_angle
from paperviz.paper.kernels import fold_hits_kernel
from paperviz.paper.model import HINGE_ALONG_X, SheetModel
from paperviz.paper.state import SheetState


@dataclass(frozen=True)
class CreaseThresholds:
    """fold_angle_rad: the least fold angle on a grid edge that can crease (≈ 57°).
    concentration: the fold must be this many times the larger of its parallel neighbours.
    plastic_fraction: share of the fold angle that stays as the new rest angle.
    softening: factor on the hinge stiffness once creased (a crease is a weak line).
    """

    fold_angle_rad: float = 1.0
    concentration: float = 3.0
    plastic_fraction: float = 0.7
    softening: float = 0.1


@dataclass(frozen=True)
class CreaseEvent:
    """A crease formed: on a grid line parallel to `line` ("x" or "y"), at rest position
    (x_m, y_m) of the creased edge's middle, with the fold angle it had (rad)."""

    step: int
    time_s: float
    fold: int
    line: str
    x_m: float
    y_m: float
    angle_rad: float
    concentration: float

    def to_dict(self) -> dict:
        return asdict(self)


def fold_angles(model: SheetModel, q: np.ndarray, hinge_rest_angle: np.ndarray | None = None) -> np.ndarray:
    """(F,) fold angle (rad) of every interior grid edge, measured from its rest angle."""
    theta = hinge_angles(q, model.hinge_ids)
    if hinge_rest_angle is not None:
        theta = wrap_angle(theta - hinge_rest_angle)
    return 0.5 * (theta[model.fold_hinges[:, 0]] + theta[model.fold_hinges[:, 1]])


def fold_concentration(model: SheetModel, folds: np.ndarray) -> np.ndarray:
    """(F,) |fold| divided by the larger |fold| of its parallel neighbours (inf if both are flat).

    The larger, not the mean: beside a grip one neighbour is held flat, and a smooth bend
    at the root of a clamp must not look like a fold.
    """
    mag = np.abs(folds)
    nb = model.fold_neighbours
    have = nb >= 0
    nb_mag = np.where(have, mag[np.where(have, nb, 0)], 0.0).max(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(nb_mag > 1e-9, mag / nb_mag, np.inf)


@dataclass
class CreaseMonitor:
    """Watches a sheet step by step; turns concentrated folds into plastic creases."""

    model: SheetModel
    thresholds: CreaseThresholds = field(default_factory=CreaseThresholds)
    events: list[CreaseEvent] = field(default_factory=list)

    @property
    def creased(self) -> bool:
        return bool(self.events)

    def update(self, state: SheetState) -> list[CreaseEvent]:
        """Check the state (after a step); apply plasticity in place; return new events.

        Folds are measured from the current rest angles, so a crease's own plastic angle
        is not taken for a new fold (the numba scan, which measures only folds that can
        pass; fold_scan_kernel measures them all, fold_angles/fold_concentration are the
        numpy reference).
        """
        th = self.thresholds
        m = self.model
        folds = np.empty(len(m.fold_hinges))
        conc = np.empty(len(m.fold_hinges))
        hits = fold_hits_kernel(
            state.particle_q, m.hinge_ids, state.hinge_rest_angle, m.fold_hinges, m.fold_neighbours,
            state.hinge_creased, th.fold_angle_rad, th.concentration, folds, conc,
        )
        hinges = m.fold_hinges
        new = []
        for f in hits:
            pair = hinges[f]
            state.hinge_rest_angle[pair] += th.plastic_fraction * folds[f]
            state.hinge_stiffness[pair] *= th.softening
            state.hinge_creased[pair] = True
            x, y = self.model.fold_mid_rest[f]
            new.append(
                CreaseEvent(
                    step=state.step,
                    time_s=state.time_s,
                    fold=int(f),
                    line="x" if self.model.fold_kind[f] == HINGE_ALONG_X else "y",
                    x_m=float(x),
                    y_m=float(y),
                    angle_rad=float(folds[f]),
                    concentration=float(min(conc[f], 1e6)),
                )
            )
        self.events.extend(new)
        return new
