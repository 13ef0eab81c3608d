"""Seeing through a lost marker: where a hidden dot is, from the sheet model and the dots still seen.

The seed's vision failures came from a marker lost from sight at the switching moment. The
`predictive` trigger mode keeps the spline (and so the straightness trigger) going through
such a loss. What it knows of a dot it cannot see comes from two places:

- the **sheet model run along the hand's commands** (`MarkerTemplate`): the nominal sheet
  driven by the same phase program, its four dots projected by the calibrated camera at every
  frame of every phase (phase-relative time τ). It is the family of shapes this operation
  passes through, with where every dot is in each;
- the **dots still seen**: they say *where on that family* the real sheet is. The template
  frame (τ, between frames by linear interpolation) and an image translation that best fit
  the visible dots are found by least squares over a window around the current phase time;
  the hidden dot is the template's dot there, plus the offset it had from the model when it
  was last seen (the real sheet is stiffer, curled or off-centre: that offset moves with it).

Why not the alternatives: a dot's own recent motion, extrapolated, runs off within a few
frames of a swing that turns the edge in 0.1 s; a second sheet simulation stepped alongside
the trial would cost as much as the trial's own physics every frame (the camera runs at
500 fps and the predictor must keep up: bench/vision.py `predictive_hz`), and it would
drift from the real sheet, whose stiffness it does not know, with nothing to pull it back.
Matching by shape does not need to know the stiffness: a stiffer sheet straightens earlier,
and the visible dots match an earlier-looking (later-in-τ) template frame. The search is a
few vectorised numpy operations, tens of µs per frame.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from paperviz.errors import InvalidParameter

SEARCH_S = 0.08  # template frames matched within this much phase time of the present
TRACK_SEARCH_S = 0.012  # once matched, within this much of where the match is expected next
# The match moves on smoothly: from one frame to the next, its phase time advances as it has
# been advancing (a sheet ahead of the model runs through the template faster than real
# time: the pace is learnt, smoothed over a few frames), and a 2 ms jump from there costs
# 1 px², as much as a dot 1 px off; its image shift changes little (1 px costs 1 px²). With
# two dots seen, a free match could jump to another part of the swing that fits them as well.
TAU_PRIOR_PX2_PER_S2 = 2.5e5
SHIFT_PRIOR = 1.0
PACE_SMOOTHING = 0.2  # weight of the newest frame in the learnt pace (template s per real s)
PACE_RANGE = (0.5, 2.0)
MAX_PREDICT_S = 0.4  # a dot unseen for longer than this is lost, not predicted
MIN_VISIBLE = 2  # dots that must still be seen to predict the others: where the match starts,
MIN_VISIBLE_TRACKING = 1  # and once it follows the sheet (one dot anchors the image, the pace the time)
# While every dot is seen nothing needs predicting, and matching every frame would cost as
# much as the tracking: the last frames are kept instead, and matched in order when a dot
# goes missing (the match, its pace and each dot's offset from them); after a loss the match
# goes on for a while, in case the dot goes again.
CATCH_UP_FRAMES = 8
FOLLOW_AFTER_LOSS_S = 0.05


@dataclass(frozen=True)
class PhaseTemplate:
    """One phase of the model's run: tau_s (K,) phase-relative times, increasing; uv (K, E, M, 2)
    the image positions (px) of each tracked edge's M dots at those times."""

    tau_s: np.ndarray
    uv: np.ndarray

    def __post_init__(self) -> None:
        tau, uv = np.asarray(self.tau_s, float), np.asarray(self.uv, float)
        if tau.ndim != 1 or len(tau) < 2 or np.any(np.diff(tau) <= 0):
            raise InvalidParameter("tau_s", tau.shape, "(K,) increasing phase times, K >= 2")
        if uv.ndim != 4 or uv.shape[0] != len(tau) or uv.shape[3] != 2:
            raise InvalidParameter("uv", uv.shape, f"({len(tau)}, edges, markers, 2) pixels")
        object.__setattr__(self, "tau_s", tau)
        object.__setattr__(self, "uv", uv)


@dataclass(frozen=True)
class MarkerTemplate:
    """The sheet model's dots along a phase program: edges (E,) the tracked edges' names, in
    the calibration's order; phases: phase name → PhaseTemplate."""

    edges: tuple[str, ...]
    phases: Mapping[str, PhaseTemplate]

    def phase(self, name: str | None) -> PhaseTemplate | None:
        return self.phases.get(name) if name is not None else None


@dataclass
class _EdgeState:
    offset: np.ndarray  # (M, 2) px: each dot's offset from the matched model when last seen
    tau_s: float | None = None  # the template time matched at the last frame
    shift: np.ndarray | None = None  # (2,) px: the image shift matched then
    pace: float = 1.0  # template time per real time, as matched lately
    recent: deque = field(default_factory=lambda: deque(maxlen=CATCH_UP_FRAMES))  # (time, uv) all seen
    lost_s: float = -np.inf  # when a dot was last missing
    time_s: float | None = None  # that frame's time
    unseen_since: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (M,) s, NaN when seen


@dataclass(frozen=True)
class Prediction:
    """One edge's dots with the hidden ones filled in: uv (M, 2) px; predicted (M,) bool, the
    dots whose position came from the model; tau_s the matched phase time."""

    uv: np.ndarray
    predicted: np.ndarray
    tau_s: float


class MarkerPredictor:
    """Predicts each tracked edge's hidden dots, frame by frame, against a MarkerTemplate.

    The trial tells it where the program is (`begin_phase` at every switch: the hand's
    commands are the phase's); `update(edge_index, time_s, uv, found)` takes the tracker's
    result for one edge and returns a Prediction, or None when nothing needs predicting
    (every dot found: the model is matched and the offsets refreshed) or nothing can be
    (no template for this phase, a dot unseen for too long, or too few dots seen: two to
    start a match, one to go on with it, the template's time then moving at the pace the
    sheet has been going).
    """

    def __init__(self, template: MarkerTemplate, markers: int = 4) -> None:
        self.template = template
        self.markers = markers
        self.reset()

    def reset(self) -> None:
        self._phase: PhaseTemplate | None = None
        self._phase_start_s = 0.0
        self._edges = [_EdgeState(np.zeros((self.markers, 2)), unseen_since=np.full(self.markers, np.nan))
                       for _ in self.template.edges]

    def begin_phase(self, name: str | None, time_s: float) -> None:
        """The program entered phase `name` at time_s (s): match against its template from now."""
        self._phase = self.template.phase(name)
        self._phase_start_s = float(time_s)
        for e in self._edges:
            e.tau_s = e.time_s = e.shift = None
            e.pace = 1.0
            e.recent.clear()

    def update(self, edge: int, time_s: float, uv: np.ndarray, found: np.ndarray) -> Prediction | None:
        """uv: (M, 2) the tracker's positions (lost dots at their last); found: (M,) bool."""
        state = self._edges[edge]
        found = np.asarray(found, bool)
        state.unseen_since[found] = np.nan
        newly = ~found & np.isnan(state.unseen_since)
        state.unseen_since[newly] = time_s
        phase = self._phase
        if phase is None:
            return None
        visible = np.flatnonzero(found)
        if found.all():
            state.recent.append((time_s, np.array(uv, dtype=float)))
            if state.tau_s is not None and time_s - state.lost_s <= FOLLOW_AFTER_LOSS_S:
                self._learn(state, phase, edge, time_s, uv)
            else:
                state.tau_s = None  # caught up again from the kept frames at the next loss
            return None
        state.lost_s = time_s
        if state.tau_s is None:
            for t, seen in state.recent:
                self._learn(state, phase, edge, t, seen)
        needed = MIN_VISIBLE if state.tau_s is None else MIN_VISIBLE_TRACKING
        if len(visible) < needed or np.nanmax(time_s - state.unseen_since) > MAX_PREDICT_S:
            return None
        tau, model, shift = self._match(state, phase, edge, time_s, uv, visible, state.offset)
        out = np.where(found[:, None], uv, model + shift + state.offset)
        return Prediction(out, ~found, tau)

    def _learn(self, state: _EdgeState, phase: PhaseTemplate, edge: int, time_s: float, uv: np.ndarray) -> None:
        """A frame with every dot seen: the match moves on, and each dot's offset from it."""
        every = np.arange(len(uv))
        tau, model, shift = self._match(state, phase, edge, time_s, uv, every, np.zeros_like(state.offset))
        state.offset = uv - model - shift

    def _match(self, state: _EdgeState, phase: PhaseTemplate, edge: int, time_s: float, uv: np.ndarray,
               visible: np.ndarray, offset: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """The template time τ and image shift (2,) that best fit the visible dots (less their
        offsets), near real-time progress; returns (τ, the model's (M, 2) dots at τ, shift)."""
        now = time_s - self._phase_start_s
        tracking = state.tau_s is not None
        expected = state.tau_s + state.pace * (time_s - state.time_s) if tracking else now
        tau = phase.tau_s
        reach = TRACK_SEARCH_S if tracking else SEARCH_S  # past it the prior costs more than any fit gains
        lo, hi = np.searchsorted(tau, [expected - reach, expected + reach])
        lo, hi = max(0, min(lo, len(tau) - 2)), max(min(hi, len(tau)), lo + 2)
        model = phase.uv[lo:hi, edge]  # (K, M, 2)
        target = (uv - offset)[visible]  # (V, 2)
        diff = target[None] - model[:, visible]  # (K, V, 2)
        if tracking:  # each frame's best shift, kept near the last one
            mu = SHIFT_PRIOR
            shift = (diff.sum(axis=1) + mu * state.shift) / (len(visible) + mu)  # (K, 2)
            cost = (((diff - shift[:, None]) ** 2).sum(axis=(1, 2)) + mu * ((shift - state.shift) ** 2).sum(axis=1)
                    + TAU_PRIOR_PX2_PER_S2 * (tau[lo:hi] - expected) ** 2)
        else:  # a phase's first frame: where the dots fit best, from the phase's own time on
            shift = diff.mean(axis=1)
            cost = ((diff - shift[:, None]) ** 2).sum(axis=(1, 2))
        k = int(np.argmin(cost))
        # A parabola through the best frame and its neighbours: the matched time between frames.
        frac = 0.0
        if 0 < k < len(cost) - 1:
            c0, c1, c2 = cost[k - 1], cost[k], cost[k + 1]
            curve = c0 - 2.0 * c1 + c2
            if curve > 0:
                frac = float(np.clip(0.5 * (c0 - c2) / curve, -0.5, 0.5))
        j = k + frac
        j0 = int(np.floor(j))
        j1 = min(j0 + 1, len(cost) - 1)
        w = j - j0
        at = (1.0 - w) * model[j0] + w * model[j1]
        best_tau = float((1.0 - w) * tau[lo + j0] + w * tau[lo + j1])
        best_shift = (target - at[visible]).sum(axis=0)
        if tracking:
            best_shift = (best_shift + SHIFT_PRIOR * state.shift) / (len(visible) + SHIFT_PRIOR)
        else:
            best_shift = best_shift / len(visible)
        if tracking and time_s > state.time_s:
            seen_pace = (best_tau - state.tau_s) / (time_s - state.time_s)
            state.pace = float(np.clip((1 - PACE_SMOOTHING) * state.pace + PACE_SMOOTHING * seen_pace, *PACE_RANGE))
        state.tau_s, state.time_s, state.shift = best_tau, time_s, best_shift
        return best_tau, at, best_shift
