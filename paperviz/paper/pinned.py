"""Inputs to the solver: gripped particles (inverse mass 0) following trajectories."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from paperviz.errors import InvalidParameter


@dataclass(frozen=True, eq=False)
class Keyframes:
    """A piecewise-linear trajectory of P points.

    times_s: (K,) strictly increasing; positions: (K, P, 3) float64 (m). Before the first
    time the first keyframe holds, after the last the last one.
    """

    times_s: np.ndarray
    positions: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.times_s, dtype=np.float64)
        p = np.asarray(self.positions, dtype=np.float64)
        if t.ndim != 1 or len(t) == 0 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise InvalidParameter("times_s", self.times_s, "a non-empty, finite, strictly increasing (K,) array")
        if p.ndim != 3 or p.shape[0] != len(t) or p.shape[2] != 3 or not np.all(np.isfinite(p)):
            raise InvalidParameter("positions", p.shape, f"a finite ({len(t)}, P, 3) array")
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "positions", p)

    @classmethod
    def sample(cls, times_s: np.ndarray, f: Callable[[float], np.ndarray]) -> "Keyframes":
        """Keyframes from a function of time giving (P, 3) positions, sampled at times_s."""
        times = np.asarray(times_s, dtype=np.float64)
        return cls(times, np.stack([np.asarray(f(float(t)), dtype=np.float64) for t in times]))

    @property
    def end_s(self) -> float:
        return float(self.times_s[-1])

    def at(self, t: float) -> np.ndarray:
        """(P, 3) positions at time t (s)."""
        ts = self.times_s
        if t <= ts[0]:
            return self.positions[0]
        if t >= ts[-1]:
            return self.positions[-1]
        k = int(np.searchsorted(ts, t, side="right")) - 1
        u = (t - ts[k]) / (ts[k + 1] - ts[k])
        return (1.0 - u) * self.positions[k] + u * self.positions[k + 1]


@dataclass(frozen=True, eq=False)
class GripControl:
    """particle_ids: (P,) int32 particles held (inverse mass 0), moved along trajectory."""

    particle_ids: np.ndarray
    trajectory: Keyframes

    def __post_init__(self) -> None:
        ids = np.asarray(self.particle_ids, dtype=np.int32)
        if ids.ndim != 1 or len(np.unique(ids)) != len(ids):
            raise InvalidParameter("particle_ids", self.particle_ids, "a (P,) array of distinct particle ids")
        if self.trajectory.positions.shape[1] != len(ids):
            raise InvalidParameter(
                "trajectory", self.trajectory.positions.shape, f"positions for {len(ids)} gripped particles"
            )
        object.__setattr__(self, "particle_ids", ids)

    @classmethod
    def free(cls) -> "GripControl":
        """No particle held."""
        return cls(np.zeros(0, dtype=np.int32), Keyframes(np.zeros(1), np.zeros((1, 0, 3))))

    def targets(self, t: float) -> np.ndarray:
        """(P, 3) positions the gripped particles must have at time t (s)."""
        return self.trajectory.at(t)


class StepGrip:
    """One time step's grip: particle_ids (P,) int32 moving linearly from positions_from
    (P, 3) at t0_s to positions_to (P, 3) at t1_s — what a closed-loop runner hands the
    solver each step (the same interface as GripControl, without re-validating the ids 1000
    times a second: the runner checks them once with `GripControl`)."""

    __slots__ = ("particle_ids", "t0_s", "t1_s", "positions_from", "positions_to")

    def __init__(self, particle_ids: np.ndarray, t0_s: float, t1_s: float, positions_from: np.ndarray,
                 positions_to: np.ndarray) -> None:
        self.particle_ids = particle_ids
        self.t0_s, self.t1_s = t0_s, t1_s
        self.positions_from, self.positions_to = positions_from, positions_to

    def targets(self, t: float) -> np.ndarray:
        """(P, 3) positions at time t (s), held outside [t0_s, t1_s]."""
        if t <= self.t0_s:
            return self.positions_from
        if t >= self.t1_s:
            return self.positions_to
        u = (t - self.t0_s) / (self.t1_s - self.t0_s)
        return (1.0 - u) * self.positions_from + u * self.positions_to
