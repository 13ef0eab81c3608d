"""Two recordings on one clock: aligned at an event, compared on one time base."""

from __future__ import annotations

import numpy as np
import pytest

from paperviz.errors import InvalidParameter
from paperviz.replay.align import Mark, align, anchor_time, anchors
from paperviz.replay.compare import compare
from paperviz.studies.traces import resample

A = [Mark(0.5, "switch", "grasp ended", phase="grasp", reason="duration"),
     Mark(1.2, "shape", "shape C", shape="C"),
     Mark(1.39, "switch", "swing-down ended (trigger)", phase="swing-down", reason="trigger"),
     Mark(1.39, "trigger", "β straight")]
B = [Mark(0.5, "switch", "grasp ended", phase="grasp", reason="duration"),
     Mark(1.25, "shape", "shape C", shape="C"),
     Mark(1.42, "switch", "swing-down ended (open-loop)", phase="swing-down", reason="open-loop")]


def test_anchors_name_the_events_a_recording_has():
    assert anchors(A) == ["start", "trigger", "switch:grasp", "shape:C", "switch:swing-down"]
    assert anchor_time(A, "trigger") == 1.39 and anchor_time(B, "trigger") == 1.42  # its fixed time counts
    assert anchor_time(A, "shape:C") == 1.2 and anchor_time(A, "shape:E") is None
    assert anchor_time(A, "start", start_s=0.002) == 0.002
    with pytest.raises(InvalidParameter, match="align"):
        anchor_time(A, "sideways")


def test_aligned_at_the_trigger_both_show_their_trigger_at_once_and_an_offset_slides_the_second():
    al = align(A, B, "trigger")
    assert al.b_time(1.39) == pytest.approx(1.42) and al.a_time(1.42) == pytest.approx(1.39)
    slid = align(A, B, "trigger", offset_s=0.005)
    assert slid.b_time(1.39) == pytest.approx(1.425)
    assert align(A, B, "start").shift_s == 0.0
    with pytest.raises(InvalidParameter, match="second recording has none"):
        align(A, [Mark(0.5, "switch", "x", phase="grasp", reason="duration")], "trigger")


def test_resampling_interpolates_only_across_small_gaps():
    t = np.array([0.0, 0.002, 0.004, 0.100, 0.102])
    y = np.array([0.0, 1.0, 2.0, 5.0, np.nan])
    got = resample(t, y, np.array([0.001, 0.004, 0.05, 0.101, 0.2, -1.0]))
    assert got[0] == pytest.approx(0.5) and got[1] == pytest.approx(2.0)
    assert np.isnan(got[2]) and np.isnan(got[3]) and np.isnan(got[4]) and np.isnan(got[5])


def test_two_copies_of_a_trace_shifted_in_time_compare_to_zero_once_aligned():
    t = np.arange(0.0, 2.6, 0.002)
    bend = np.tanh((t - 1.39) / 0.05)
    t_b = t + 0.03  # the same trial, 30 ms later
    b_marks = [Mark(1.42, "switch", "swing-down ended", phase="swing-down", reason="trigger")]
    c = compare(t, bend, t_b, bend, align(A, b_marks, "trigger"), trigger_a_s=1.39, trigger_b_s=1.42)
    both = np.isfinite(c.difference)
    assert both.sum() > 0.9 * len(t) and np.abs(c.difference[both]).max() < 1e-9
    assert c.trigger_gap_s == pytest.approx(0.0, abs=1e-9) and c.rms == pytest.approx(0.0, abs=1e-9)
    unaligned = compare(t, bend, t_b, bend, align(A, b_marks, "start"), 1.39, 1.42)
    assert unaligned.trigger_gap_s == pytest.approx(0.03) and unaligned.rms > 0.05  # 30 ms off: clearly apart
