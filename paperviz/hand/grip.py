"""Where the hand holds the sheet in a trial, and where those particles go for a hand pose.

A trial holds a set of particles kinematically (inverse mass 0) and moves them by the pose
the hand's joints reached (hand/drive.py); these classes are that geometry:

- `TwoHandPads`: a pad on the middle rows of each β edge (the edges parallel to y, at
  x = ±W/2), `columns` deep. A pose gives, per hand, how far it moved inward along x, how far
  up, and its wrist tilt about the outer column (positive lifts the sheet where it leaves the
  pad). Overstretching the sheet between the two pads shears their sponges; past the
  friction limit the right pad slips and lets go (`pull_n`, `SlipWatch`).
- `OneHandFingers`: three fingers (the two corners and the middle) on the α edge at y min,
  `rows` deep; the arm pitches about an axis parallel to x `arm_radius_m` behind the grip,
  the middle finger pushes up and the corner fingers go down (in the hand's frame).

The scripted scenarios (control/scripted.py) use the same geometry with poses from tables.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from paperviz.errors import InvalidParameter
from paperviz.hand.grasp import PadSpec, SlipEvent, span_pulls
from paperviz.paper.model import SheetModel


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


@dataclass(frozen=True, eq=False)
class TwoHandPads:
    """Two pads on the middle rows of both β edges; ids: (P,) int32 held particles, the
    left pad's n_left first."""

    model: SheetModel
    ids: np.ndarray
    n_left: int
    pivots: tuple[np.ndarray, np.ndarray]

    @classmethod
    def on(cls, model: SheetModel, columns: int = 2, rows: int = 3) -> "TwoHandPads":
        ny, nx = model.ny, model.nx
        if not 1 <= columns < nx // 2 or not 1 <= rows <= ny:
            raise InvalidParameter("grip", (columns, rows), f"columns < {nx // 2}, rows ≤ {ny}")
        r0 = (ny - rows) // 2
        rr = range(r0, r0 + rows)
        left = [model.index(c, r) for r in rr for c in range(columns)]
        right = [model.index(nx - 1 - c, r) for r in rr for c in range(columns)]
        q0 = model.particle_q_rest
        pivots = (q0[model.index(0, ny // 2)] * [1, 0, 1], q0[model.index(nx - 1, ny // 2)] * [1, 0, 1])
        return cls(model, np.array(left + right, dtype=np.int32), len(left), pivots)

    def targets(self, inward_m, lift_m, tilt_rad) -> np.ndarray:
        """(P, 3) positions of the held particles for a pose: each value a number (the left
        hand's; the right mirrors it) or a (left, right) pair."""
        inward, lift, tilt = (np.broadcast_to(np.asarray(v, dtype=np.float64), (2,)) for v in (inward_m, lift_m, tilt_rad))
        q0 = self.model.particle_q_rest[self.ids]
        piv_l, piv_r = self.pivots
        # Left pad: rotating by −tilt about y raises the inner column for a positive tilt.
        lp = (q0[: self.n_left] - piv_l) @ rot_y(-tilt[0]).T + piv_l + [inward[0], 0.0, lift[0]]
        rp = (q0[self.n_left:] - piv_r) @ rot_y(tilt[1]).T + piv_r + [-inward[1], 0.0, lift[1]]
        return np.concatenate([lp, rp])

    def held_positions(self, pose: dict) -> np.ndarray:
        """(P, 3) held particles for a reached pose {inward_m, lift_m, tilt_rad} (TwoHandDrive)."""
        return self.targets(pose["inward_m"], pose["lift_m"], pose["tilt_rad"])

    @property
    def column_m(self) -> float:
        """Distance between the pads' outer and inner control columns (m)."""
        return float(self.model.spec.spacing_x_m)

    def pull_n(self, held_q: np.ndarray, pad: PadSpec) -> float:
        """Pull (N) on each pad from overstretching the sheet between them (sponge shear),
        for held particles at held_q (P, 3); 0 while the span is slack or bent."""
        n = self.n_left
        rest = self.model.particle_q_rest[self.ids]
        centres_rest = np.stack([rest[:n].mean(axis=0), rest[n:].mean(axis=0)])
        centres_now = np.stack([held_q[:n].mean(axis=0), held_q[n:].mean(axis=0)])
        k = np.full(2, 2.0 * pad.shear_stiffness_n_m)  # two faces per pinch
        return float(np.linalg.norm(span_pulls(centres_rest, centres_now, k)[1]))


class SlipWatch:
    """The two-handed grip's slip: once the pull passes the pads' friction limit the right
    pad lets go (the paper: overstretching makes the fingers slip). held_ids() tells which
    particles are still held."""

    def __init__(self, pads: TwoHandPads, pad: PadSpec) -> None:
        self.pads = pads
        self.pad = pad
        self.slip: SlipEvent | None = None

    def check(self, time_s: float, held_q: np.ndarray) -> SlipEvent | None:
        """Compare the pull at held_q (P, 3) with the limit; returns the slip when it happens."""
        if self.slip is not None:
            return None
        pull = self.pads.pull_n(held_q, self.pad)
        if pull > self.pad.friction_limit_n:
            self.slip = SlipEvent(time_s, "right", pull, self.pad.friction_limit_n)
            return self.slip
        return None

    def held_mask(self) -> np.ndarray:
        """(P,) bool: which of the pads' particles are still held."""
        keep = np.ones(len(self.pads.ids), dtype=bool)
        if self.slip is not None:
            keep[self.pads.n_left:] = False  # the right hand let go
        return keep


@dataclass(frozen=True, eq=False)
class OneHandFingers:
    """Three fingers (corners and middle) on the α edge at y min, `rows` deep; an arm pivots
    about an axis parallel to x, `arm_radius_m` behind the grip."""

    model: SheetModel
    ids: np.ndarray
    middle: np.ndarray
    pivot: np.ndarray

    @classmethod
    def on(cls, model: SheetModel, rows: int = 2, arm_radius_m: float = 0.25) -> "OneHandFingers":
        nx = model.nx
        cols = [0, nx // 2, nx - 1]  # outer fingers at the corners, one in the middle
        ids = np.array([model.index(c, r) for c in cols for r in range(rows)], dtype=np.int32)
        middle = np.array([c == nx // 2 for c in cols for _ in range(rows)])
        pivot = np.array([0.0, model.particle_q_rest[0, 1] - arm_radius_m, 0.0])
        return cls(model, ids, middle, pivot)

    def targets(self, pitch_rad: float, push_m: float, corners_m: float = 0.0) -> np.ndarray:
        """(P, 3) positions of the held particles for an arm pitch, the middle finger raised by
        push_m and the corner fingers lowered by corners_m (in the hand's frame)."""
        dz = np.where(self.middle, push_m, -corners_m)
        p = self.model.particle_q_rest[self.ids] + dz[:, None] * [0.0, 0.0, 1.0]
        return (p - self.pivot) @ rot_x(pitch_rad).T + self.pivot

    def held_positions(self, pose: dict) -> np.ndarray:
        """(P, 3) held particles for a reached pose {pitch_rad, middle_m, corners_m} (OneHandDrive)."""
        return self.targets(pose["pitch_rad"], pose["middle_m"], pose["corners_m"])
