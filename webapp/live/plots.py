"""The live page's two charts, drawn from a run's PlotHistory: the edges' bends over time and
the shape over time.

Each legend says the run's latest readings ("β camera −0.84", "trigger fired ×1", "D 1.20 s";
webapp.ui.chart), the bend chart's y range follows the run's data with the straight band on it
and filled (PlotHistory.bend_range_rad), and the shape chart's axis names the letters.
"""

from __future__ import annotations

import viser

from paperviz.view.display import SHAPES
from paperviz.view.plots import SHAPE_ROWS, PlotHistory
from webapp.ui.chart import NOT_LIVE, Chart, named, scales, time_range

# Sized so both charts and their legends fit under the colour bar in a 720 px high window.
BEND_HEIGHT_PX = 185
SHAPE_HEIGHT_PX = 150
BAND_FILL = "rgba(120, 120, 120, 0.25)"
BEND_STYLES = (
    ("α camera", {"stroke": "#1f77b4", "width": 2}),
    ("β camera", {"stroke": "#d62728", "width": 2}),
    ("α true", {"stroke": "#1f77b4", "width": 1, "dash": [4, 4]}),
    ("β true", {"stroke": "#d62728", "width": 1, "dash": [4, 4]}),
    ("straight", {"stroke": "#888888", "width": 1, "dash": [2, 3]}),
    ("straight", {"stroke": "#888888", "width": 1, "dash": [2, 3]}),
    ("trigger fired", {"stroke": "#f5a623", "width": 0, "points": {"show": True, "size": 7, "fill": "#f5a623"}}),
    ("hand switched", {"stroke": "#111111", "width": 0,
                       "points": {"show": True, "size": 13, "fill": "#2ca02c", "width": 2}}),
    ("edge not seen", {"stroke": "#e41a1c", "width": 0, "points": {"show": True, "size": 4, "fill": "#e41a1c"}}),
)
BAND = ({"series": [5, 6], "fill": BAND_FILL},)  # the straight band, between its two edges
SHAPE_COLOURS = {"A": "#2ca02c", "B": "#9467bd", "C": "#7f7f7f", "D": "#ff7f0e", "E": "#8c564b"}
SHAPE_STYLES = tuple((k, {"stroke": SHAPE_COLOURS[k], "width": 0,
                          "points": {"show": True, "size": 5, "fill": SHAPE_COLOURS[k]}}) for k in SHAPES)
# The letters as the shape chart's y ticks, at their rows (uPlot takes static splits and values).
SHAPE_AXES = ({}, {"splits": sorted(SHAPE_ROWS.values()),
                   "values": sorted(SHAPE_ROWS, key=SHAPE_ROWS.__getitem__), "size": 30})
SHAPE_RANGE = (0.5, 5.5)  # the rows 1 (E) … 5 (A) with half a row to spare
PADDING = (10, 24, 0, 0)  # px (top, right, bottom, left): room for the top tick's label under the title
TIME = "t (s)"


class LivePlots:
    """The two charts, added where the page's side panel is open; draw(history) shows a run."""

    def __init__(self, gui: viser.GuiApi) -> None:
        empty = PlotHistory(0.0)
        bends, shapes = empty.bend_series(), empty.shape_series()
        self.bend = Chart(gui.add_uplot(
            data=bends, series=named(TIME, BEND_STYLES, empty.bend_readings()),
            scales=scales(time_range(bends[0]), empty.bend_range_rad()), bands=BAND, legend=NOT_LIVE,
            title="Edge bend (rad) over time (s)", height=BEND_HEIGHT_PX, padding=PADDING))
        self.shape = Chart(gui.add_uplot(
            data=shapes, series=named(TIME, SHAPE_STYLES, empty.shape_readings()),
            scales=scales(time_range(shapes[0]), SHAPE_RANGE), axes=SHAPE_AXES, legend=NOT_LIVE,
            title="Shape over time (s)", height=SHAPE_HEIGHT_PX, padding=PADDING))

    def draw(self, history: PlotHistory, max_points: int) -> None:
        """Both charts as history has them, thinned to about max_points samples."""
        bends, shapes = history.bend_series(max_points), history.shape_series(max_points)
        self.bend.show(named(TIME, BEND_STYLES, history.bend_readings()),
                       scales(time_range(bends[0]), history.bend_range_rad()), bends)
        self.shape.show(named(TIME, SHAPE_STYLES, history.shape_readings()),
                        scales(time_range(shapes[0]), SHAPE_RANGE), shapes)

    def clear(self) -> None:
        """Empty charts (no run)."""
        self.draw(PlotHistory(0.0), 1)
