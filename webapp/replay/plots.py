"""The replay page's two charts: the tracked edge's bend of A, of B (aligned) and A − B with
marks at the player's time and at each trigger switch, and A's joints. The series are
computed in paperviz.replay.series; here they are only drawn (uPlot).

As on the live page, each legend says its readings (webapp.ui.chart), here at the player's
time ("A −0.42", "now 1.234 s", each joint's angle), and the bend chart's y range follows the
recordings' measured bends (paperviz.view.plots.bend_range_rad): a camera's bend past
±BEND_VALID_RAD (its estimate running off, edge-on) is a gap, a mark there sits at the edge."""

from __future__ import annotations

import numpy as np
import viser

from paperviz.replay.align import Alignment
from paperviz.replay.recording import Recording
from paperviz.replay.series import PLOT_POINTS, ComparisonSeries, comparison_series, joint_series
from paperviz.studies.fit.target import measured
from paperviz.view.plots import NO_READING, bend_range_rad, reading
from webapp.ui.chart import NOT_LIVE, Chart, named, scales, time_range
from webapp.ui.page import empty_series

BEND_STYLES = (
    ("A", {"stroke": "#1f77b4", "width": 2}),
    ("B", {"stroke": "#d62728", "width": 2}),
    ("A − B", {"stroke": "#555555", "width": 1, "dash": [4, 3]}),
    ("now", {"stroke": "#111111", "width": 0, "points": {"show": True, "size": 9, "fill": "#f5a623"}}),
    ("A switched", {"stroke": "#1f77b4", "width": 0, "points": {"show": True, "size": 12, "fill": "#1f77b4"}}),
    ("B switched", {"stroke": "#d62728", "width": 0, "points": {"show": True, "size": 12, "fill": "#d62728"}}),
)
BEND_TIME = "t (s, A's time)"
JOINT_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f")


def bend_readings(s: ComparisonSeries | None) -> tuple[str, ...]:
    """A, B and A − B at the player's time (s.now's sample; "—" where not measured), that time,
    and when each switched (A's time, s); "—" for what the chart does not have."""
    if s is None:
        return (NO_READING,) * len(BEND_STYLES)
    now = np.flatnonzero(np.isfinite(s.now))
    values = [reading(float(measured(y[now[:1]])[0])) if len(now) else NO_READING for y in (s.a, s.b, s.difference)]
    times = [f"{float(s.time_s[i[0]]):.3f} s" if len(i) else NO_READING
             for i in (np.flatnonzero(np.isfinite(m)) for m in (s.now, s.a_switched, s.b_switched))]
    return (*values, *times)


class ComparisonPlots:
    """The two charts, added where the page's side panel is open."""

    def __init__(self, gui: viser.GuiApi) -> None:
        empty = empty_series(len(BEND_STYLES) + 1)
        self.bend = Chart(gui.add_uplot(
            data=empty, series=named(BEND_TIME, BEND_STYLES, bend_readings(None)),
            scales=scales(time_range(empty[0]), bend_range_rad(np.zeros(0))), legend=NOT_LIVE,
            title="Tracked edge's bend (rad): A, B (aligned) and A − B", aspect=1.5))
        self.joints = Chart(gui.add_uplot(
            data=empty_series(2), series=({"label": "t (s)"}, {"label": NO_READING}),
            scales=scales(time_range(empty[0])), legend=NOT_LIVE, title="A's joints (rad; a carriage in m)",
            aspect=2.0))

    def draw(self, a: Recording, b: Recording | None, alignment: Alignment | None, t: float) -> None:
        """Both charts at the player's time t (s of A's time)."""
        bends = comparison_series(a, b, alignment, t, PLOT_POINTS)
        if bends is not None:
            a_m, b_m = measured(bends.a), measured(bends.b)
            both = np.where(np.isfinite(a_m) & np.isfinite(b_m), bends.difference, np.nan)
            lo, hi = bend_range_rad(np.stack([a_m, b_m, both]))
            marks = (np.clip(m, lo, hi) for m in (bends.now, bends.a_switched, bends.b_switched))
            self.bend.show(named(BEND_TIME, BEND_STYLES, bend_readings(bends)),
                           scales(time_range(bends.time_s), (lo, hi)), (bends.time_s, a_m, b_m, both, *marks))
        joints = joint_series(a, PLOT_POINTS, max_joints=len(JOINT_COLORS))
        if joints is not None:
            at = int(np.argmin(np.abs(joints.time_s - t)))
            styles = tuple((n, {"stroke": c, "width": 1.5}) for n, c in zip(joints.names, JOINT_COLORS))
            readings = tuple(reading(float(v)) for v in joints.position[at, :len(styles)])
            self.joints.show(named("t (s)", styles, readings), scales(time_range(joints.time_s)), joints.columns())
