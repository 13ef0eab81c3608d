"""Sponge fingertip pads: their figures, which particles a pad covers, and slip.

- `PadSpec`: a pad's footprint, thickness, friction and sponge shear stiffness
  (`SPONGE_PAD`: the figures the trials use, see docs/hand.md).
- `pad_particles`: the particles a pad covers on the flat sheet (the rigs' layout checks).
- `span_pulls`: the pull on each of several grips from overstretching the sheet between
  them, through their pads' sponge shear; a pull past `PadSpec.friction_limit_n` (2·μ·N,
  friction on the pad's two faces) slips the grip (`SlipEvent`). Trials watch their
  two-handed grip this way (hand/grip.py).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from paperviz.errors import InvalidParameter
from paperviz.paper.model import SheetModel

# A particle is under a pad when the pad covers at least this fraction as much of its cell
# (the patch of paper it stands for) as of the most-covered cell: a pad smaller than a cell
# grips the one, two or four particles it sits across, not every neighbour it grazes; a
# large pad grips the cells it covers by 40 % or more.
PAD_SHARE_REL = 0.4
# The footprint is measured on a grid of points: at least 24 a side and 8 per sheet cell.
_FOOTPRINT_SAMPLES = 24
_SAMPLES_PER_CELL = 8


@dataclass(frozen=True)
class PadSpec:
    """A sponge fingertip pad.

    width_m, depth_m: footprint across and along the distal link (m).
    thickness_m: the sponge's thickness, the depth of its contact box (m).
    friction_mu: Coulomb friction coefficient against paper.
    pinch_force_n: normal force (N) each face presses with when the pad pinches the sheet.
    shear_stiffness_n_m: how stiffly one face resists sliding the paper along it before it
        slips (N/m): G·A/thickness of the sponge (see span_pulls).
    """

    width_m: float = 0.015
    depth_m: float = 0.010
    thickness_m: float = 0.005
    friction_mu: float = 0.9
    pinch_force_n: float = 2.0
    shear_stiffness_n_m: float = 600.0

    def __post_init__(self) -> None:
        for name, unit in (
            ("width_m", "m"), ("depth_m", "m"), ("thickness_m", "m"), ("pinch_force_n", "N"),
            ("shear_stiffness_n_m", "N/m"),
        ):
            v = getattr(self, name)
            if not _finite(v) or v <= 0.0:
                raise InvalidParameter(name, v, f"a finite value > 0 {unit}")
        if not _finite(self.friction_mu) or self.friction_mu < 0.0:
            raise InvalidParameter("friction_mu", self.friction_mu, "a finite coefficient ≥ 0")

    @property
    def friction_limit_n(self) -> float:
        """Most tangential force (N) a pinch holds: μ·N on each of its two faces."""
        return 2.0 * self.friction_mu * self.pinch_force_n


def _finite(v: object) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and math.isfinite(v)


# Sponge on paper: μ ≈ 0.8–1.0; a gentle 2 N pinch (the hand can press 28 N); soft
# polyurethane sponge, G ≈ 20 kPa, 15×10 mm and 5 mm thick: G·A/t = 600 N/m per face.
SPONGE_PAD = PadSpec()


def _unit_xy(v: object, name: str) -> np.ndarray:
    try:
        a = np.array(v, dtype=np.float64)
    except (TypeError, ValueError):
        a = np.zeros(0)
    n = float(np.linalg.norm(a)) if a.shape == (2,) and np.all(np.isfinite(a)) else 0.0
    if n < 1e-12:
        raise InvalidParameter(name, v, "a finite non-zero (2,) direction in the sheet's plane")
    return a / n


def pad_footprint_xy(center_rest_xy: np.ndarray, pad: PadSpec, depth_axis_xy=(1.0, 0.0)) -> np.ndarray:
    """(4, 2) corners (m) of a pad's footprint on the flat sheet, in order around it."""
    c = np.asarray(center_rest_xy, dtype=np.float64)
    d = _unit_xy(depth_axis_xy, "depth_axis_xy")
    w = np.array([-d[1], d[0]])
    hd, hw = 0.5 * pad.depth_m * d, 0.5 * pad.width_m * w
    return np.array([c - hd - hw, c + hd - hw, c + hd + hw, c - hd + hw])


def pad_particles(
    model: SheetModel, pad_center_rest_xy: np.ndarray, pad: PadSpec, depth_axis_xy=(1.0, 0.0)
) -> np.ndarray:
    """(P,) int32 sorted ids of the particles under a pad, in rest coordinates; P ≥ 1.

    pad_center_rest_xy: (2,) m, where the pad's centre touches the flat sheet;
    depth_axis_xy: (2,) direction of the pad's depth (its finger's heading) in the sheet plane.
    A particle is under the pad when the footprint covers at least PAD_SHARE_REL as large a
    fraction of its cell (the patch it stands for, half a cell on the border) as of the
    most-covered cell.
    """
    try:
        c = np.array(pad_center_rest_xy, dtype=np.float64)
    except (TypeError, ValueError):
        c = np.zeros(0)
    if c.shape != (2,) or not np.all(np.isfinite(c)):
        raise InvalidParameter("pad_center_rest_xy", pad_center_rest_xy, "a finite (2,) rest position (m)")
    d = _unit_xy(depth_axis_xy, "depth_axis_xy")
    w = np.array([-d[1], d[0]])
    spec = model.spec
    half = np.array([0.5 * spec.size_x_m, 0.5 * spec.size_y_m])
    cell = min(spec.spacing_x_m, spec.spacing_y_m)
    su, sv = np.meshgrid(*(
        ((np.arange(k) + 0.5) / k - 0.5) * extent
        for extent in (pad.depth_m, pad.width_m)
        for k in [max(_FOOTPRINT_SAMPLES, math.ceil(_SAMPLES_PER_CELL * extent / cell))]
    ))
    pts = c + su.reshape(-1, 1) * d + sv.reshape(-1, 1) * w
    on = np.all(np.abs(pts) <= half + 1e-12, axis=1)
    if not np.any(on):
        raise InvalidParameter(
            "pad_center_rest_xy", tuple(c),
            f"a pad position whose footprint touches the {spec.size_x_m * 1e3:.0f}×{spec.size_y_m * 1e3:.0f} mm sheet",
        )
    pts = pts[on]
    # The rest grid is regular and centred: the nearest node is the cell a point lies in.
    ix = np.clip(np.rint((pts[:, 0] + half[0]) / spec.spacing_x_m), 0, model.nx - 1).astype(np.int64)
    iy = np.clip(np.rint((pts[:, 1] + half[1]) / spec.spacing_y_m), 0, model.ny - 1).astype(np.int64)
    counts = np.bincount(iy * model.nx + ix, minlength=model.particle_count)
    # Cells on the border are halves (corners quarters): compare how much of each is covered.
    wx = np.ones(model.nx)
    wx[[0, -1]] = 0.5
    wy = np.ones(model.ny)
    wy[[0, -1]] = 0.5
    coverage = counts / np.outer(wy, wx).ravel()
    return np.flatnonzero(coverage >= PAD_SHARE_REL * coverage.max() * (1 - 1e-9)).astype(np.int32)


# ----------------------------------------------------------------------------- slip


def span_pulls(rest_points: np.ndarray, points: np.ndarray, stiffness_n_m: np.ndarray) -> np.ndarray:
    """(G, 3) pull (N) on each of G grips from overstretching the sheet between them.

    A slack or bent sheet carries no tension; pulled straight and then further, paper
    hardly stretches, so the overpull δ = |p_a − p_b| − |r_a − r_b| of every pair of grips
    goes into the shear of their compliant pads, which pull with k·δ, k the pads in series
    (1/k = 1/k_a + 1/k_b; a rigid jig is inf; a pair of rigid grips is skipped).
    rest_points: (G, 3) grip centres in rest coordinates (the flat sheet, where the straight
    line is the path along the paper); points: (G, 3) where the grips hold them now (m).

    This reads the pads' own kinematics, so it does not depend on how well the solver holds
    the sheet's stiff in-plane strain (see docs/hand.md).
    """
    r = np.asarray(rest_points, dtype=np.float64)
    p = np.asarray(points, dtype=np.float64)
    k = np.asarray(stiffness_n_m, dtype=np.float64).reshape(-1)
    g = len(k)
    if r.shape != (g, 3) or p.shape != (g, 3) or not (np.all(np.isfinite(r)) and np.all(np.isfinite(p))):
        raise InvalidParameter("points", (r.shape, p.shape), f"two finite ({g}, 3) arrays (m), one per grip")
    if np.any(~(k > 0.0)):
        raise InvalidParameter("stiffness_n_m", k.tolist(), "stiffnesses > 0 N/m (inf for a rigid jig)")
    out = np.zeros((g, 3))
    for a in range(g):
        for b in range(a + 1, g):
            if np.isinf(k[a]) and np.isinf(k[b]):
                continue
            d = p[b] - p[a]
            dist = float(np.linalg.norm(d))
            over = dist - float(np.linalg.norm(r[b] - r[a]))
            if over <= 0.0 or dist < 1e-12:
                continue
            k_ab = 1.0 / (1.0 / k[a] + 1.0 / k[b])
            f = k_ab * over * d / dist
            out[a] += f
            out[b] -= f
    return out


@dataclass(frozen=True)
class SlipEvent:
    """A grasp slipped: at time_s the sheet pulled pad `pad` with force_n > limit_n (N)."""

    time_s: float
    pad: str
    force_n: float
    limit_n: float

    def to_dict(self) -> dict:
        return asdict(self)
