"""The replay page's plots as data: the tracked edge's bend of the first recording, of the
second on its clock and their difference, marked at the player's time and at each one's
trigger; and the first recording's joints. Computed here, drawn by the page.

The bends are the recordings' bend series (view.bends) compared on the first one's samples
(replay.compare), thinned to about `points` samples for a chart, never thinning a mark away.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from paperviz.replay.align import Alignment
from paperviz.replay.compare import compare
from paperviz.replay.recording import Recording
from paperviz.view.bends import decimate, mark

PLOT_POINTS = 400  # about as many samples as a chart draws of a whole recording


@dataclass(frozen=True)
class ComparisonSeries:
    """On the first recording's times time_s (K,) s, each (K,) rad: a, its tracked edge's bend;
    b, the second's at the aligned times, and difference a − b (NaN without a second, or where
    it has no data); now, a_switched, b_switched: NaN except at the sample nearest the
    player's time and each one's trigger switch, where they are the bend there (0 where the
    bend is NaN)."""

    time_s: np.ndarray
    a: np.ndarray
    b: np.ndarray
    difference: np.ndarray
    now: np.ndarray
    a_switched: np.ndarray
    b_switched: np.ndarray

    def columns(self) -> tuple[np.ndarray, ...]:
        """(time, A, B, A − B, now, A switched, B switched): a chart's data, in that order."""
        return (self.time_s, self.a, self.b, self.difference, self.now, self.a_switched, self.b_switched)


def comparison_series(a: Recording, b: Recording | None, alignment: Alignment | None, t: float,
                      points: int = PLOT_POINTS) -> ComparisonSeries | None:
    """A's tracked edge (Recording.edge) against B's same edge under alignment at the player's
    time t (s of A's time); None when A has no bend samples (nothing to draw)."""
    edge = a.edge
    t_a = a.traces.time_s
    y_a = a.traces.bend(edge)
    y_b = np.full(len(t_a), np.nan)
    diff = np.full(len(t_a), np.nan)
    b_switch = np.full(len(t_a), np.nan)
    if b is not None and alignment is not None:
        c = compare(t_a, y_a, b.traces.time_s, b.traces.bend(edge), alignment, a.trigger_s, b.trigger_s)
        y_b, diff = c.b, c.difference
        if b.trigger_s is not None:
            b_switch = mark(t_a, y_b, alignment.a_time(b.trigger_s))
    now = mark(t_a, y_a, t)
    a_switch = mark(t_a, y_a, a.trigger_s)
    if not len(t_a):
        return None
    keep = decimate(len(t_a), len(t_a) // max(1, points), [np.isfinite(x) for x in (now, a_switch, b_switch)])
    return ComparisonSeries(*(x[keep] for x in (t_a, y_a, y_b, diff, now, a_switch, b_switch)))


@dataclass(frozen=True)
class JointSeries:
    """The first recording's joints, thinned: time_s (K,) s; names (J,); position (K, J) rad
    (m for a wrist's carriage), NaN where a message had no value."""

    time_s: np.ndarray
    names: tuple[str, ...]
    position: np.ndarray

    def columns(self) -> tuple[np.ndarray, ...]:
        """(time, first joint, second joint, …): a chart's data, in that order."""
        return (self.time_s, *(self.position[:, i] for i in range(len(self.names))))


def joint_series(rec: Recording, points: int = PLOT_POINTS, max_joints: int | None = None) -> JointSeries | None:
    """rec's joints (the first max_joints of them) on about `points` samples; None without any."""
    j = rec.joints
    if not len(j.time_s) or not j.names:
        return None
    k = decimate(len(j.time_s), len(j.time_s) // max(1, points))
    names = j.names[:max_joints] if max_joints is not None else j.names
    return JointSeries(j.time_s[k], names, j.position[k][:, :len(names)])
