"""The bend series: each edge's bend over time, as the camera measured it and as the simulator
knew it, the one form both pages' plots and the picture for slides are drawn from.

A running trial gives one sample per camera frame (`frame_bends`, collected by the display
frames into the live plot's history); a recording gives the same samples back from its
curvature messages (`BendSeries`, replay.recording). Drawing them takes the same two steps
everywhere: thin the samples to what a chart can draw (`decimate`), and mark the sample
nearest an instant such as a trigger firing (`mark`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterable

import numpy as np

if TYPE_CHECKING:
    from paperviz.sim.frames import TrialFrame

EDGES = ("alpha", "beta")


def frame_bends(frame: "TrialFrame") -> tuple[dict[str, float], dict[str, float]]:
    """(seen, true) of one camera frame of a trial, edge → bend (rad): seen the camera's,
    calibrated to 3D (NaN where vision is off or did not measure the edge); true the
    simulator's."""
    seen = {e: math.nan for e in EDGES}
    if frame.vision is not None:
        for obs in frame.vision.edges:
            if obs.bend_3d is not None:
                seen[obs.name] = float(obs.bend_3d)
    c = frame.curvatures
    return seen, {"alpha": float(c.alpha_bend), "beta": float(c.beta_bend)}


@dataclass(frozen=True)
class BendSeries:
    """The bends at every camera frame: time_s (K,); seen[edge]: the camera's calibrated bend
    (K,) rad, NaN where not measured; true[edge]: the simulator's (K,), NaN without it."""

    time_s: np.ndarray
    seen: dict[str, np.ndarray]
    true: dict[str, np.ndarray]

    @property
    def watched(self) -> tuple[str, ...]:
        """The edges the camera measured at least once."""
        return tuple(e for e in EDGES if np.isfinite(self.seen[e]).any())

    def bend(self, edge: str) -> np.ndarray:
        """(K,) the edge's bend: the camera's, or the simulator's truth when the camera never
        measured it (open loop)."""
        seen = self.seen[edge]
        return seen if np.isfinite(seen).any() else self.true[edge]


def decimate(n: int, stride: int, keep: Iterable[np.ndarray] = ()) -> np.ndarray:
    """Indices of every stride-th of n samples, the last one, and those flagged in each keep
    mask (n,) (a mark must not be thinned away), increasing, without repeats."""
    if not n:
        return np.zeros(0, dtype=int)
    idx = np.arange(0, n, max(1, int(stride)))
    extra = [np.flatnonzero(k) for k in keep]
    return np.unique(np.concatenate([idx, *extra, [n - 1]]).astype(int))


def mark(t: np.ndarray, y: np.ndarray, at_s: float | None, otherwise: float | np.ndarray = 0.0,
         out: np.ndarray | None = None) -> np.ndarray:
    """A marks series on t (K,): NaN except at the sample nearest at_s (none when at_s is None
    or there are no samples), where it is y there, or `otherwise` (a value, or (K,) values)
    where y is NaN. out: add the mark to this series instead of a new one."""
    if out is None:
        out = np.full(len(t), np.nan)
    if at_s is not None and len(t):
        i = int(np.argmin(np.abs(t - at_s)))
        fallback = otherwise[i] if isinstance(otherwise, np.ndarray) else otherwise
        out[i] = y[i] if np.isfinite(y[i]) else fallback
    return out
