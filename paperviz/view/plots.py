"""The live plots' data: everything a run measured, kept for the whole run, drawn decimated.

`PlotHistory` collects the plot samples of every display frame and the trigger firings and
phase switches among its events, and gives the series a uPlot chart draws: the edges' bends
over time (what the camera measured, the simulator's truth, the trigger's straight band and
a mark at every firing), and the shape over time as one row per letter; the bend chart's y
range (`bend_range_rad`, the whole run's bends and the band) and what each chart's legend says
beside each series' name (the latest bends, the firings, the time in each shape).

A camera bend past ±BEND_VALID_RAD is not a measurement (the camera's 3D estimate runs off, to
±15 rad, when it sees the edge edge-on; the fit ignores it the same way): it is kept as "not
seen", so the chart scales to what was measured and to the truth.
"""

from __future__ import annotations

import math

import numpy as np

from paperviz.studies.fit.target import measured
from paperviz.view.bends import EDGES, decimate, mark
from paperviz.view.display import SHAPES, PlotSamples

MIN_HALF_RANGE_RAD = 0.5  # the bend chart shows at least ±this, so a sheet at rest is not drawn as noise
NOT_SEEN_FRACTION = 0.04  # the "edge not seen" marks sit this far up from the chart's bottom
# Shape rows from the top: the goal A first.
SHAPE_ROWS = {"A": 5.0, "B": 4.0, "C": 3.0, "D": 2.0, "E": 1.0}
NO_READING = "—"


def bend_range_rad(bends: np.ndarray, straight_bend_rad: float = 0.0) -> tuple[float, float]:
    """A bend chart's y range (lo, hi) rad for these bends (any shape, NaN ignored): from the
    lowest to the highest of them, of the straight band ±straight_bend_rad and of
    ±MIN_HALF_RANGE_RAD, widened by a twentieth of that span on each side and out to a round
    step (1, 2 or 5 × 10ⁿ, at most a fifth of the span), so that every peak and the band are
    on the chart and the range moves only when the data pass it."""
    finite = np.asarray(bends, dtype=float)
    finite = finite[np.isfinite(finite)]
    half = max(abs(float(straight_bend_rad)), MIN_HALF_RANGE_RAD)
    lo = min(float(finite.min()) if finite.size else 0.0, -half)
    hi = max(float(finite.max()) if finite.size else 0.0, half)
    span = hi - lo
    lo, hi = lo - span / 20, hi + span / 20
    power = 10.0 ** math.floor(math.log10(span / 5))
    step = max(m * power for m in (1.0, 2.0, 5.0) if m * power <= span / 5)
    return round(math.floor(lo / step) * step, 12), round(math.ceil(hi / step) * step, 12)  # no 0.6000000000000001


def reading(value: float) -> str:
    """A bend as a legend shows it: "−0.84" (rad, two decimals, a true minus), "—" for NaN."""
    return f"{value:.2f}".replace("-", "−") if math.isfinite(value) else NO_READING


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
            self._chunks.append(np.stack([samples.time_s, measured(samples.seen_alpha), measured(samples.seen_beta),
                                          samples.true_alpha, samples.true_beta, samples.shape], axis=1))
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

    def bend_range_rad(self) -> tuple[float, float]:
        """The bend chart's y range (rad) for every sample so far, decimated away or not
        (bend_range_rad of the camera's and the true bends and the straight band)."""
        return bend_range_rad(self._all()[:, 1:5], self.straight_bend_rad)

    def bend_readings(self) -> tuple[str, ...]:
        """What the bend chart's legend says after each series' name (time excluded, 9
        strings): each bend's latest value (reading(), "—" while it has none), the straight
        band's edges ("+0.02", "−0.02"), the firings and the hand's switches so far ("×1"),
        and for how long a watched edge was not seen ("0.12 s"); all "—" before any sample."""
        rows = self._all()
        if not len(rows):
            return (NO_READING,) * (len(EDGES) * 2 + 5)
        latest = [reading(rows[-1, col]) for col in range(1, 5)]
        lost = self._lost(rows)
        band = reading(self.straight_bend_rad)
        return (*latest, f"+{band}", f"−{band}", f"×{len(self.triggers)}", f"×{len(self.hand_switches)}",
                f"{_seconds(rows[:, 0], lost):.2f} s")

    def shape_readings(self) -> tuple[str, ...]:
        """What the shape chart's legend says after each letter (5 strings, A first): how long
        the sheet has been in that shape so far ("0.35 s"), "—" for a shape it never took."""
        rows = self._all()
        shape = np.where(np.isfinite(rows[:, 5]), rows[:, 5], -1).astype(int)
        out = []
        for k in range(len(SHAPES)):
            there = shape == k
            out.append(f"{_seconds(rows[:, 0], there):.2f} s" if there.any() else NO_READING)
        return tuple(out)

    def _lost(self, r: np.ndarray) -> np.ndarray:
        """(K,) bool: a watched edge had no camera bend at that sample (rows r of _all())."""
        lost = np.zeros(len(r), dtype=bool)
        for edge in self.watched:
            lost |= ~np.isfinite(r[:, 1 + EDGES.index(edge)])
        return lost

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
        true bend without one). "Not seen" is near the bottom of bend_range_rad()
        (NOT_SEEN_FRACTION of it up) where a watched edge has no camera bend, NaN elsewhere."""
        rows = self._all()
        keep = self._kept(max_points)
        r = rows[keep] if len(rows) else np.full((1, 6), np.nan)
        t = r[:, 0] if len(rows) else np.zeros(1)
        marks = self._marks(t, r, self.triggers)
        switched = self._marks(t, r, self.hand_switches)
        flat = np.full(len(t), self.straight_bend_rad if len(rows) else np.nan)  # no lone dot before a run
        lost = self._lost(r) if len(rows) else np.zeros(len(t), dtype=bool)
        lo, hi = self.bend_range_rad()
        not_seen = np.where(lost, lo + NOT_SEEN_FRACTION * (hi - lo), np.nan)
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


def _seconds(t: np.ndarray, where: np.ndarray) -> float:
    """How long (s) the samples at times t (K,) flagged in where (K,) last, each sample
    counting until the next one (the last one as long as the one before it)."""
    if len(t) < 2:
        return 0.0
    dt = np.diff(t, append=2 * t[-1] - t[-2])
    return float(dt[where].sum())
