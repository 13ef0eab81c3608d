"""Sponge fingertips that touch the sheet with a surface: pinch grasps, push contacts, slip.

Everything here works on the sheet's plain arrays (positions q: (N, 3), the model's rest
positions, constraint ids and compliances) and hands the solver nothing but a GripControl.

- A **pinch** holds the particles under a pad (inverse mass 0) and moves them with the
  pad's rigid transform. It slips when the sheet pulls along the pad harder than friction
  on its two faces can hold, F > 2·μ·N: it lets go and records a SlipEvent.
- A **push contact** is a pad pressed against the sheet without gripping: a box (footprint ×
  thickness) behind its contact face; particles inside are moved out through the face and
  their tangential speed is cut by Coulomb friction.

A pad frame (finger.fingertip_frame) has columns (depth, width, normal): the footprint is
depth_m along the first axis by width_m along the second, the contact face is the plane
through the frame's origin with outward normal the third axis, and the pad body lies behind
it (−thickness_m ≤ normal coordinate ≤ 0).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Sequence

import numpy as np

from paperviz.errors import InvalidParameter
from paperviz.hand.finger import Pose
from paperviz.paper.control import GripControl, Keyframes
from paperviz.paper.model import SheetModel

# A particle is under a pad when the pad covers at least this fraction as much of its cell
# (the patch of paper it stands for) as of the most-covered cell: a pad smaller than a cell
# grips the one, two or four particles it sits across, not every neighbour it grazes; a
# large pad grips the cells it covers by 40 % or more.
PAD_SHARE_REL = 0.4
# The footprint is measured on a grid of points: at least 24 a side and 8 per sheet cell.
_FOOTPRINT_SAMPLES = 24
_SAMPLES_PER_CELL = 8

# Below this relative speed (m/s) a contact counts as sticking even with no normal impulse.
STATIC_SPEED_M_S = 1e-6
# Deeper than this (m) behind a pad's face counts as inside it: round-off of a projection is not.
CONTACT_TOLERANCE_M = 1e-12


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


# ----------------------------------------------------------------------------- sheet forces


def _held_mask(model: SheetModel, held_ids: np.ndarray) -> np.ndarray:
    ids = np.asarray(held_ids)
    n = model.particle_count
    if ids.ndim != 1 or (len(ids) and (ids.min() < 0 or ids.max() >= n)):
        raise InvalidParameter("held_ids", held_ids, f"a (P,) array of particle ids in 0..{n - 1}")
    mask = np.zeros(n, dtype=bool)
    mask[ids] = True
    return mask


def constraint_stiffness(model: SheetModel) -> np.ndarray:
    """(M,) stiffness (N/m) of each distance constraint: 1/compliance, or for a rigid one
    (the faithful model) the spec's stretch_stiffness_n_m."""
    c = model.distance_compliance
    with np.errstate(divide="ignore"):
        return np.where(c > 0.0, 1.0 / np.where(c > 0.0, c, 1.0), model.spec.stretch_stiffness_n_m)


def pulling_force_vector(model: SheetModel, q: np.ndarray, held_ids: np.ndarray) -> np.ndarray:
    """(3,) net force (N) the sheet applies to the held particles through its stretch.

    Sums F = k·(|d| − L)·d̂ over the distance constraints with exactly one end held, d from
    the held end to the other (a stretched constraint pulls the held particle toward the
    rest of the sheet; another pad's particles count as sheet: paper between two pads pulls
    on both). k: see constraint_stiffness. q: (N, 3) positions (m).
    """
    held = _held_mask(model, held_ids)
    ids = model.distance_ids
    a_held, b_held = held[ids[:, 0]], held[ids[:, 1]]
    cross = np.flatnonzero(a_held ^ b_held)
    if len(cross) == 0:
        return np.zeros(3)
    h = np.where(a_held[cross], ids[cross, 0], ids[cross, 1])
    o = np.where(a_held[cross], ids[cross, 1], ids[cross, 0])
    qa = np.asarray(q, dtype=np.float64)
    d = qa[o] - qa[h]
    length = np.linalg.norm(d, axis=1)
    k = constraint_stiffness(model)[cross]
    tension = k * (length - model.distance_rest_len[cross])
    return np.sum((tension / np.maximum(length, 1e-15))[:, None] * d, axis=0)


def pulling_force(
    model: SheetModel, q: np.ndarray, held_ids: np.ndarray, direction: np.ndarray | None = None
) -> float:
    """Net pull (N) of the sheet on the held particles (see pulling_force_vector).

    Without a direction: the magnitude of the net vector. With a direction (3,): its
    component along that direction, 0 if the sheet pushes rather than pulls that way.
    """
    f = pulling_force_vector(model, q, held_ids)
    if direction is None:
        return float(np.linalg.norm(f))
    u = np.asarray(direction, dtype=np.float64)
    n = float(np.linalg.norm(u)) if u.shape == (3,) and np.all(np.isfinite(u)) else 0.0
    if n < 1e-12:
        raise InvalidParameter("direction", direction, "a finite non-zero (3,) vector")
    return max(0.0, float(f @ u) / n)


def tangential_force(force: np.ndarray, normal: np.ndarray) -> float:
    """|component of force (3,) in the plane perpendicular to normal (3,)| (N)."""
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    f = np.asarray(force, dtype=np.float64)
    return float(np.linalg.norm(f - (f @ n) * n))


def span_pulls(rest_points: np.ndarray, points: np.ndarray, stiffness_n_m: np.ndarray) -> np.ndarray:
    """(G, 3) pull (N) on each of G grips from overstretching the sheet between them.

    A slack or bent sheet carries no tension; pulled straight and then further, paper
    hardly stretches, so the overpull δ = |p_a − p_b| − |r_a − r_b| of every pair of grips
    goes into the shear of their compliant pads, which pull with k·δ, k the pads in series
    (1/k = 1/k_a + 1/k_b; a rigid jig is inf; a pair of rigid grips is skipped).
    rest_points: (G, 3) grip centres in rest coordinates (the flat sheet, where the straight
    line is the path along the paper); points: (G, 3) where the grips hold them now (m).

    This reads the pads' own kinematics, so it does not depend on how well the solver holds
    the sheet's stiff in-plane strain (pulling_force does; see docs/hand.md).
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


# ----------------------------------------------------------------------------- pinch


@dataclass(frozen=True)
class SlipEvent:
    """A grasp slipped: at time_s the sheet pulled pad `pad` with force_n > limit_n (N)."""

    time_s: float
    pad: str
    force_n: float
    limit_n: float

    def to_dict(self) -> dict:
        return asdict(self)


class Pinch:
    """A pad pinching the sheet: holds particle_ids (P,) rigidly in the pad's frame.

    Built at the moment the pad closes, from the pad's pose then and the sheet positions q
    (N, 3): each held particle keeps its offset in the pad frame, squeezed onto the contact
    plane (flatten=True) as the two faces close on the paper. While held, its particles are
    gripped (inverse mass 0) at targets(pose). A slip (check_slip / watch) releases it:
    particle_ids becomes empty and `slip` holds the SlipEvent.

    slip_delay_s: how long the pull must stay over the limit before the pad slips (0: on
    the first step over it; a few ms filters single-step solver spikes).
    """

    def __init__(
        self,
        name: str,
        pad: PadSpec,
        particle_ids: np.ndarray,
        pose: Pose,
        q: np.ndarray,
        *,
        slip_delay_s: float = 0.0,
        flatten: bool = True,
    ) -> None:
        ids = np.asarray(particle_ids)
        qa = np.asarray(q, dtype=np.float64)
        if qa.ndim != 2 or qa.shape[1] != 3:
            raise InvalidParameter("q", qa.shape, "an (N, 3) array of positions (m)")
        if ids.ndim != 1 or len(ids) == 0 or len(np.unique(ids)) != len(ids) or ids.min() < 0 or ids.max() >= len(qa):
            raise InvalidParameter("particle_ids", particle_ids, f"a non-empty (P,) array of distinct ids in 0..{len(qa) - 1}")
        if not _finite(slip_delay_s) or slip_delay_s < 0.0:
            raise InvalidParameter("slip_delay_s", slip_delay_s, "a finite delay ≥ 0 s")
        self.name = str(name)
        self.pad = pad
        self.slip_delay_s = float(slip_delay_s)
        self._ids = ids.astype(np.int32)
        self._all_ids = self._ids
        local = pose.inverse().apply(qa[self._ids])
        if flatten:
            local[:, 2] = 0.0
        self.local = local
        self.slip: SlipEvent | None = None
        self.last_force_n = 0.0
        self._over_since: float | None = None

    @property
    def held(self) -> bool:
        return self.slip is None and self._ids.size > 0

    @property
    def particle_ids(self) -> np.ndarray:
        """(P,) int32 particles held now; empty once released."""
        return self._ids if self.held else np.zeros(0, dtype=np.int32)

    @property
    def friction_limit_n(self) -> float:
        return self.pad.friction_limit_n

    @property
    def stiffness_n_m(self) -> float:
        """Shear stiffness (N/m) of the pinch: its two sponge faces side by side."""
        return 2.0 * self.pad.shear_stiffness_n_m

    def rest_centre(self, model: SheetModel) -> np.ndarray:
        """(3,) mean rest position (m) of the particles this pinch was built on (for span_pulls)."""
        return model.particle_q_rest[self._all_ids].mean(axis=0)

    def centre(self, pose: Pose) -> np.ndarray:
        """(3,) mean target position (m) of the held particles for the pad at pose."""
        return pose.apply(self.local).mean(axis=0)

    def targets(self, pose: Pose) -> np.ndarray:
        """(P, 3) positions (m) of the held particles for the pad at pose; (0, 3) once released."""
        return pose.apply(self.local) if self.held else np.zeros((0, 3))

    def release(self) -> None:
        """Let go without a slip (the program opens the pad)."""
        self._ids = np.zeros(0, dtype=np.int32)

    def check_slip(self, time_s: float, force_n: float) -> bool:
        """Compare the pull force_n (N) with 2·μ·N; returns True if the grasp slipped now.

        A slip releases the particles and records a SlipEvent(time_s, pad, force, limit).
        """
        if not self.held:
            return False
        self.last_force_n = float(force_n)
        limit = self.friction_limit_n
        if not force_n > limit:
            self._over_since = None
            return False
        if self._over_since is None:
            self._over_since = float(time_s)
        if time_s - self._over_since + 1e-12 < self.slip_delay_s:
            return False
        self.slip = SlipEvent(time_s=float(time_s), pad=self.name, force_n=float(force_n), limit_n=float(limit))
        return True

    def watch(self, model: SheetModel, q: np.ndarray, time_s: float, pose: Pose | None = None) -> bool:
        """Estimate the sheet's pull on this grasp and check_slip it; True if it slipped now.

        With the pad's pose only the part of the pull along the pad faces counts (friction
        carries it; the faces themselves bear the normal part); without one, all of it.
        """
        if not self.held:
            return False
        f = pulling_force_vector(model, q, self._ids)
        force = tangential_force(f, pose.normal) if pose is not None else float(np.linalg.norm(f))
        return self.check_slip(time_s, force)


def combine_holds(
    time_s: float, dt_s: float, holds: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]]
) -> GripControl:
    """The solver's input for one step: every held particle moving linearly over the step.

    holds: (ids (P,), positions at time_s (P, 3), positions at time_s + dt_s (P, 3)) per
    grip (pinch targets at the pad poses before and after the step, a jig's fixed
    positions). A particle in two grips follows the first.
    """
    if not _finite(dt_s) or dt_s <= 0.0:
        raise InvalidParameter("dt_s", dt_s, "a finite time step > 0 s")
    ids_all, a_all, b_all = [], [], []
    taken: set[int] = set()
    for ids, a, b in holds:
        ids = np.asarray(ids, dtype=np.int64)
        a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
        if a.shape != (len(ids), 3) or b.shape != (len(ids), 3):
            raise InvalidParameter("holds", (ids.shape, a.shape, b.shape), "(P,) ids with two (P, 3) position arrays")
        for k, i in enumerate(ids.tolist()):
            if i not in taken:
                taken.add(i)
                ids_all.append(i)
                a_all.append(a[k])
                b_all.append(b[k])
    if not ids_all:
        return GripControl.free()
    positions = np.stack([np.array(a_all), np.array(b_all)])
    return GripControl(np.array(ids_all, dtype=np.int32), Keyframes(np.array([time_s, time_s + dt_s]), positions))


# ----------------------------------------------------------------------------- push contact


def pad_corners(pad: PadSpec, pose: Pose) -> np.ndarray:
    """(4, 3) world corners (m) of a pad's contact face, in order around it (an occluder)."""
    hd, hw = 0.5 * pad.depth_m, 0.5 * pad.width_m
    local = np.array([[-hd, -hw, 0.0], [hd, -hw, 0.0], [hd, hw, 0.0], [-hd, hw, 0.0]])
    return pose.apply(local)


class PushContact:
    """A pad pressed against the sheet without gripping it: a box behind its contact face.

    pose: the pad frame now (see module docstring). move_to(pose, dt) moves it and lets the
    contact know how fast its face moves, so friction acts on the speed relative to the pad.
    particle_radius_m: how far beside the footprint a particle still touches the pad. The
    contact acts on particles only, so a pad smaller than a grid cell placed between nodes
    would slip between them: centre it on a node (the rig presets do) or give the particles
    a radius (up to half the grid spacing).
    """

    def __init__(self, name: str, pad: PadSpec, pose: Pose, *, particle_radius_m: float = 0.0) -> None:
        if not _finite(particle_radius_m) or particle_radius_m < 0.0:
            raise InvalidParameter("particle_radius_m", particle_radius_m, "a finite radius ≥ 0 m")
        self.name = str(name)
        self.pad = pad
        self.pose = pose
        self.particle_radius_m = float(particle_radius_m)
        self._previous: Pose | None = None
        self._dt = 0.0
        self.last_contacts = 0
        self.last_depth_m = 0.0

    def move_to(self, pose: Pose, dt: float) -> None:
        """The pad moved to pose over the last dt (s)."""
        if not _finite(dt) or dt <= 0.0:
            raise InvalidParameter("dt", dt, "a finite time step > 0 s")
        self._previous, self.pose, self._dt = self.pose, pose, float(dt)

    def pad_velocity(self, points: np.ndarray) -> np.ndarray:
        """(K, 3) velocity (m/s) of the pad's material at world points (K, 3), from its last move."""
        p = np.asarray(points, dtype=np.float64)
        if self._previous is None:
            return np.zeros_like(p)
        before = self._previous.apply(self.pose.inverse().apply(p))
        return (p - before) / self._dt

    def local(self, q: np.ndarray) -> np.ndarray:
        """(N, 3) coordinates of points q (N, 3) in the pad frame (depth, width, normal)."""
        return (np.asarray(q, dtype=np.float64) - self.pose.translation) @ self.pose.rotation

    def inside(self, q: np.ndarray) -> np.ndarray:
        """(N,) bool: points strictly inside the pad box (behind the face, within the footprint
        grown by particle_radius_m)."""
        loc = self.local(q)
        return self._in_footprint(loc) & (loc[:, 2] < -CONTACT_TOLERANCE_M) & (loc[:, 2] > -self.pad.thickness_m)

    def _in_footprint(self, loc: np.ndarray) -> np.ndarray:
        r = self.particle_radius_m
        return (np.abs(loc[:, 0]) <= 0.5 * self.pad.depth_m + r) & (np.abs(loc[:, 1]) <= 0.5 * self.pad.width_m + r)

    def resolve(self, q: np.ndarray, qd: np.ndarray, dt: float = 0.001) -> np.ndarray:
        """Push particles out of the pad and apply friction, in place; (N,) bool contacts.

        q, qd: (N, 3) float64 positions (m) and velocities (m/s), e.g. a SheetState's after
        a solver step. Each particle in the box (or on its face) moves along the normal onto
        the face; its speed into the pad is removed (no bounce), and its tangential speed
        relative to the pad drops by μ·Δv_n, Δv_n being the normal speed change (the removed
        approach plus depth/dt); if that stops it, it sticks (static friction).
        """
        if not _finite(dt) or dt <= 0.0:
            raise InvalidParameter("dt", dt, "a finite time step > 0 s")
        loc = self.local(q)
        hit = self._in_footprint(loc) & (loc[:, 2] <= 0.0) & (loc[:, 2] > -self.pad.thickness_m)
        self.last_contacts = int(np.count_nonzero(hit))
        if not self.last_contacts:
            self.last_depth_m = 0.0
            return hit
        n = self.pose.normal
        depth = -loc[hit, 2]
        self.last_depth_m = float(depth.max())
        q[hit] += depth[:, None] * n
        v_pad = self.pad_velocity(q[hit])
        v_rel = qd[hit] - v_pad
        vn = v_rel @ n
        dvn = np.maximum(-vn, 0.0) + depth / dt
        vt = v_rel - vn[:, None] * n
        speed_t = np.linalg.norm(vt, axis=1)
        cut = self.pad.friction_mu * dvn
        keep = np.where(speed_t > np.maximum(cut, STATIC_SPEED_M_S), 1.0 - cut / np.maximum(speed_t, 1e-300), 0.0)
        qd[hit] = v_pad + keep[:, None] * vt + np.maximum(vn, 0.0)[:, None] * n
        return hit
