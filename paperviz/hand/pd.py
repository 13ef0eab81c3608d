"""Joint PD control at 1 kHz with motor limits, and piecewise-linear joint trajectories.

Each joint is a second-order system driven by its motor through a PD law (the seed paper's
servo: PD on the joint angles with a 1 ms sampling time):

    τ = clip(kp·(q* − q) + kd·(q̇* − q̇), ±τ_max),   I·q̈ = τ

integrated semi-implicitly at ≤ 1 ms, with the speed clipped to the motor's limit and the
angle clamped at the joint's stops. q̇* is 0 for a set-point (the plain kp·e − kd·q̇ law) or
a trajectory's slope (velocity feed-forward, so a ramp is tracked without lag). Link
gravity is not modelled: a 10 g link of 40 mm loads its joint with ≈ 4 mN·m, 0.2 % of the
torque limit, and the controller is taken to compensate the arm's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numba
import numpy as np

from paperviz.errors import InvalidParameter
from paperviz.hand.finger import FingerSpec

CONTROL_DT_S = 0.001

# Explicit damping is stable while dt·kd/I < 2; keep well inside it.
MAX_DAMPING_STEP = 1.0
MAX_OMEGA_STEP = 0.5  # dt·√(kp/I)


def _array(value: object, name: str, allowed: str, n: int | None = None) -> np.ndarray:
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidParameter(name, value, allowed) from None
    if a.ndim == 0 and n is not None:
        a = np.full(n, float(a))
    if a.ndim != 1 or (n is not None and a.shape != (n,)) or not np.all(np.isfinite(a)):
        raise InvalidParameter(name, value, allowed)
    return a


@dataclass(frozen=True, eq=False)
class JointSet:
    """The actuated joints a servo drives, as a table of (J,) float64 arrays.

    names: (J,) joint names; inertia_kg_m2, max_torque_nm, max_speed_rad_s: motor figures;
    lower_rad, upper_rad: the joint stops.
    """

    names: tuple[str, ...]
    inertia_kg_m2: np.ndarray
    max_torque_nm: np.ndarray
    max_speed_rad_s: np.ndarray
    lower_rad: np.ndarray
    upper_rad: np.ndarray

    def __post_init__(self) -> None:
        names = tuple(str(n) for n in self.names)
        n = len(names)
        if n == 0 or len(set(names)) != n:
            raise InvalidParameter("names", self.names, "one or more distinct joint names")
        object.__setattr__(self, "names", names)
        for name, allowed in (
            ("inertia_kg_m2", "> 0 kg·m²"), ("max_torque_nm", "> 0 N·m"), ("max_speed_rad_s", "> 0 rad/s"),
        ):
            a = _array(getattr(self, name), name, f"{n} finite values {allowed}", n)
            if np.any(a <= 0.0):
                raise InvalidParameter(name, a.tolist(), f"{n} finite values {allowed}")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        lo = _array(self.lower_rad, "lower_rad", f"{n} finite angles (rad)", n)
        hi = _array(self.upper_rad, "upper_rad", f"{n} finite angles (rad)", n)
        if np.any(lo >= hi):
            raise InvalidParameter("upper_rad", hi.tolist(), "above lower_rad for every joint")
        for name, a in (("lower_rad", lo), ("upper_rad", hi)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def __len__(self) -> int:
        return len(self.names)

    @classmethod
    def of_finger(cls, spec: FingerSpec) -> "JointSet":
        """The two joints of a finger, named "<finger>/0" and "<finger>/1"."""
        lim = np.asarray(spec.joint_limits_rad)
        return cls(
            names=(f"{spec.name}/0", f"{spec.name}/1"),
            inertia_kg_m2=np.asarray(spec.link_inertia_kg_m2),
            max_torque_nm=np.asarray(spec.max_torque_nm),
            max_speed_rad_s=np.asarray(spec.max_speed_rad_s),
            lower_rad=lim[:, 0],
            upper_rad=lim[:, 1],
        )

    @classmethod
    def concat(cls, parts: Sequence["JointSet"]) -> "JointSet":
        """The joints of several sets, in order."""
        if not parts:
            raise InvalidParameter("parts", parts, "at least one JointSet")
        return cls(
            names=tuple(n for p in parts for n in p.names),
            **{
                f: np.concatenate([getattr(p, f) for p in parts])
                for f in ("inertia_kg_m2", "max_torque_nm", "max_speed_rad_s", "lower_rad", "upper_rad")
            },
        )

    def clamp(self, q: np.ndarray) -> np.ndarray:
        """(J,) angles clamped to the joint stops."""
        return np.clip(q, self.lower_rad, self.upper_rad)


@dataclass(frozen=True, eq=False)
class PDGains:
    """kp: (J,) N·m/rad, kd: (J,) N·m·s/rad, one per joint."""

    kp: np.ndarray
    kd: np.ndarray

    def __post_init__(self) -> None:
        kp = _array(self.kp, "kp", "finite gains ≥ 0 (N·m/rad), one per joint")
        kd = _array(self.kd, "kd", "finite gains ≥ 0 (N·m·s/rad), one per joint", len(kp))
        if np.any(kp < 0.0) or np.any(kd < 0.0):
            raise InvalidParameter("gains", (kp.tolist(), kd.tolist()), "finite gains ≥ 0")
        for name, a in (("kp", kp), ("kd", kd)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def __len__(self) -> int:
        return len(self.kp)

    @classmethod
    def tuned(cls, inertia_kg_m2: np.ndarray, bandwidth_rad_s: float | np.ndarray, damping_ratio: float = 1.0) -> "PDGains":
        """Gains that give each joint I·q̈ + kd·q̇ + kp·q = 0 the natural frequency
        bandwidth_rad_s (scalar or (J,)) and the damping ratio given (1: critically damped)."""
        i = _array(inertia_kg_m2, "inertia_kg_m2", "finite inertias > 0 (kg·m²)")
        w = _array(bandwidth_rad_s, "bandwidth_rad_s", "finite frequencies > 0 (rad/s)", len(i))
        if np.any(i <= 0.0) or np.any(w <= 0.0):
            raise InvalidParameter("bandwidth_rad_s", w.tolist(), "finite frequencies > 0 rad/s with inertias > 0")
        if not math.isfinite(damping_ratio) or damping_ratio <= 0.0:
            raise InvalidParameter("damping_ratio", damping_ratio, "a finite ratio > 0")
        return cls(kp=i * w * w, kd=2.0 * damping_ratio * i * w)


# Closed-loop natural frequencies of the default gains (rad/s): a finger settles a 1 rad
# step in ≈ 0.1 s (critically damped, 2 % band at ≈ 5.8/ω); the arm carries the whole hand.
FINGER_BANDWIDTH_RAD_S = 60.0
ARM_BANDWIDTH_RAD_S = 40.0


class JointServo:
    """J joints under PD control with torque, speed and position limits.

    State (all (J,) float64): q (rad), qd (rad/s), torque_nm (the last commanded, after
    saturation), and time_s. step() advances it; nothing else changes it.
    """

    def __init__(self, joints: JointSet, gains: PDGains, q0: np.ndarray | None = None, qd0: np.ndarray | None = None) -> None:
        n = len(joints)
        if len(gains) != n:
            raise InvalidParameter("gains", len(gains), f"gains for {n} joints")
        damping_step = CONTROL_DT_S * gains.kd / joints.inertia_kg_m2
        omega_step = CONTROL_DT_S * np.sqrt(gains.kp / joints.inertia_kg_m2)
        if np.any(damping_step >= MAX_DAMPING_STEP) or np.any(omega_step >= MAX_OMEGA_STEP):
            raise InvalidParameter(
                "gains", (gains.kp.tolist(), gains.kd.tolist()),
                f"stable at 1 kHz: dt·kd/I < {MAX_DAMPING_STEP} and dt·√(kp/I) < {MAX_OMEGA_STEP} for every joint",
            )
        self.joints = joints
        self.gains = gains
        q = np.zeros(n) if q0 is None else _array(q0, "q0", f"{n} finite angles (rad)", n)
        qd = np.zeros(n) if qd0 is None else _array(qd0, "qd0", f"{n} finite speeds (rad/s)", n)
        if np.any(q < joints.lower_rad - 1e-12) or np.any(q > joints.upper_rad + 1e-12):
            raise InvalidParameter("q0", q.tolist(), "angles within the joint limits")
        self.q = joints.clamp(q)
        self.qd = np.clip(qd, -joints.max_speed_rad_s, joints.max_speed_rad_s)
        self.torque_nm = np.zeros(n)
        self.time_s = 0.0

    @classmethod
    def for_finger(cls, spec: FingerSpec, gains: PDGains | None = None, q0: np.ndarray | None = None) -> "JointServo":
        """A servo for one finger's two joints (default gains: FINGER_BANDWIDTH_RAD_S)."""
        joints = JointSet.of_finger(spec)
        return cls(joints, gains or PDGains.tuned(joints.inertia_kg_m2, FINGER_BANDWIDTH_RAD_S), q0)

    def step(self, q_target: np.ndarray, dt: float = CONTROL_DT_S, qd_target: np.ndarray | None = None) -> np.ndarray:
        """Advance by dt (s) toward q_target (J,) (rad); returns q (a copy).

        qd_target: (J,) rad/s feed-forward speed, e.g. Trajectory.velocity(t); default 0.
        Steps longer than 1 ms are split into 1 ms substeps. (A numba kernel doing exactly
        what step_reference does, operation for operation.)
        """
        n = len(self.joints)
        target, vel = q_target, qd_target
        fast = (
            type(target) is np.ndarray and target.dtype == np.float64 and target.shape == (n,)
            and (vel is None or (type(vel) is np.ndarray and vel.dtype == np.float64 and vel.shape == (n,)))
            and type(dt) is float and 0.0 < dt < math.inf
        )
        if fast:
            if vel is None:
                vel = self._no_speed
            substeps = max(1, math.ceil(dt / CONTROL_DT_S - 1e-9))
            q, qd, tau = np.empty(n), np.empty(n), np.empty(n)
            if _servo_kernel(self.q, self.qd, target, vel, self._table, dt / substeps, substeps, q, qd, tau):
                self.q, self.qd, self.torque_nm = q, qd, tau
                self.time_s += dt
                return q.copy()
        return self.step_reference(q_target, dt, qd_target)  # validates (and raises) as it always did

    def step_reference(self, q_target: np.ndarray, dt: float = CONTROL_DT_S, qd_target: np.ndarray | None = None) -> np.ndarray:
        """step() in plain numpy: the slow, obviously correct twin the kernel is tested against."""
        n = len(self.joints)
        target = _array(q_target, "q_target", f"{n} finite angles (rad)", n)
        vel = np.zeros(n) if qd_target is None else _array(qd_target, "qd_target", f"{n} finite speeds (rad/s)", n)
        if not math.isfinite(dt) or dt <= 0.0:
            raise InvalidParameter("dt", dt, "a finite time step > 0 s")
        j = self.joints
        target = j.clamp(target)  # a set-point beyond the stops is the stop
        substeps = max(1, math.ceil(dt / CONTROL_DT_S - 1e-9))
        h = dt / substeps
        for _ in range(substeps):
            tau = self.gains.kp * (target - self.q) + self.gains.kd * (vel - self.qd)
            tau = np.clip(tau, -j.max_torque_nm, j.max_torque_nm)
            self.qd = np.clip(self.qd + h * tau / j.inertia_kg_m2, -j.max_speed_rad_s, j.max_speed_rad_s)
            self.q = self.q + h * self.qd
            low, high = self.q < j.lower_rad, self.q > j.upper_rad
            self.q = j.clamp(self.q)
            self.qd = np.where(low, np.maximum(self.qd, 0.0), np.where(high, np.minimum(self.qd, 0.0), self.qd))
            self.torque_nm = tau
        self.time_s += dt
        return self.q.copy()

    @property
    def _table(self) -> np.ndarray:
        """(7, J) kp, kd, inertia, torque limit, speed limit, lower and upper stop, for the kernel."""
        t = self.__dict__.get("_table_cache")
        if t is None or t[0] is not self.joints or t[1] is not self.gains:
            j, g = self.joints, self.gains
            table = np.ascontiguousarray(
                np.stack([g.kp, g.kd, j.inertia_kg_m2, j.max_torque_nm, j.max_speed_rad_s, j.lower_rad, j.upper_rad])
            )
            t = (j, g, table)
            self.__dict__["_table_cache"] = t
        return t[2]

    @property
    def _no_speed(self) -> np.ndarray:
        z = self.__dict__.get("_zeros")
        if z is None or len(z) != len(self.joints):
            z = np.zeros(len(self.joints))
            self.__dict__["_zeros"] = z
        return z


@numba.njit(cache=True, boundscheck=False)
def _servo_kernel(q, qd, target, vel, table, h, substeps, q_out, qd_out, tau_out):
    """JointServo.step_reference joint by joint, the same float64 operations in the same
    order (np.clip(x, lo, hi) is min(max(x, lo), hi) with max(a, b) = a if a > b else b).
    Returns False, touching nothing, if a target or speed is not finite."""
    n = q.shape[0]
    for i in range(n):
        if not (math.isfinite(target[i]) and math.isfinite(vel[i])):
            return False
    for i in range(n):
        kp = table[0, i]
        kd = table[1, i]
        inertia = table[2, i]
        max_tau = table[3, i]
        max_speed = table[4, i]
        lo = table[5, i]
        hi = table[6, i]
        t = target[i]
        t = t if t > lo else lo
        t = t if t < hi else hi
        qi = q[i]
        qdi = qd[i]
        v = vel[i]
        tau = 0.0
        for _ in range(substeps):
            tau = kp * (t - qi) + kd * (v - qdi)
            tau = tau if tau > -max_tau else -max_tau
            tau = tau if tau < max_tau else max_tau
            qdi = qdi + h * tau / inertia
            qdi = qdi if qdi > -max_speed else -max_speed
            qdi = qdi if qdi < max_speed else max_speed
            qi = qi + h * qdi
            low = qi < lo
            high = qi > hi
            qi = qi if qi > lo else lo
            qi = qi if qi < hi else hi
            if low:
                qdi = qdi if qdi >= 0.0 else 0.0
            elif high:
                qdi = qdi if qdi <= 0.0 else 0.0
        q_out[i] = qi
        qd_out[i] = qdi
        tau_out[i] = tau
    return True


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Piecewise-linear joint targets: times_s (K,) strictly increasing, q (K, J) rad.

    Before the first time the first row holds, after the last the last one.
    """

    times_s: np.ndarray
    q: np.ndarray

    def __post_init__(self) -> None:
        t = np.array(self.times_s, dtype=np.float64)
        try:
            q = np.array(self.q, dtype=np.float64)
        except (TypeError, ValueError):
            q = np.zeros(0)
        if t.ndim != 1 or len(t) == 0 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise InvalidParameter("times_s", self.times_s, "a non-empty, finite, strictly increasing (K,) array (s)")
        if q.ndim != 2 or q.shape[0] != len(t) or q.shape[1] == 0 or not np.all(np.isfinite(q)):
            raise InvalidParameter("q", np.shape(self.q), f"a finite ({len(t)}, J) array of joint angles (rad)")
        t.setflags(write=False)
        q.setflags(write=False)
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "q", q)

    @classmethod
    def hold(cls, q: np.ndarray, time_s: float = 0.0) -> "Trajectory":
        """Hold the angles q (J,) from time_s on."""
        return cls(np.array([time_s]), np.asarray(q, dtype=np.float64)[None])

    @property
    def joint_count(self) -> int:
        return self.q.shape[1]

    @property
    def start_s(self) -> float:
        return float(self.times_s[0])

    @property
    def end_s(self) -> float:
        return float(self.times_s[-1])

    def then(self, time_s: float, q: np.ndarray) -> "Trajectory":
        """This trajectory with one more waypoint (time_s after end_s, q (J,))."""
        return Trajectory(np.append(self.times_s, time_s), np.vstack([self.q, np.asarray(q, dtype=np.float64)[None]]))

    def _segment(self, t: float) -> tuple[int, float]:
        k = int(np.searchsorted(self.times_s, t, side="right")) - 1
        k = min(max(k, 0), len(self.times_s) - 2)
        return k, (t - self.times_s[k]) / (self.times_s[k + 1] - self.times_s[k])

    def at(self, t: float) -> np.ndarray:
        """(J,) target angles (rad) at time t (s)."""
        ts = self.times_s
        if t <= ts[0]:
            return self.q[0].copy()
        if t >= ts[-1]:
            return self.q[-1].copy()
        k, u = self._segment(t)
        return (1.0 - u) * self.q[k] + u * self.q[k + 1]

    def velocity(self, t: float) -> np.ndarray:
        """(J,) slope (rad/s) of the segment at time t; 0 outside the trajectory."""
        ts = self.times_s
        if t < ts[0] or t >= ts[-1] or len(ts) < 2:
            return np.zeros(self.joint_count)
        k, _ = self._segment(t)
        return (self.q[k + 1] - self.q[k]) / (ts[k + 1] - ts[k])
