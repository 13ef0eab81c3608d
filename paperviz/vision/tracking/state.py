"""A tracker's per-marker state and its result after each frame (shared by every tracker)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from paperviz.errors import InvalidParameter
from paperviz.vision.tracking.order import _offenders
from paperviz.vision.tracking.settings import TrackerSettings


@dataclass(frozen=True)
class TrackResult:
    """The markers after one frame.

    Attributes
    ----------
    uv : (M, 2) float64
        Marker positions in pixels ``(u, v)``; a lost marker keeps its last position.
    found : (M,) bool
        Whether each marker was found in this frame.
    newly_lost : tuple of int
        Markers found in the previous frame (or initially) but not in this one.
    reacquired : tuple of int
        Markers lost in the previous frame and found again in this one.
    """

    uv: np.ndarray
    found: np.ndarray
    newly_lost: tuple[int, ...]
    reacquired: tuple[int, ...]

    @property
    def all_found(self) -> bool:
        """True when every marker was found in this frame."""
        return bool(self.found.all())


def _check_initial_uv(initial_uv: object) -> np.ndarray:
    uv = np.array(initial_uv, dtype=np.float64)
    if uv.ndim != 2 or uv.shape[0] < 1 or uv.shape[1] != 2 or not np.isfinite(uv).all():
        raise InvalidParameter("initial_uv", initial_uv, "a finite (M, 2) array of pixel positions, M >= 1")
    return uv


class _MarkerState:
    """Per-marker bookkeeping shared by the trackers (plain Python lists: tiny M, hot path)."""

    def __init__(self, initial_uv: object, settings: TrackerSettings) -> None:
        uv = _check_initial_uv(initial_uv)
        self.settings = settings
        self.count = len(uv)
        self.u = [float(x) for x in uv[:, 0]]
        self.v = [float(x) for x in uv[:, 1]]
        self.du = [0.0] * self.count  # last velocity, px/frame (0 when unknown)
        self.dv = [0.0] * self.count
        self.found = [True] * self.count
        self.frames_lost = [0] * self.count
        self.hinted = [False] * self.count  # a lost marker's position is a model's prediction

    def finish(self, nu: list[float], nv: list[float], nfound: list[bool], jump: list[float]) -> TrackResult:
        """Apply the order rules to this frame's detections and update the state."""
        for i in _offenders(nu, nv, nfound, jump, self.settings.window_px / 2):
            nfound[i] = False
        found = self.found
        u, v = self.u, self.v
        newly_lost = ()
        reacquired = ()
        for i in range(self.count):
            if nfound[i]:
                if found[i]:
                    self.du[i] = nu[i] - u[i]
                    self.dv[i] = nv[i] - v[i]
                else:
                    reacquired += (i,)
                    self.du[i] = self.dv[i] = 0.0
                    self.frames_lost[i] = 0
                u[i] = nu[i]
                v[i] = nv[i]
            else:
                if found[i]:
                    newly_lost += (i,)
                self.frames_lost[i] += 1
        self.found = nfound
        return TrackResult(np.array((u, v)).T.copy(), np.array(nfound), newly_lost, reacquired)

    def finish_in_order(self, nu: list[float], nv: list[float], uv: np.ndarray) -> TrackResult:
        """finish() when every marker was found before and now, none coinciding and all in
        order (_in_order): velocities and positions move on, nothing is lost or reacquired.
        uv: (M, 2) the same positions, owned by the result."""
        u, v, du, dv = self.u, self.v, self.du, self.dv
        for i in range(self.count):
            du[i] = nu[i] - u[i]
            dv[i] = nv[i] - v[i]
            u[i] = nu[i]
            v[i] = nv[i]
        self.found = [True] * self.count
        return TrackResult(uv, np.ones(self.count, dtype=bool), (), ())

    def predicted(self, i: int) -> tuple[float, float]:
        """Where lost marker ``i`` should be now: last position + last velocity × frames lost.

        The extrapolated displacement is capped at ``search_px`` pixels.
        """
        n = self.frames_lost[i] + 1
        du, dv = self.du[i] * n, self.dv[i] * n
        d = math.hypot(du, dv)
        cap = self.settings.search_px
        if d > cap:
            du, dv = du * cap / d, dv * cap / d
        return self.u[i] + du, self.v[i] + dv
