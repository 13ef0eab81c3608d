"""A uPlot chart whose legend says its readings, for both pages' plots.

uPlot's own legend values follow the mouse and read "--" without it, so they are switched off
(NOT_LIVE) and each series' name carries its reading instead ("β camera −0.84"). A changed
name or range rebuilds the chart in the browser, so `Chart.show` sends them only when they
changed, and always with the x range: viser's client keeps a rebuilt chart's x range as a
fraction of the old one's, which drew a growing run only up to its first second.
"""

from __future__ import annotations

import numpy as np
import viser

NOT_LIVE = {"live": False}


def named(x_label: str, styles: tuple[tuple[str, dict], ...], readings: tuple[str, ...]) -> tuple[dict, ...]:
    """uPlot series: time (x_label) first, then each (name, style) named "name reading"."""
    return ({"label": x_label}, *({"label": f"{name} {value}", **style}
                                  for (name, style), value in zip(styles, readings, strict=True)))


def scales(x_range: tuple[float, float], y_range: tuple[float, float] | None = None) -> dict:
    """uPlot scales: x (s) fixed to x_range, y to y_range (uPlot's own fit without one)."""
    out: dict = {"x": {"time": False, "range": [float(x_range[0]), float(x_range[1])]}}
    if y_range is not None:
        out["y"] = {"range": [float(y_range[0]), float(y_range[1])], "auto": False}
    return out


def time_range(t: np.ndarray) -> tuple[float, float]:
    """The x range of samples at times t (K,) s: first to last (a second from the first when
    they are fewer than two)."""
    finite = t[np.isfinite(t)]
    if len(finite) < 2 or finite[-1] <= finite[0]:
        start = float(finite[0]) if len(finite) else 0.0
        return start, start + 1.0
    return float(finite[0]), float(finite[-1])


class Chart:
    """One chart's handle and what was last sent to it (see the module docstring)."""

    def __init__(self, handle: viser.GuiUplotHandle) -> None:
        self.handle = handle
        self._sent = (tuple(handle.series), dict(handle.scales or {}))

    def show(self, series: tuple[dict, ...], chart_scales: dict, data: tuple[np.ndarray, ...]) -> None:
        """Draw data with these series (names) and scales, sending those two only when changed."""
        if (series, chart_scales) != self._sent:
            self._sent = (series, chart_scales)
            self.handle.series = series
            self.handle.scales = chart_scales
        self.handle.data = data
