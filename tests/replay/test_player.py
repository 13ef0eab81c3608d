"""The player's one clock: play at a speed, pause, step, scrub, loop a range."""

from __future__ import annotations

import pytest

from paperviz.errors import InvalidParameter
from paperviz.replay.player import Player, Span


class Wall:
    def __init__(self) -> None:
        self.now = 10.0

    def __call__(self) -> float:
        return self.now


def test_play_runs_at_the_speed_and_stops_at_the_end():
    wall = Wall()
    p = Player(Span(0.002, 2.6), clock=wall)
    assert p.time_s() == pytest.approx(0.002) and not p.playing
    p.set_speed(0.25)
    p.play()
    wall.now += 2.0
    assert p.time_s() == pytest.approx(0.502)
    p.set_speed(4.0)
    wall.now += 10.0
    assert p.time_s() == pytest.approx(2.6) and not p.playing  # stopped at the end
    p.play()  # from the start again
    wall.now += 0.1
    assert p.time_s() == pytest.approx(0.402)
    with pytest.raises(InvalidParameter, match="speed"):
        p.set_speed(5.0)


def test_pause_step_and_scrub():
    wall = Wall()
    p = Player(Span(0.0, 2.6), frame_s=0.002, clock=wall)
    p.seek(1.39)
    wall.now += 5.0
    assert p.time_s() == pytest.approx(1.39)  # paused: scrubbing does not start it
    assert p.step(1) == pytest.approx(1.392) and p.step(-3) == pytest.approx(1.386)
    p.play()
    wall.now += 0.5
    p.seek(0.2)  # scrubbing while playing goes on from there
    wall.now += 0.5
    assert p.time_s() == pytest.approx(0.7) and p.playing
    assert p.seek(-4) == 0.0 and p.seek(99) == 2.6


def test_a_loop_range_plays_over_and_over():
    wall = Wall()
    p = Player(Span(0.0, 2.6), clock=wall)
    p.set_loop(Span(1.3, 1.5))
    p.seek(1.3)
    p.play()
    wall.now += 0.25
    assert p.time_s() == pytest.approx(1.35)  # 1.55 wrapped to 1.35
    assert p.playing
    p.set_loop(Span(2.5, 9.0))
    assert p.loop.end_s == 2.6  # clipped to what there is
