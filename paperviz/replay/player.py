"""The player's clock: one time for one or two recordings, played, paused, stepped, scrubbed,
looped over a range, at 0.05–4×.

The player's time is the first recording's (trial) time; the second follows it through an
Alignment (replay.align). Playing runs the time at speed × wall time (the same PlaybackClock
as the live demo); at the end it stops, or with a loop range it starts the range again.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

from paperviz.errors import InvalidParameter
from paperviz.view.live import PlaybackClock

MIN_SPEED, MAX_SPEED = 0.05, 4.0


@dataclass(frozen=True)
class Span:
    start_s: float
    end_s: float

    def __post_init__(self) -> None:
        if not self.end_s > self.start_s:
            raise InvalidParameter("range", (self.start_s, self.end_s), "an end after its start")


class Player:
    """span: the time range that can be shown (the first recording's); frame_s: one step."""

    def __init__(self, span: Span, frame_s: float = 0.002, clock: Callable[[], float] = time.monotonic) -> None:
        self.span = span
        self.frame_s = float(frame_s)
        self._clock = clock
        self._play = PlaybackClock(1.0, clock)
        self._play.pause(span.start_s)
        self.loop: Span | None = None

    @property
    def speed(self) -> float:
        return self._play.speed

    @property
    def playing(self) -> bool:
        return not self._play.paused

    def set_speed(self, speed: float) -> None:
        if not MIN_SPEED <= speed <= MAX_SPEED:
            raise InvalidParameter("speed", speed, f"a playback speed from {MIN_SPEED} to {MAX_SPEED}")
        self._play.set_speed(speed)

    def set_loop(self, loop: Span | None) -> None:
        """Play loop over and over (None: play to the end and stop); clipped to the span."""
        if loop is not None:
            loop = Span(max(loop.start_s, self.span.start_s), min(loop.end_s, self.span.end_s))
        self.loop = loop

    def time_s(self) -> float:
        """The player's time now (s), kept within the span; the end of a loop wraps to its start."""
        t = self._play.target_s()
        lo, hi = (self.loop.start_s, self.loop.end_s) if self.loop is not None else (self.span.start_s, self.span.end_s)
        if self.playing and t > hi:
            if self.loop is not None:
                t = lo + (t - lo) % (hi - lo)
                self._play.hold_at(t)
            else:
                t = hi
                self._play.pause(hi)
        return min(max(t, self.span.start_s), self.span.end_s)

    def play(self) -> None:
        at_end = self.time_s() >= (self.loop.end_s if self.loop else self.span.end_s) - 1e-9
        if at_end:  # play again from the start (of the loop)
            self._play.hold_at(self.loop.start_s if self.loop else self.span.start_s)
        self._play.resume()

    def pause(self) -> None:
        self._play.pause(self.time_s())

    def seek(self, t: float) -> float:
        """Jump to t (clipped to the span); playing or paused as before. Returns the time."""
        t = min(max(float(t), self.span.start_s), self.span.end_s)
        self._play.hold_at(t)
        return t

    def step(self, frames: int = 1) -> float:
        """Pause and move by whole frames (negative: back)."""
        t = self.time_s()
        self.pause()
        return self.seek(t + frames * self.frame_s)
