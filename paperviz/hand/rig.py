"""Hand set-ups as data: which fingers, where they hold or push the sheet, jigs, the arm.

A Rig is laid out for one sheet (a PaperSpec: its size and grid) lying flat in x–y, centred
on the origin, α along x and β along y. Its joint vector q: (J,) is every finger's two
joints in order, then the arm's joint if it has one. At the home pose (home()) each
finger's pad touches the flat sheet at its grasp point, pad face parallel to the sheet.

Presets (rig_preset):

| name | set-up |
|---|---|
| two-handed-jig | the seed paper's experiment: the β edge at x min held by a fixed jig, two fingers pinch the β edge at x max, one at the edge and one a grid column in (two control points on a side choose the bend direction) |
| two-handed | the symmetric version: two such fingers on each β edge |
| one-handed | three fingers on the α edge at y min: first and third pinch the corners and move together, the middle one pushes from below; an arm joint 0.25 m behind the grip swings the hand about x |

For the other grip orientation pass the rotated sheet (spec.rotated()).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from paperviz.errors import InvalidParameter
from paperviz.hand.finger import (
    Z_UP,
    FingerSpec,
    Pose,
    fingertip_frame,
    fingertip_home,
    high_speed_finger,
    in_joint_limits,
    solve_ik,
)
from paperviz.hand.grasp import SPONGE_PAD, PadSpec, pad_particles
from paperviz.hand.pd import ARM_BANDWIDTH_RAD_S, FINGER_BANDWIDTH_RAD_S, JointServo, JointSet, PDGains
from paperviz.paper.model import SheetModel
from paperviz.paper.spec import PaperSpec, paper_preset

Role = Literal["pinch", "push"]
ROLES = ("pinch", "push")

# Home pose of a finger reaching the sheet from above: link 1 60° below level, link 2 level,
# so the base sits 50 mm behind and 35 mm above the pad, with room to move both ways.
HOME_FROM_ABOVE = (-math.pi / 3, math.pi / 3)
HOME_FROM_BELOW = (math.pi / 3, -math.pi / 3)
# The one-handed fingers fold further (link 1 at 85°, link 2 level: the pad 33.6 mm ahead of
# and 39.8 mm off joint 0, 52 mm from it) so each keeps a 20 mm stroke along the pad normal
# within reach (68.6 mm of 70): the push bends the edge by raising the middle finger 20 mm
# and lowering the corners 20 mm.
ONE_HAND_PINCH_HOME = (-1.48, 1.48)
ONE_HAND_PUSH_HOME = (1.48, -1.48)
ONE_HAND_STROKE_M = 0.020

ARM_RADIUS_M = 0.25  # as the scripted one-handed scenario: pivot 0.25 m behind the grip


def _pair(value: object, name: str, allowed: str) -> tuple[float, float]:
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        raise InvalidParameter(name, value, allowed)
    return float(a[0]), float(a[1])


@dataclass(frozen=True)
class JigSpec:
    """A fixed clamp holding the particles whose rest (x, y) lie in a box (m)."""

    name: str
    x_m: tuple[float, float]
    y_m: tuple[float, float]

    def __post_init__(self) -> None:
        for f in ("x_m", "y_m"):
            lo, hi = _pair(getattr(self, f), f, "(lo, hi) with lo < hi (m)")
            if lo >= hi:
                raise InvalidParameter(f, getattr(self, f), "(lo, hi) with lo < hi (m)")
            object.__setattr__(self, f, (lo, hi))

    def particles(self, model: SheetModel) -> np.ndarray:
        """(P,) int32 ids of the particles the jig holds; InvalidParameter if it holds none."""
        xy = model.particle_q_rest[:, :2]
        eps = 1e-9
        inside = (
            (xy[:, 0] >= self.x_m[0] - eps) & (xy[:, 0] <= self.x_m[1] + eps)
            & (xy[:, 1] >= self.y_m[0] - eps) & (xy[:, 1] <= self.y_m[1] + eps)
        )
        ids = np.flatnonzero(inside).astype(np.int32)
        if len(ids) == 0:
            raise InvalidParameter("jig", self.name, "a box that holds at least one particle of the sheet")
        return ids


@dataclass(frozen=True)
class ArmSpec:
    """The wrist/arm joint that swings the whole hand: a rotation about a fixed axis.

    pivot: (3,) m, a point on the axis; axis: (3,) unit direction (a positive angle turns
    the hand right-handed about it); radius_m: distance from the axis to the grip;
    limits_rad: (lo, hi); max_speed_rad_s, max_torque_nm, inertia_kg_m2: its motor, carrying
    the hand.
    """

    name: str
    pivot: tuple[float, float, float]
    axis: tuple[float, float, float]
    radius_m: float
    limits_rad: tuple[float, float]
    max_speed_rad_s: float
    max_torque_nm: float
    inertia_kg_m2: float

    def __post_init__(self) -> None:
        try:
            pivot = np.array(self.pivot, dtype=np.float64)
            axis = np.array(self.axis, dtype=np.float64)
        except (TypeError, ValueError):
            raise InvalidParameter("pivot", self.pivot, "finite (3,) vectors") from None
        if pivot.shape != (3,) or not np.all(np.isfinite(pivot)):
            raise InvalidParameter("pivot", self.pivot, "a finite (3,) position (m)")
        n = float(np.linalg.norm(axis)) if axis.shape == (3,) and np.all(np.isfinite(axis)) else 0.0
        if n < 1e-12:
            raise InvalidParameter("axis", self.axis, "a finite non-zero (3,) direction")
        lo, hi = _pair(self.limits_rad, "limits_rad", "(lo, hi) with lo < hi (rad)")
        if lo >= hi:
            raise InvalidParameter("limits_rad", self.limits_rad, "(lo, hi) with lo < hi (rad)")
        for f, unit in (("radius_m", "m"), ("max_speed_rad_s", "rad/s"), ("max_torque_nm", "N·m"), ("inertia_kg_m2", "kg·m²")):
            v = getattr(self, f)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise InvalidParameter(f, v, f"a finite value > 0 {unit}")
        object.__setattr__(self, "pivot", tuple(float(x) for x in pivot))
        object.__setattr__(self, "axis", tuple(float(x) for x in axis / n))
        object.__setattr__(self, "limits_rad", (lo, hi))

    def pose(self, angle_rad: float) -> Pose:
        """The hand's displacement from home with the arm at angle_rad."""
        return Pose.about_axis(np.asarray(self.pivot), np.asarray(self.axis), float(angle_rad))

    def joints(self) -> JointSet:
        return JointSet(
            names=(self.name,),
            inertia_kg_m2=np.array([self.inertia_kg_m2]),
            max_torque_nm=np.array([self.max_torque_nm]),
            max_speed_rad_s=np.array([self.max_speed_rad_s]),
            lower_rad=np.array([self.limits_rad[0]]),
            upper_rad=np.array([self.limits_rad[1]]),
        )


# A fast arm/wrist joint carrying the hand (≈ 0.8 kg at 0.25 m: I ≈ 0.05 kg·m²): it swings
# the seed paper's ≈ 0.6 rad down in under 0.1 s (bang-bang at 400 rad/s² takes 0.077 s).
ARM_FIGURES = dict(limits_rad=(-1.2, 1.2), max_speed_rad_s=15.0, max_torque_nm=20.0, inertia_kg_m2=0.05)


@dataclass(frozen=True)
class Rig:
    """A hand set-up for one sheet, all as data.

    fingers, pads, roles ("pinch" or "push"), grasp_xy ((2,) rest position of each pad
    centre, m), home_q ((2,) joint angles of each finger at home): one entry per finger.
    jig: fixed clamps. arm: the swing joint, if any. sync: groups of finger indices that
    move together (same joint angles). sheet_size_m: (α, β) lengths of the sheet it is laid
    out for; grid: its (nx, ny).
    """

    name: str
    fingers: tuple[FingerSpec, ...]
    pads: tuple[PadSpec, ...]
    roles: tuple[Role, ...]
    grasp_xy: tuple[tuple[float, float], ...]
    home_q: tuple[tuple[float, float], ...]
    sheet_size_m: tuple[float, float]
    grid: tuple[int, int]
    jig: tuple[JigSpec, ...] = ()
    arm: ArmSpec | None = None
    sync: tuple[tuple[int, ...], ...] = ()
    description: str = ""

    def __post_init__(self) -> None:
        n = len(self.fingers)
        if n == 0:
            raise InvalidParameter("fingers", self.fingers, "at least one finger")
        for f in ("pads", "roles", "grasp_xy", "home_q"):
            if len(getattr(self, f)) != n:
                raise InvalidParameter(f, len(getattr(self, f)), f"one entry per finger ({n})")
        names = [f.name for f in self.fingers]
        if len(set(names)) != n:
            raise InvalidParameter("fingers", names, "fingers with distinct names")
        for r in self.roles:
            if r not in ROLES:
                raise InvalidParameter("roles", r, "'pinch' or 'push'")
        for spec, q in zip(self.fingers, self.home_q):
            if not in_joint_limits(spec, q, 1e-9):
                raise InvalidParameter("home_q", q, f"angles within the joint limits of finger {spec.name!r}")
        for group in self.sync:
            if len(group) < 2 or any(not 0 <= i < n for i in group):
                raise InvalidParameter("sync", group, f"groups of two or more finger indices in 0..{n - 1}")

    # -- joints

    @property
    def finger_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fingers)

    def joint_set(self) -> JointSet:
        """The J joints: each finger's two, then the arm's."""
        parts = [JointSet.of_finger(f) for f in self.fingers]
        if self.arm is not None:
            parts.append(self.arm.joints())
        return JointSet.concat(parts)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.joint_set().names

    @property
    def joint_count(self) -> int:
        return 2 * len(self.fingers) + (1 if self.arm is not None else 0)

    def finger_index(self, name: str) -> int:
        if name not in self.finger_names:
            raise InvalidParameter("finger", name, "one of " + ", ".join(self.finger_names))
        return self.finger_names.index(name)

    def finger_slice(self, i: int) -> slice:
        """Where finger i's two joints sit in the joint vector."""
        return slice(2 * i, 2 * i + 2)

    @property
    def arm_index(self) -> int | None:
        return 2 * len(self.fingers) if self.arm is not None else None

    def home(self) -> np.ndarray:
        """(J,) joint angles at the home pose (arm at 0)."""
        q = [a for pair in self.home_q for a in pair]
        if self.arm is not None:
            q.append(0.0)
        return np.array(q)

    def _q(self, q: np.ndarray | None) -> np.ndarray:
        if q is None:
            return self.home()
        a = np.asarray(q, dtype=np.float64)
        if a.shape != (self.joint_count,) or not np.all(np.isfinite(a)):
            raise InvalidParameter("q", np.shape(q), f"a finite ({self.joint_count},) joint vector (rad)")
        return a

    def gains(self, finger_bandwidth_rad_s: float = FINGER_BANDWIDTH_RAD_S, arm_bandwidth_rad_s: float = ARM_BANDWIDTH_RAD_S) -> PDGains:
        """Critically damped PD gains for every joint (finger and arm bandwidths in rad/s)."""
        joints = self.joint_set()
        bw = np.full(len(joints), float(finger_bandwidth_rad_s))
        if self.arm is not None:
            bw[-1] = arm_bandwidth_rad_s
        return PDGains.tuned(joints.inertia_kg_m2, bw)

    def servo(self, gains: PDGains | None = None, q0: np.ndarray | None = None) -> JointServo:
        """A JointServo for all the rig's joints, starting at q0 (default home) at rest."""
        return JointServo(self.joint_set(), gains or self.gains(), self._q(q0))

    # -- kinematics

    def hand_pose(self, q: np.ndarray | None = None) -> Pose:
        """The hand's displacement from home (the arm's swing; identity without an arm)."""
        a = self._q(q)
        return self.arm.pose(a[-1]) if self.arm is not None else Pose.identity()

    def pad_pose(self, q: np.ndarray | None, i: int) -> Pose:
        """World frame of finger i's pad (origin at the contact-face centre)."""
        a = self._q(q)
        return fingertip_frame(self.fingers[i], a[self.finger_slice(i)], self.hand_pose(a))

    def pad_poses(self, q: np.ndarray | None = None) -> tuple[Pose, ...]:
        a = self._q(q)
        hand = self.hand_pose(a)
        return tuple(fingertip_frame(f, a[self.finger_slice(i)], hand) for i, f in enumerate(self.fingers))

    def finger_points(self, q: np.ndarray | None = None) -> np.ndarray:
        """(F, 3, 3) world positions (m) of every finger's joint 0, joint 1 and fingertip at
        the joint angles q: the two links, enough to draw the hand."""
        a = self._q(q)
        hand = self.hand_pose(a)
        out = np.empty((len(self.fingers), 3, 3))
        for i, f in enumerate(self.fingers):
            q0 = a[2 * i]
            base = np.asarray(f.base)
            elbow = base + f.link_lengths_m[0] * (math.cos(q0) * np.asarray(f.forward) + math.sin(q0) * Z_UP)
            out[i] = hand.apply(np.stack([base, elbow, fingertip_home(f, a[self.finger_slice(i)])]))
        return out

    def finger_ik(self, i: int, target: np.ndarray, q: np.ndarray | None = None, elbow: int | None = None) -> np.ndarray:
        """(2,) joint angles putting finger i's pad at target (3,) with the arm as in q.

        elbow defaults to the sign of the finger's home joint 1.
        """
        a = self._q(q)
        e = elbow if elbow is not None else (1 if self.home_q[i][1] >= 0 else -1)
        return solve_ik(self.fingers[i], target, e, self.hand_pose(a))

    # -- contact with the sheet

    def check_sheet(self, model: SheetModel) -> None:
        """Raise InvalidParameter unless model is the sheet this rig was laid out for."""
        size = (model.spec.size_x_m, model.spec.size_y_m)
        if not np.allclose(size, self.sheet_size_m, atol=1e-9) or (model.nx, model.ny) != self.grid:
            raise InvalidParameter(
                "model", f"{size[0] * 1e3:.0f}×{size[1] * 1e3:.0f} mm, {model.nx}×{model.ny}",
                f"the sheet rig {self.name!r} is laid out for: {self.sheet_size_m[0] * 1e3:.0f}×"
                f"{self.sheet_size_m[1] * 1e3:.0f} mm, {self.grid[0]}×{self.grid[1]} (build it with rig_preset(name, spec))",
            )

    def depth_axis_xy(self, i: int) -> np.ndarray:
        """(2,) finger i's heading on the sheet (its pad's depth direction at home)."""
        return np.asarray(self.fingers[i].forward[:2])

    def pad_particles(self, model: SheetModel) -> tuple[np.ndarray, ...]:
        """(P_i,) int32 ids under each finger's pad at home, in rest coordinates."""
        self.check_sheet(model)
        return tuple(
            pad_particles(model, xy, pad, self.depth_axis_xy(i)) for i, (xy, pad) in enumerate(zip(self.grasp_xy, self.pads))
        )

    def jig_particles(self, model: SheetModel) -> np.ndarray:
        """(P,) int32 ids held by the jigs (empty without one)."""
        self.check_sheet(model)
        if not self.jig:
            return np.zeros(0, dtype=np.int32)
        return np.unique(np.concatenate([j.particles(model) for j in self.jig])).astype(np.int32)


# ----------------------------------------------------------------------------- presets


def _grid_xy(spec: PaperSpec) -> tuple[np.ndarray, np.ndarray]:
    xs = (np.arange(spec.nx) - (spec.nx - 1) / 2) * spec.spacing_x_m
    ys = (np.arange(spec.ny) - (spec.ny - 1) / 2) * spec.spacing_y_m
    return xs, ys


def _finger_at(name: str, tip: tuple[float, float, float], forward, home: tuple[float, float], pad_side: int) -> FingerSpec:
    """A high-speed finger whose pad is at tip when its joints are at home."""
    probe = high_speed_finger(name, (0.0, 0.0, 0.0), forward, pad_side)
    base = np.asarray(tip) - fingertip_home(probe, home)
    return probe.with_(base=tuple(base))


def _row_pair(ys: np.ndarray, pad: PadSpec) -> tuple[float, float]:
    """Rows either side of the middle, far enough apart that two pads side by side clear."""
    clear = 0.5 * pad.width_m + 0.001
    ok = ys[ys >= clear - 1e-12]
    if len(ok) == 0:
        raise InvalidParameter("paper", "sheet", f"a β edge longer than {4 * clear * 1e3:.0f} mm for two fingers")
    y = float(ok.min())
    return y, -y


def _two_hand_side(spec: PaperSpec, side: int, pad: PadSpec) -> tuple[list, list, list]:
    """Two pinching fingers on the β edge at x = side·W/2: one at the edge, one a column in."""
    xs, ys = _grid_xy(spec)
    label = "right" if side > 0 else "left"
    w = spec.size_x_m
    if spec.nx < 4:
        raise InvalidParameter("paper", spec.name, "a grid of at least 4 columns for two fingers a side")
    x_outer = side * (0.5 * w - 0.5 * pad.depth_m)
    x_inner = side * abs(xs[-2])
    y_outer, y_inner = _row_pair(ys, pad)
    forward = (-float(side), 0.0, 0.0)
    fingers, grasp = [], []
    for part, x, y in (("outer", x_outer, y_outer), ("inner", x_inner, y_inner)):
        fingers.append(_finger_at(f"{label}-{part}", (x, y, 0.0), forward, HOME_FROM_ABOVE, -1))
        grasp.append((float(x), float(y)))
    return fingers, grasp, [HOME_FROM_ABOVE, HOME_FROM_ABOVE]


def _two_handed(spec: PaperSpec, jig: bool) -> Rig:
    pad = SPONGE_PAD
    fingers, grasp, home = _two_hand_side(spec, +1, pad)
    jigs: tuple[JigSpec, ...] = ()
    if jig:
        # A clamp ≈ 1.5 columns deep and ≈ 3 rows wide on the middle of the other β edge.
        x0 = -0.5 * spec.size_x_m
        half = 1.6 * spec.spacing_y_m
        jigs = (JigSpec("left-jig", (x0 - 0.001, x0 + 1.5 * spec.spacing_x_m), (-half, half)),)
        name = "two-handed-jig"
        description = (
            "the seed paper's experiment (its Fig. 14(a)): the β edge at x min in a fixed jig, two 2-DOF fingers "
            "pinching the β edge at x max, one at the edge and one a column in"
        )
    else:
        lf, lg, lh = _two_hand_side(spec, -1, pad)
        fingers, grasp, home = lf + fingers, lg + grasp, lh + home
        name = "two-handed"
        description = "two 2-DOF fingers pinching each β edge, one at the edge and one a column in"
    n = len(fingers)
    return Rig(
        name=name,
        fingers=tuple(fingers),
        pads=(pad,) * n,
        roles=("pinch",) * n,
        grasp_xy=tuple(grasp),
        home_q=tuple(home),
        sheet_size_m=(spec.size_x_m, spec.size_y_m),
        grid=(spec.nx, spec.ny),
        jig=jigs,
        description=description,
    )


def _one_handed(spec: PaperSpec) -> Rig:
    pad = SPONGE_PAD
    w, h = spec.size_x_m, spec.size_y_m
    if w < 3 * pad.width_m + 0.01:
        raise InvalidParameter("paper", spec.name, f"an α edge longer than {(3 * pad.width_m + 0.01) * 1e3:.0f} mm for three fingers")
    xs, ys = _grid_xy(spec)
    # Corner pads straddle the first two rows, so each grip holds the edge against turning;
    # the middle pad sits under a node of the second row (a push acts on particles, and a
    # pad smaller than a cell between nodes would slip between them).
    y_pinch = -0.5 * h + 0.5 * spec.spacing_y_m
    x_mid, y_mid = float(xs[np.argmin(np.abs(xs))]), float(ys[1])
    forward = (0.0, 1.0, 0.0)
    x_corner = 0.5 * w - 0.5 * pad.width_m
    plan = (
        ("first", -x_corner, y_pinch, "pinch", ONE_HAND_PINCH_HOME, -1),
        ("middle", x_mid, y_mid, "push", ONE_HAND_PUSH_HOME, 1),
        ("third", x_corner, y_pinch, "pinch", ONE_HAND_PINCH_HOME, -1),
    )
    fingers = tuple(_finger_at(n, (x, y, 0.0), forward, home, side) for n, x, y, _, home, side in plan)
    arm = ArmSpec(
        name="arm", pivot=(0.0, -0.5 * h - ARM_RADIUS_M, 0.0), axis=(1.0, 0.0, 0.0), radius_m=ARM_RADIUS_M,
        **ARM_FIGURES,  # type: ignore[arg-type]
    )
    return Rig(
        name="one-handed",
        fingers=fingers,
        pads=(pad,) * 3,
        roles=tuple(p[3] for p in plan),
        grasp_xy=tuple((float(p[1]), float(p[2])) for p in plan),
        home_q=tuple(p[4] for p in plan),
        sheet_size_m=(w, h),
        grid=(spec.nx, spec.ny),
        arm=arm,
        sync=((0, 2),),
        description=(
            "three fingers on the α edge at y min: first and third pinch the corners and move together, the middle one "
            "pushes the edge up from below; an arm joint 0.25 m behind the grip swings the hand about x (a positive angle "
            "swings the sheet up)"
        ),
    )


RIG_PRESETS: tuple[str, ...] = ("two-handed-jig", "two-handed", "one-handed")


def rig_preset(name: str, spec: PaperSpec | None = None) -> Rig:
    """The named rig laid out for a sheet (default A4, short edge along x as in the paper)."""
    if name not in RIG_PRESETS:
        raise InvalidParameter("rig", name, "one of " + ", ".join(RIG_PRESETS))
    spec = spec if spec is not None else paper_preset("A4")
    if name == "one-handed":
        return _one_handed(spec)
    return _two_handed(spec, jig=name == "two-handed-jig")
