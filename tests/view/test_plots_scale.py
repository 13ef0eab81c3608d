"""The bend chart's y range follows the data with the straight band on it, and the legends say
the latest values instead of uPlot's "--"."""

from __future__ import annotations

import numpy as np
import pytest

from paperviz.view.display import PlotSamples
from paperviz.view.plots import MIN_HALF_RANGE_RAD, PlotHistory, bend_range_rad, reading


def samples(t, seen_beta, true_beta, shape) -> PlotSamples:
    n = len(t)
    return PlotSamples(np.asarray(t, float), np.full(n, np.nan), np.asarray(seen_beta, float), np.zeros(n),
                       np.asarray(true_beta, float), np.asarray(shape, float))


@pytest.mark.parametrize("low, high", [(-5.59, 14.97), (-2.45, 2.62), (-0.3, 1.2), (0.0, 0.001), (-40.0, -39.0)])
def test_the_range_holds_every_peak_the_band_and_zero_with_room_to_spare(low, high):
    lo, hi = bend_range_rad(np.array([[low, np.nan], [0.1, high]]), straight_bend_rad=0.02)
    span = hi - lo
    assert lo < low and hi > high  # the peaks are on the chart, not on its edge
    assert lo <= -MIN_HALF_RANGE_RAD and hi >= MIN_HALF_RANGE_RAD  # the band (±0.02) and zero with it
    assert min(low, -MIN_HALF_RANGE_RAD) - lo < 0.35 * span and hi - max(high, MIN_HALF_RANGE_RAD) < 0.35 * span


def test_the_range_is_round_and_moves_only_when_the_data_pass_it():
    assert bend_range_rad(np.array([-2.45, 2.62]), 0.02) == (-3.0, 3.0)  # the one-handed sheet's true bends
    assert bend_range_rad(np.array([-5.59, 14.97]), 0.02) == (-8.0, 16.0)  # with the camera's edge-on peak
    grown = {bend_range_rad(np.array([-1.0, peak]), 0.02) for peak in np.linspace(1.0, 1.05, 6)}
    assert grown == {(-1.2, 1.2)}  # a peak growing inside the range leaves it alone (no jitter at 5 Hz)
    assert bend_range_rad(np.array([-1.0, 1.25]), 0.02)[1] > 1.25  # and one passing it widens it


def test_no_data_still_gives_a_chart_round_zero():
    assert bend_range_rad(np.zeros(0)) == bend_range_rad(np.full(3, np.nan)) == (-0.6, 0.6)
    assert bend_range_rad(np.zeros(0), straight_bend_rad=2.0)[1] > 2.0  # a wide band stays on it


def test_a_history_scales_to_every_sample_even_those_the_chart_thins_away():
    h = PlotHistory(0.02, ("beta",))
    t = np.arange(1000) * 0.002
    true = np.sin(t)
    true[501] = 9.0  # one frame's spike, thinned away at 300 points
    h.add(samples(t, 0.5 * true, true, np.full(1000, 3.0)))
    drawn = h.bend_series(max_points=300)
    assert 9.0 not in drawn[4]
    lo, hi = h.bend_range_rad()
    assert hi > 9.0 and lo < -MIN_HALF_RANGE_RAD
    # everything the chart draws is inside its range, the straight band and the "not seen" marks too
    for column in drawn[1:]:
        finite = column[np.isfinite(column)]
        assert np.all((finite > lo) & (finite < hi))


def test_the_legends_read_the_latest_values_and_the_time_in_each_shape():
    h = PlotHistory(0.02, ("beta",))
    assert set(h.bend_readings()) == set(h.shape_readings()) == {"—"}  # before a run: no "--", no numbers
    t = np.arange(100) * 0.002
    shape = np.where(t < 0.1, 3.0, 4.0)  # D for 0.1 s, then E
    seen = np.full(100, -0.84)
    seen[90:95] = np.nan  # the camera lost the edge for 5 frames
    h.add(samples(t, seen, np.full(100, 0.2), shape),
          [{"kind": "trigger", "time_s": 0.15, "edge": "beta"},
           {"kind": "switch", "time_s": 0.16, "phase": "swing-down", "edge": "beta"}])
    (alpha_seen, beta_seen, alpha_true, beta_true, band_hi, band_lo, fired, switched, lost) = h.bend_readings()
    assert (alpha_seen, beta_seen, alpha_true, beta_true) == ("—", "−0.84", "0.00", "0.20")
    assert (band_hi, band_lo, fired, switched, lost) == ("+0.02", "−0.02", "×1", "×1", "0.01 s")
    assert h.shape_readings() == ("—", "—", "—", "0.10 s", "0.10 s")  # A B C D E


def test_a_reading_is_a_number_or_a_dash():
    assert reading(-0.8449) == "−0.84" and reading(1.0) == "1.00" and reading(np.nan) == "—"


def test_a_camera_bend_that_ran_off_is_not_seen_and_does_not_stretch_the_chart():
    """Seen edge-on the camera's 3D estimate runs off to ±15 rad: not a measurement (the fit's
    BEND_VALID_RAD), so the chart keeps the measured bends and the truth readable."""
    h = PlotHistory(0.02, ("beta",))
    t = np.arange(5) * 0.002
    h.add(samples(t, [1.0, 2.5, 14.9, -5.0, 0.4], [1.0, 2.0, 2.6, 0.5, 0.3], np.full(5, 3.0)))
    drawn = h.bend_series()
    assert np.isnan(drawn[2][2:4]).all() and drawn[2][1] == 2.5  # the run-off frames are gaps in the line
    assert np.isfinite(drawn[9][2:4]).all() and np.isnan(drawn[9][[0, 1, 4]]).all()  # ... marked "not seen"
    assert h.bend_range_rad() == (-1.0, 3.0)
