"""The replay page's plots as data: A's bend against B's on A's clock, marked at the player's
time and at both triggers, thinned for a chart without losing a mark; and A's joints."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from paperviz.replay.align import align
from paperviz.replay.recording import Recording
from paperviz.replay.series import comparison_series, joint_series

SESSIONS = Path(__file__).resolve().parents[2] / "sessions"


@pytest.fixture(scope="module")
def a4():
    return Recording(SESSIONS / "one-handed-A4-vision.mcap")


@pytest.fixture(scope="module")
def a5():
    return Recording(SESSIONS / "one-handed-A5-vision.mcap")


def test_a_alone_is_its_bend_marked_now_and_at_its_trigger(a4):
    s = comparison_series(a4, None, None, 1.0, points=400)
    assert len(s.time_s) <= 1279 and len(s.time_s) >= 400 and np.all(np.diff(s.time_s) > 0)
    assert np.isnan(s.b).all() and np.isnan(s.difference).all() and np.isnan(s.b_switched).all()
    now = np.flatnonzero(np.isfinite(s.now))
    assert len(now) == 1 and s.time_s[now[0]] == pytest.approx(1.0, abs=0.002)
    switched = np.flatnonzero(np.isfinite(s.a_switched))
    assert len(switched) == 1 and s.time_s[switched[0]] == pytest.approx(a4.trigger_s, abs=0.002)
    assert s.a_switched[switched[0]] == s.a[switched[0]] or not np.isfinite(s.a[switched[0]])
    assert len(s.columns()) == 7 and s.columns()[0] is s.time_s


def test_b_on_as_clock_its_difference_and_its_trigger_where_the_alignment_puts_it(a4, a5):
    alignment = align(a4.marks, a5.marks, "trigger")
    s = comparison_series(a4, a5, alignment, 1.2, points=400)
    both = np.isfinite(s.a) & np.isfinite(s.b)
    assert both.sum() > 100
    assert np.allclose(s.difference[both], (s.a - s.b)[both])
    b_at = np.flatnonzero(np.isfinite(s.b_switched))
    # aligned at the trigger: B's switch is drawn at A's
    assert len(b_at) == 1 and s.time_s[b_at[0]] == pytest.approx(a4.trigger_s, abs=0.004)


def test_thinning_keeps_every_mark(a4):
    s = comparison_series(a4, None, None, 0.7771, points=10)
    assert len(s.time_s) < 20
    assert np.isfinite(s.now).sum() == 1 and np.isfinite(s.a_switched).sum() == 1
    assert s.time_s[-1] == a4.traces.time_s[-1]


def test_the_joints_are_thinned_and_capped(a4):
    j = joint_series(a4, points=100, max_joints=3)
    assert len(j.names) == 3 and j.position.shape == (len(j.time_s), 3) and len(j.time_s) <= 201
    assert j.names == a4.joints.names[:3] and len(j.columns()) == 4
