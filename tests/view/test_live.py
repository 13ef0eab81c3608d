"""Playback speed is kept: slow motion slows the simulation, pause and step hold it exactly."""

from __future__ import annotations

import pytest

from paperviz.errors import InvalidParameter
from paperviz.sim.config import TrialConfig
from paperviz.view.live import MAX_LAG_S, LiveRun, PlaybackClock


class FakeClock:
    """Wall time the test moves; each reading may cost `per_call_s` (a slow machine)."""

    def __init__(self, per_call_s: float = 0.0) -> None:
        self.now = 100.0
        self.per_call_s = per_call_s

    def __call__(self) -> float:
        self.now += self.per_call_s
        return self.now


def test_the_clock_runs_at_its_speed_and_keeps_time_across_pause_and_speed_changes():
    wall = FakeClock()
    c = PlaybackClock(0.5, wall)
    wall.now += 2.0
    assert c.target_s() == pytest.approx(1.0)
    c.pause()
    wall.now += 5.0
    assert c.target_s() == pytest.approx(1.0) and c.paused
    c.step(0.002)
    assert c.target_s() == pytest.approx(1.002)
    c.resume()
    wall.now += 1.0
    assert c.target_s() == pytest.approx(1.502)
    c.set_speed(0.05)
    wall.now += 1.0
    assert c.target_s() == pytest.approx(1.552)
    with pytest.raises(InvalidParameter, match="speed"):
        c.set_speed(0.0)


def test_a_live_run_at_half_speed_simulates_half_the_wall_time():
    wall = FakeClock()
    run = LiveRun(TrialConfig("one-handed", "open-loop", "paper-sim"), speed=0.5, clock=wall)
    shown = []
    for _ in range(60):  # two seconds of wall time in 1/30 s ticks
        wall.now += 1 / 30
        d = run.advance(budget_s=10.0)
        if d is not None:
            shown.append(d)
    assert run.sim_s == pytest.approx(1.0, abs=0.003)
    assert 55 <= len(shown) <= 61  # a redraw every tick
    assert sum(len(d.samples) for d in shown) == round(run.sim_s / 0.002)


def test_pause_holds_the_trial_and_a_step_is_one_camera_frame():
    wall = FakeClock()
    run = LiveRun(TrialConfig("one-handed", "open-loop", "paper-sim"), speed=1.0, clock=wall)
    wall.now += 0.1
    run.advance(budget_s=10.0)
    run.pause()
    at = run.sim_s
    paused_frame = run.advance()
    assert paused_frame is None or paused_frame.time_s == pytest.approx(at)
    wall.now += 3.0
    assert run.advance() is None and run.sim_s == pytest.approx(at)
    run.step_frame()
    d = run.advance()
    assert d is not None and run.sim_s == pytest.approx(at + 0.002) and len(d.samples) == 1
    run.resume()
    wall.now += 0.5
    run.advance(budget_s=10.0)
    assert run.sim_s == pytest.approx(at + 0.502, abs=0.003)


def test_a_run_plays_to_its_result():
    wall = FakeClock()
    run = LiveRun(TrialConfig("one-handed", "open-loop", "paper-sim"), speed=1.0, clock=wall)
    wall.now += 10.0
    run.advance(budget_s=10.0)
    assert run.done and run.result is not None and run.result.sim_s > 2.0
    last = run.advance()
    assert last is None or last.time_s == pytest.approx(run.result.sim_s)


def test_a_machine_too_slow_for_the_speed_is_waited_for_not_skipped():
    wall = FakeClock(per_call_s=0.004)  # every camera frame (2 ms of sim) costs over 4 ms of wall
    run = LiveRun(TrialConfig("one-handed", "open-loop", "paper-sim"), speed=1.0, clock=wall)
    times = []
    for _ in range(60):
        wall.now += 1 / 30
        d = run.advance(budget_s=1 / 30)
        if d is not None:
            times.extend(d.samples.time_s)
        assert run.clock.target_s() - run.sim_s <= MAX_LAG_S + 0.06  # never far ahead of the simulation
    assert 0.2 < run.sim_s < 1.0  # slower than real time, but going
    assert times == sorted(times) and all(abs(b - a - 0.002) < 1e-6 for a, b in zip(times, times[1:]))
