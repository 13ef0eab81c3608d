"""The replay page's two charts: the tracked edge's bend of A, of B (aligned) and A − B with
marks at the player's time and at each trigger switch, and A's joints. The series are
computed in paperviz.replay.series; here they are only drawn (uPlot)."""

from __future__ import annotations

import viser

from paperviz.replay.align import Alignment
from paperviz.replay.recording import Recording
from paperviz.replay.series import PLOT_POINTS, comparison_series, joint_series
from paperviz.view.plots import BEND_RANGE_RAD
from webapp.ui.page import empty_series

BEND_SERIES = (
    {"label": "t (s, A's time)"},
    {"label": "A", "stroke": "#1f77b4", "width": 2},
    {"label": "B", "stroke": "#d62728", "width": 2},
    {"label": "A − B", "stroke": "#555555", "width": 1, "dash": [4, 3]},
    {"label": "now", "stroke": "#111111", "width": 0, "points": {"show": True, "size": 9, "fill": "#f5a623"}},
    {"label": "A switched", "stroke": "#1f77b4", "width": 0, "points": {"show": True, "size": 12, "fill": "#1f77b4"}},
    {"label": "B switched", "stroke": "#d62728", "width": 0, "points": {"show": True, "size": 12, "fill": "#d62728"}},
)
BEND_SCALES = {"x": {"time": False}, "y": {"range": list(BEND_RANGE_RAD), "auto": False}}
JOINT_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f")


class ComparisonPlots:
    """The two charts, added where the page's side panel is open."""

    def __init__(self, gui: viser.GuiApi) -> None:
        self.bend_plot = gui.add_uplot(data=empty_series(len(BEND_SERIES)), series=BEND_SERIES, scales=BEND_SCALES,
                                       title="Tracked edge's bend (rad): A, B (aligned) and A − B", aspect=1.5)
        self.joint_plot = gui.add_uplot(data=empty_series(2), series=({"label": "t (s)"}, {"label": "—"}),
                                        scales={"x": {"time": False}}, title="A's joints", aspect=2.0)

    def draw(self, a: Recording, b: Recording | None, alignment: Alignment | None, t: float) -> None:
        """Both charts at the player's time t (s of A's time)."""
        bends = comparison_series(a, b, alignment, t, PLOT_POINTS)
        if bends is not None:
            self.bend_plot.data = bends.columns()
        joints = joint_series(a, PLOT_POINTS, max_joints=len(JOINT_COLORS))
        if joints is not None:
            series = ({"label": "t (s)"}, *({"label": n, "stroke": c, "width": 1.5}
                                            for n, c in zip(joints.names, JOINT_COLORS)))
            if tuple(self.joint_plot.series) != series:
                self.joint_plot.series = series
            self.joint_plot.data = joints.columns()
