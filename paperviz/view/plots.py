"""The live plots' data: everything a run measured, kept for the whole run, drawn decimated.

`PlotHistory` collects the plot samples of every display frame and the trigger firings and
phase switches among its events, and gives the series a uPlot chart draws: the edges' bends
over time (what the camera measured, the simulator's truth, the trigger's straight band and
a mark at every firing), and the shape over time as one row per letter.
"""

from __future__ import annotations

import math

import numpy as np

from paperviz.view.bends import EDGES, decimate, mark
from paperviz.view.display import SHAPES, PlotSamples

BEND_SERIES = ("time (s)", "α bend, camera", "β bend, camera", "α bend, true", "β bend, true", "straight +",
               "straight −", "trigger fired", "hand switched", "edge not seen")
BEND_RANGE_RAD = (-3.0, 3.0)  # the bend plot's fixed y range; the "edge not seen" marks sit near its bottom
NOT_SEEN_AT = -2.7
# Shape rows from the top: the goal A first.
SHAPE_ROWS = {"A": 5.0, "B": 4.0, "C": 3.0, "D": 2.0, "E": 1.0}


class PlotHistory:
    """A run's plot data; straight_bend_rad: the trigger's |bend| below which an edge is
    straight; watched: the edges the camera tracks for the trigger (none: vision is off, so
    an edge without a camera bend is not "not seen")."""

    def __init__(self, straight_bend_rad: float, watched: tuple[str, ...] = ()) -> None:
        self.straight_bend_rad = straight_bend_rad
        self.watched = tuple(watched)
        self._chunks: list[np.ndarray] = []  # (S, 6) rows of PlotSamples
        self._rows: np.ndarray | None = None
        self.triggers: list[tuple[float, str]] = []  # (time s, edge)
        self.switches: list[tuple[float, str]] = []  # (time s, phase that ended)
        self.hand_switches: list[tuple[float, str]] = []  # (time s, edge) a straight-edge exit switched the hand

    def add(self, samples: PlotSamples, events=()) -> None:
        if len(samples):
            self._chunks.append(np.stack([samples.time_s, samples.seen_alpha, samples.seen_beta, samples.true_alpha,
                                          samples.true_beta, samples.shape], axis=1))
            self._rows = None
        for e in events:
            if e["kind"] == "trigger":
                self.triggers.append((float(e["time_s"]), str(e["edge"])))
            elif e["kind"] == "switch":
                self.switches.append((float(e["time_s"]), str(e["phase"])))
                if e.get("edge"):
                    self.hand_switches.append((float(e["time_s"]), str(e["edge"])))

    def _all(self) -> np.ndarray:
        if self._rows is None:
            self._rows = np.concatenate(self._chunks) if self._chunks else np.zeros((0, 6))
            self._chunks = [self._rows] if len(self._rows) else []
        return self._rows

    def __len__(self) -> int:
        return len(self._all())

    def _kept(self, max_points: int) -> np.ndarray:
        n = len(self._all())
        return decimate(n, math.ceil(n / max(2, max_points)))

    def bend_series(self, max_points: int = 800) -> tuple[np.ndarray, ...]:
        """(time, α camera, β camera, α true, β true, +straight, −straight, trigger marks,
        switch marks, not seen), each (K,) float64, 1 ≤ K ≤ max_points + 1 (a run with no
        sample yet gives one NaN row: a chart needs a point to start from). Trigger marks are
        NaN except at the sample nearest each firing of the straightness trigger, switch marks
        at each switch of the hand out of a phase that waited for a straight edge (by its
        trigger, its fixed time or its timeout): there they are the edge's camera bend (its
        true bend without one). "Not seen" is NOT_SEEN_AT where a watched edge has no camera
        bend, NaN elsewhere."""
        rows = self._all()
        keep = self._kept(max_points)
        r = rows[keep] if len(rows) else np.full((1, 6), np.nan)
        t = r[:, 0] if len(rows) else np.zeros(1)
        marks = self._marks(t, r, self.triggers)
        switched = self._marks(t, r, self.hand_switches)
        flat = np.full(len(t), self.straight_bend_rad)
        cols = [1 + EDGES.index(e) for e in self.watched]
        lost = np.zeros(len(t), dtype=bool)
        for col in cols:
            lost |= ~np.isfinite(r[:, col])
        if not len(rows):
            lost[:] = False
        not_seen = np.where(lost, NOT_SEEN_AT, np.nan)
        return (t, r[:, 1], r[:, 2], r[:, 3], r[:, 4], flat, -flat, marks, switched, not_seen)

    @staticmethod
    def _marks(t: np.ndarray, r: np.ndarray, at: list[tuple[float, str]]) -> np.ndarray:
        marks = np.full(len(t), np.nan)
        if len(r) and np.isfinite(t).all():
            for time_s, edge in at:  # the camera's bend there, else the true one
                col = 1 + EDGES.index(edge)
                mark(t, r[:, col], time_s, otherwise=r[:, col + 2], out=marks)
        return marks

    def shape_series(self, max_points: int = 800) -> tuple[np.ndarray, ...]:
        """(time, row of A, row of B, …, row of E): each letter's row (A at the top) where the
        sheet was in that shape, NaN elsewhere (one NaN row before any sample)."""
        rows = self._all()
        r = rows[self._kept(max_points)] if len(rows) else np.full((1, 6), np.nan)
        shape = np.where(np.isfinite(r[:, 5]), r[:, 5], -1).astype(int)
        out = [r[:, 0] if len(rows) else np.zeros(1)]
        for k, letter in enumerate(SHAPES):
            out.append(np.where(shape == k, SHAPE_ROWS[letter], np.nan))
        return tuple(out)
