"""Fingers as planar two-link chains (2 DOF each): forward and inverse kinematics, pad frames.

A finger moves in a vertical plane through its base: `forward` is a horizontal unit vector
in that plane, world z is the other in-plane direction, and both joints turn about the
horizontal axis forward × z, so a positive angle lifts the link toward +z. Joint 0 is the
elevation of link 1 above `forward`; joint 1 is the angle of link 2 relative to link 1:

    tip = base + (l1·cos q0 + l2·cos(q0 + q1))·forward + (l1·sin q0 + l2·sin(q0 + q1))·z

The fingertip is the centre of the sponge pad's contact face, at the end of link 2. The pad
frame (a Pose) has columns (depth, width, normal): depth along link 2, normal perpendicular
to it in the finger's plane on the pad's side, width = normal × depth (lateral).

Figures (see docs/hand.md): the Ishikawa/Namiki high-speed hand closes a joint 180° in
0.1 s (≈ 31 rad/s) with 28 N at the fingertip (Namiki et al., IROS 2003); its links are a
few centimetres. HIGH_SPEED_FINGER holds the values used here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from paperviz.errors import InvalidParameter

Z_UP = np.array([0.0, 0.0, 1.0])

# A target may lie this far off a finger's plane and still count as in it (m).
PLANE_TOLERANCE_M = 1e-6


# ----------------------------------------------------------------------------- rigid poses


_EYE3 = np.eye(3)


def _det3(r: np.ndarray) -> float:
    a = r.tolist() if isinstance(r, np.ndarray) else r
    return (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]))


def _is_rotation(a: list) -> bool:
    """Whether the 3×3 nested list a is finite, orthonormal within 1e-9 and proper (det > 0)."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    if not all(map(math.isfinite, (a00, a01, a02, a10, a11, a12, a20, a21, a22))):
        return False
    # Rᵀ·R − I, entry by entry.
    worst = max(
        abs(a00 * a00 + a10 * a10 + a20 * a20 - 1.0),
        abs(a01 * a01 + a11 * a11 + a21 * a21 - 1.0),
        abs(a02 * a02 + a12 * a12 + a22 * a22 - 1.0),
        abs(a00 * a01 + a10 * a11 + a20 * a21),
        abs(a00 * a02 + a10 * a12 + a20 * a22),
        abs(a01 * a02 + a11 * a12 + a21 * a22),
    )
    return worst <= 1e-9 and _det3(a) >= 0


@dataclass(frozen=True, eq=False)
class Pose:
    """A rigid transform x' = R·x + t. rotation: (3, 3) float64, translation: (3,) float64 (m).

    As a frame (a pad's), the rotation's columns are its axes in world coordinates and the
    translation is its origin.
    """

    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        r = np.array(self.rotation, dtype=np.float64)
        t = np.array(self.translation, dtype=np.float64)
        if r.shape != (3, 3) or not _is_rotation(r.tolist()):
            raise InvalidParameter("rotation", np.shape(self.rotation), "a finite (3, 3) proper rotation matrix")
        if t.shape != (3,) or not all(map(math.isfinite, t.tolist())):
            raise InvalidParameter("translation", np.shape(self.translation), "a finite (3,) vector (m)")
        r.setflags(write=False)
        t.setflags(write=False)
        object.__setattr__(self, "rotation", r)
        object.__setattr__(self, "translation", t)

    @classmethod
    def _of(cls, rotation: np.ndarray, translation: np.ndarray) -> "Pose":
        """A pose of a rotation and translation known to be valid (made here from valid ones),
        without checking them again: (3, 3) and (3,) float64 arrays the pose then owns."""
        pose = object.__new__(cls)
        rotation.setflags(write=False)
        translation.setflags(write=False)
        object.__setattr__(pose, "rotation", rotation)
        object.__setattr__(pose, "translation", translation)
        return pose

    @classmethod
    def identity(cls) -> "Pose":
        return cls._of(np.eye(3), np.zeros(3))

    @classmethod
    def about_axis(cls, pivot: np.ndarray, axis: np.ndarray, angle_rad: float) -> "Pose":
        """Rotation by angle_rad (right hand) about the line through pivot (3,) along axis (3,)."""
        r = rotation_about(axis, angle_rad)
        p = np.asarray(pivot, dtype=np.float64)
        t = p - r @ p
        if t.shape != (3,) or not all(map(math.isfinite, t.tolist())):
            raise InvalidParameter("translation", np.shape(t), "a finite (3,) vector (m)")
        return cls._of(r, t)

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Transform points (..., 3) → (..., 3)."""
        return np.asarray(points, dtype=np.float64) @ self.rotation.T + self.translation

    def apply_vector(self, vectors: np.ndarray) -> np.ndarray:
        """Rotate directions (..., 3) (no translation)."""
        return np.asarray(vectors, dtype=np.float64) @ self.rotation.T

    def compose(self, inner: "Pose") -> "Pose":
        """self ∘ inner: apply inner first, then self."""
        return Pose._of(self.rotation @ inner.rotation, self.rotation @ inner.translation + self.translation)

    def inverse(self) -> "Pose":
        rt = self.rotation.T
        return Pose._of(rt.copy(), -rt @ self.translation)

    @property
    def normal(self) -> np.ndarray:
        """(3,) the frame's third axis: a pad's outward contact-face normal."""
        return self.rotation[:, 2].copy()


def rotation_about(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """(3, 3) rotation by angle_rad about a unit-normalised axis (3,) (Rodrigues)."""
    a = np.asarray(axis, dtype=np.float64)
    n = float(np.linalg.norm(a))
    if a.shape != (3,) or not math.isfinite(n) or n < 1e-12:
        raise InvalidParameter("axis", np.shape(axis), "a finite non-zero (3,) vector")
    if not math.isfinite(angle_rad):
        raise InvalidParameter("angle_rad", angle_rad, "a finite angle (rad)")
    k = a / n
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    s, c = math.sin(angle_rad), math.cos(angle_rad)
    return np.eye(3) + s * kx + (1.0 - c) * (kx @ kx)


# ----------------------------------------------------------------------------- finger spec


@dataclass(frozen=True)
class FingerSpec:
    """One finger: a planar two-link chain with two joints.

    base: (3,) m, world position of joint 0 with the hand at its home pose.
    forward: (3,) horizontal unit vector in the finger's plane (joint angles 0 point along it).
    link_lengths_m: (2,) proximal and distal link lengths.
    joint_limits_rad: ((lo, hi), (lo, hi)) for joints 0 and 1.
    max_speed_rad_s, max_torque_nm: (2,) motor limits at the joint (after the gear).
    link_inertia_kg_m2: (2,) effective inertia each joint's motor drives (link plus the
        reflected rotor inertia, which dominates behind a high-ratio gear).
    pad_side: +1 if the pad faces +z when the distal link points level along `forward`,
        −1 if it faces −z.
    """

    name: str
    base: tuple[float, float, float]
    forward: tuple[float, float, float]
    link_lengths_m: tuple[float, float]
    joint_limits_rad: tuple[tuple[float, float], tuple[float, float]]
    max_speed_rad_s: tuple[float, float]
    max_torque_nm: tuple[float, float]
    link_inertia_kg_m2: tuple[float, float]
    pad_side: int = 1

    def __post_init__(self) -> None:
        base = _vector(self.base, 3, "base", "a finite (3,) position (m)")
        fwd = _vector(self.forward, 3, "forward", "a horizontal non-zero (3,) vector")
        norm = float(np.linalg.norm(fwd))
        if norm < 1e-12 or abs(fwd[2]) > 1e-9 * max(norm, 1.0):
            raise InvalidParameter("forward", tuple(fwd), "a horizontal non-zero (3,) vector (z = 0)")
        fwd = fwd / norm
        lengths = _vector(self.link_lengths_m, 2, "link_lengths_m", "two finite lengths > 0 m")
        if np.any(lengths <= 0.0):
            raise InvalidParameter("link_lengths_m", tuple(lengths), "two finite lengths > 0 m")
        try:
            lim = np.array(self.joint_limits_rad, dtype=np.float64)
        except (TypeError, ValueError):
            lim = np.zeros(0)
        if lim.shape != (2, 2) or not np.all(np.isfinite(lim)) or np.any(lim[:, 0] >= lim[:, 1]):
            raise InvalidParameter("joint_limits_rad", self.joint_limits_rad, "((lo, hi), (lo, hi)) with lo < hi (rad)")
        positive = {}
        for name, what in (("max_speed_rad_s", "rad/s"), ("max_torque_nm", "N·m"), ("link_inertia_kg_m2", "kg·m²")):
            v = _vector(getattr(self, name), 2, name, f"two finite values > 0 {what}")
            if np.any(v <= 0.0):
                raise InvalidParameter(name, tuple(v), f"two finite values > 0 {what}")
            positive[name] = tuple(float(x) for x in v)
        if self.pad_side not in (1, -1):
            raise InvalidParameter("pad_side", self.pad_side, "+1 (pad faces +z when level) or -1")
        object.__setattr__(self, "base", tuple(float(x) for x in base))
        object.__setattr__(self, "forward", tuple(float(x) for x in fwd))
        object.__setattr__(self, "link_lengths_m", tuple(float(x) for x in lengths))
        object.__setattr__(self, "joint_limits_rad", tuple((float(a), float(b)) for a, b in lim))
        for name, v in positive.items():
            object.__setattr__(self, name, v)

    @property
    def axis(self) -> np.ndarray:
        """(3,) the joints' rotation axis, forward × z (a positive angle lifts toward +z)."""
        return np.cross(np.asarray(self.forward), Z_UP)

    @property
    def reach_m(self) -> tuple[float, float]:
        """(least, greatest) distance of the fingertip from joint 0, ignoring joint limits."""
        l1, l2 = self.link_lengths_m
        return abs(l1 - l2), l1 + l2

    def with_(self, **changes: object) -> "FingerSpec":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)


def _vector(value: object, n: int, name: str, allowed: str) -> np.ndarray:
    try:
        v = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidParameter(name, value, allowed) from None
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise InvalidParameter(name, value, allowed)
    return v


# The figures of one finger of the high-speed hand (see docs/hand.md for the sources).
HIGH_SPEED_FINGER = dict(
    link_lengths_m=(0.040, 0.030),
    joint_limits_rad=((-math.pi / 2, math.pi / 2), (-math.pi / 2, math.pi / 2)),
    max_speed_rad_s=(math.pi / 0.1, math.pi / 0.1),  # 180° in 0.1 s, taken as the speed limit
    max_torque_nm=(2.0, 0.9),  # 28 N at the tip of a 70 mm finger ≈ 2 N·m at joint 0
    link_inertia_kg_m2=(1.5e-3, 6.0e-4),  # reflected rotor inertia behind a ~100:1 gear
)


def high_speed_finger(name: str, base, forward, pad_side: int = 1, **overrides: object) -> FingerSpec:
    """A finger with the high-speed hand's figures (HIGH_SPEED_FINGER), at base facing forward."""
    figures: dict[str, object] = dict(HIGH_SPEED_FINGER)
    figures.update(overrides)
    return FingerSpec(name=name, base=tuple(base), forward=tuple(forward), pad_side=pad_side, **figures)  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- kinematics


def _joints(q: np.ndarray) -> tuple[float, float]:
    if type(q) is np.ndarray and q.shape == (2,) and q.dtype == np.float64:
        q0, q1 = q.tolist()
        if math.isfinite(q0) and math.isfinite(q1):
            return q0, q1
    elif type(q) is tuple and len(q) == 2 and type(q[0]) is float and type(q[1]) is float:
        if math.isfinite(q[0]) and math.isfinite(q[1]):
            return q
    a = np.asarray(q, dtype=np.float64)
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        raise InvalidParameter("q", q, "a finite (2,) joint vector (rad)")
    return float(a[0]), float(a[1])


def _hand(hand: Pose | None) -> Pose:
    return Pose.identity() if hand is None else hand


def fingertip_home(spec: FingerSpec, q: np.ndarray) -> np.ndarray:
    """(3,) fingertip position (m) with the hand at its home pose."""
    q0, q1 = _joints(q)
    l1, l2 = spec.link_lengths_m
    u = l1 * math.cos(q0) + l2 * math.cos(q0 + q1)
    v = l1 * math.sin(q0) + l2 * math.sin(q0 + q1)
    (bx, by, bz), (fx, fy, fz) = spec.base, spec.forward
    # base + u·forward + v·ẑ, component by component as numpy would.
    return np.array([bx + u * fx + v * 0.0, by + u * fy + v * 0.0, bz + u * fz + v * 1.0])


def fingertip(spec: FingerSpec, q: np.ndarray, hand: Pose | None = None) -> np.ndarray:
    """(3,) world fingertip position (m): the centre of the pad's contact face.

    hand: the hand's rigid displacement from its home pose (e.g. the arm's swing); none is home.
    """
    return _hand(hand).apply(fingertip_home(spec, q))


def pad_normal(spec: FingerSpec, q: np.ndarray, hand: Pose | None = None) -> np.ndarray:
    """(3,) world unit normal of the fingertip pad's contact face."""
    return fingertip_frame(spec, q, hand).normal


def fingertip_frame(spec: FingerSpec, q: np.ndarray, hand: Pose | None = None) -> Pose:
    """The pad frame: origin at the fingertip, columns (depth along link 2, width, normal)."""
    q0, q1 = _joints(q)
    (bx, by, bz), (fx, fy, fz) = spec.base, spec.forward
    l1, l2 = spec.link_lengths_m
    phi = q0 + q1
    c, s = math.cos(phi), math.sin(phi)
    # depth = cos φ·f + sin φ·ẑ; normal = side·(−sin φ·f + cos φ·ẑ); width = normal × depth.
    d0, d1, d2 = c * fx + s * 0.0, c * fy + s * 0.0, c * fz + s * 1.0
    side = float(spec.pad_side)
    ms = -s
    n0, n1, n2 = side * (ms * fx + c * 0.0), side * (ms * fy + c * 0.0), side * (ms * fz + c * 1.0)
    w0, w1, w2 = n1 * d2 - n2 * d1, n2 * d0 - n0 * d2, n0 * d1 - n1 * d0
    # The tip as fingertip_home has it (cos(q0 + q1) is c), then hand ∘ home as compose does.
    u = l1 * math.cos(q0) + l2 * c
    v = l1 * math.sin(q0) + l2 * s
    tip = np.array([bx + u * fx + v * 0.0, by + u * fy + v * 0.0, bz + u * fz + v * 1.0])
    h = _hand(hand)
    return Pose._of(h.rotation @ np.array([[d0, w0, n0], [d1, w1, n1], [d2, w2, n2]]), h.rotation @ tip + h.translation)


def fingertip_jacobian(spec: FingerSpec, q: np.ndarray, hand: Pose | None = None) -> np.ndarray:
    """(3, 2) d tip / d q (m/rad) in world coordinates."""
    q0, q1 = _joints(q)
    l1, l2 = spec.link_lengths_m
    f = np.asarray(spec.forward)
    d1 = l2 * (-math.sin(q0 + q1) * f + math.cos(q0 + q1) * Z_UP)
    d0 = l1 * (-math.sin(q0) * f + math.cos(q0) * Z_UP) + d1
    return _hand(hand).apply_vector(np.column_stack([d0, d1]).T).T


def in_joint_limits(spec: FingerSpec, q: np.ndarray, tol_rad: float = 1e-12) -> bool:
    q0, q1 = _joints(q)
    (a0, b0), (a1, b1) = spec.joint_limits_rad
    return a0 - tol_rad <= q0 <= b0 + tol_rad and a1 - tol_rad <= q1 <= b1 + tol_rad


def solve_ik(spec: FingerSpec, target: np.ndarray, elbow: int = 1, hand: Pose | None = None) -> np.ndarray:
    """(2,) joint angles (rad) that put the fingertip at target (3,) (m, world).

    elbow: +1 or −1 picks the sign of joint 1 (which way the finger bends). Raises
    InvalidParameter when the target is off the finger's plane, out of reach of the links,
    or needs a joint angle beyond its limits; the message says which, by how much.
    """
    if elbow not in (1, -1):
        raise InvalidParameter("elbow", elbow, "+1 or -1")
    p = _vector(target, 3, "target", "a finite (3,) position (m)")
    shown = tuple(round(float(x), 6) for x in p)
    local = _hand(hand).inverse().apply(p) - np.asarray(spec.base)
    f = np.asarray(spec.forward)
    off = float(local @ spec.axis)
    if abs(off) > PLANE_TOLERANCE_M:
        raise InvalidParameter(
            "target", shown, f"in the plane of finger {spec.name!r} (it is {off * 1e3:.3f} mm off it)"
        )
    return planar_ik(spec, float(local @ f), float(local[2]), elbow, shown)


def _shown(u: float, v: float, shown: object) -> object:
    return (round(u, 6), round(v, 6)) if shown is None else shown


def planar_ik(spec: FingerSpec, u: float, v: float, elbow: int = 1, shown: object = None) -> np.ndarray:
    """(2,) joint angles (rad) putting the fingertip u m along `forward` and v m above joint 0
    (the finger's own plane, hand at home): solve_ik without the frame change, for a servo
    loop that already works in the plane. Raises InvalidParameter as solve_ik does."""
    r = math.hypot(u, v)
    l1, l2 = spec.link_lengths_m
    r_min, r_max = spec.reach_m
    eps = 1e-12
    if r > r_max + eps or r < r_min - eps:
        raise InvalidParameter(
            "target", _shown(u, v, shown),
            f"within reach of finger {spec.name!r}, {r_min * 1e3:.1f}–{r_max * 1e3:.1f} mm from joint 0 "
            f"(it is {r * 1e3:.1f} mm away: out of reach)",
        )
    c = min(1.0, max(-1.0, (r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)))
    q1 = elbow * math.acos(c)
    q0 = math.atan2(v, u) - math.atan2(l2 * math.sin(q1), l1 + l2 * math.cos(q1))
    (a0, b0), (a1, b1) = spec.joint_limits_rad
    # Joint 0 is an angle: the same pose may sit one turn away inside the limits.
    for k in (0.0, 2 * math.pi, -2 * math.pi):
        if a0 - eps <= q0 + k <= b0 + eps:
            q0 += k
            break
    for j, (qj, lo, hi) in enumerate(((q0, a0, b0), (q1, a1, b1))):
        if not lo - eps <= qj <= hi + eps:
            raise InvalidParameter(
                "target", _shown(u, v, shown),
                f"reachable within the joint limits of finger {spec.name!r} (elbow {elbow:+d}): joint {j} "
                f"would be {qj:.3f} rad, beyond its limits [{lo:.3f}, {hi:.3f}] rad",
            )
    return np.array([min(max(q0, a0), b0), min(max(q1, a1), b1)])
