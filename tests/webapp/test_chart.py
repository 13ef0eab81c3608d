"""A chart's names and ranges reach the browser only when they change (each change rebuilds
the chart there), always with the x range of the data it draws."""

from __future__ import annotations

import numpy as np

from webapp.ui.chart import Chart, named, scales, time_range


class Handle:
    """What Chart uses of a viser GuiUplotHandle, counting what is sent."""

    def __init__(self) -> None:
        self._series, self._scales, self.data, self.sent = (), {}, None, []

    @property
    def series(self):
        return self._series

    @series.setter
    def series(self, value):
        self._series = value
        self.sent.append("series")

    @property
    def scales(self):
        return self._scales

    @scales.setter
    def scales(self, value):
        self._scales = value
        self.sent.append("scales")


def test_names_and_ranges_are_sent_once_until_they_change():
    handle = Handle()
    chart = Chart(handle)
    styles = (("β camera", {"stroke": "#d62728"}),)
    t = np.array([0.0, 0.5, 1.0])
    chart.show(named("t (s)", styles, ("−0.84",)), scales(time_range(t), (-1.0, 1.0)), (t, t))
    chart.show(named("t (s)", styles, ("−0.84",)), scales(time_range(t), (-1.0, 1.0)), (t, t))
    assert handle.sent == ["series", "scales"]
    assert handle.series[1]["label"] == "β camera −0.84" and handle.series[1]["stroke"] == "#d62728"
    assert handle.scales["x"]["range"] == [0.0, 1.0] and handle.scales["y"]["range"] == [-1.0, 1.0]
    longer = np.array([0.0, 0.5, 1.0, 1.5])
    chart.show(named("t (s)", styles, ("0.10",)), scales(time_range(longer), (-1.0, 1.0)), (longer, longer))
    assert handle.sent == ["series", "scales"] * 2 and handle.scales["x"]["range"] == [0.0, 1.5]


def test_a_chart_without_samples_still_spans_a_second():
    assert time_range(np.zeros(1)) == (0.0, 1.0) and time_range(np.array([np.nan])) == (0.0, 1.0)
    assert time_range(np.array([2.0, np.nan, 3.5])) == (2.0, 3.5)
