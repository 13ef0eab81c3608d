"""A trial played for a watching person: at a playback speed, paused, stepped, redrawn.

`PlaybackClock` turns wall time into the sim time a trial may have reached: speed × the
wall time spent playing, so slow motion (0.05–1×) runs the simulation slower than real
time and never changes its time step. Paused, it stands still; a step lets one camera frame
through. If the simulation cannot keep up, the clock waits for it rather than racing ahead
(a late machine shows the trial slower, never skips it).

`LiveRun` plays one Trial by that clock: `advance()` steps the trial up to the clock's
time, feeds every frame to `DisplayFrames` and hands back a display frame when a redraw is
due (display_hz), with the camera image at image_hz. When the trial ends, `result` holds it.
"""

from __future__ import annotations

import time
from typing import Callable

from paperviz.errors import InvalidParameter
from paperviz.sim.config import TrialConfig
from paperviz.sim.result import TrialResult
from paperviz.sim.run import make_trial
from paperviz.sim.trial import Trial
from paperviz.view.display import DisplayFrame, DisplayFrames

MIN_SPEED, MAX_SPEED = 0.01, 10.0
MAX_LAG_S = 0.1  # the clock waits for a simulation more than this far behind (wall s)


class PlaybackClock:
    """Sim time allowed at wall time: speed × playing wall time (see the module docstring).

    clock: a function giving monotonic wall seconds (time.monotonic; tests give their own).
    """

    def __init__(self, speed: float = 1.0, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._speed = self._check(speed)
        self._base_sim = 0.0
        self._base_wall = clock()
        self._paused = False

    @staticmethod
    def _check(speed: float) -> float:
        if not MIN_SPEED <= speed <= MAX_SPEED:
            raise InvalidParameter("speed", speed, f"a playback speed from {MIN_SPEED} to {MAX_SPEED}")
        return float(speed)

    @property
    def speed(self) -> float:
        return self._speed

    @property
    def paused(self) -> bool:
        return self._paused

    def target_s(self) -> float:
        """The sim time (s) a trial may have reached now."""
        if self._paused:
            return self._base_sim
        return self._base_sim + self._speed * (self._clock() - self._base_wall)

    def _rebase(self, sim_s: float) -> None:
        self._base_sim = sim_s
        self._base_wall = self._clock()

    def set_speed(self, speed: float) -> None:
        speed = self._check(speed)
        self._rebase(self.target_s())
        self._speed = speed

    def pause(self, at_s: float | None = None) -> None:
        """Stand still at at_s (default: where the clock is; a player gives where its trial is)."""
        if not self._paused:
            self._rebase(self.target_s() if at_s is None else at_s)
            self._paused = True

    def resume(self) -> None:
        if self._paused:
            self._rebase(self._base_sim)
            self._paused = False

    def step(self, frame_s: float) -> None:
        """Paused: let frame_s more sim time through (one camera frame)."""
        self.pause()
        self._base_sim += frame_s

    def hold_at(self, sim_s: float) -> None:
        """Go on from sim_s (the simulation is far behind, or a player jumped there), paused
        or playing as before."""
        self._rebase(sim_s)


class LiveRun:
    """One trial for a live page (see the module docstring). trial: a Trial of its own, or a
    TrialConfig to build one."""

    def __init__(self, trial: Trial | TrialConfig, speed: float = 1.0, *, display_hz: float = 40.0,
                 image_hz: float = 20.0, clock: Callable[[], float] = time.monotonic) -> None:
        self.trial = trial if isinstance(trial, Trial) else make_trial(trial)
        self.config = self.trial.config
        self.display = DisplayFrames(self.trial.setup)
        self.clock = PlaybackClock(speed, clock)
        self._wall = clock
        self._frames = self.trial.frames()
        self._sim_s = 0.0
        self._display_every = 1.0 / display_hz
        self._image_every = 1.0 / image_hz
        self._next_display = clock()
        self._next_image = clock()
        self.frame_s = 1.0 / self.config.fps
        self.done = False
        self._flush = False  # the end, or a step: send a frame even if no redraw is due
        self._dirty = False  # frames added since the last display frame

    @property
    def sim_s(self) -> float:
        return self._sim_s

    @property
    def result(self) -> TrialResult | None:
        return self.trial.result if self.done else None

    def pause(self) -> None:
        """Stand still; the page is sent where the trial stopped."""
        self.clock.pause(self._sim_s)
        self._flush = self._dirty

    def resume(self) -> None:
        self.clock.resume()

    def step_frame(self) -> None:
        self.clock.pause(self._sim_s)
        self.clock.step(self.frame_s)
        self._flush = True

    def set_speed(self, speed: float) -> None:
        self.clock.set_speed(speed)

    def advance(self, budget_s: float = 0.05) -> DisplayFrame | None:
        """Step the trial toward the clock's time for at most budget_s of wall time; a display
        frame when a redraw is due (or the trial ended), else None."""
        start = self._wall()
        target = self.clock.target_s()
        while not self.done and self._sim_s + 1e-9 < target:
            try:
                frame = next(self._frames)
            except StopIteration:
                self.done = True
                self._flush = True
                break
            self.display.add(frame)
            self._sim_s = frame.time_s
            self._dirty = True
            if self._wall() - start > budget_s:
                break
        now = self._wall()
        behind_s = (target - self._sim_s) / self.clock.speed
        if not self.done and not self.clock.paused and behind_s > MAX_LAG_S:
            self.clock.hold_at(self._sim_s)
        if not self.display.has_frame or not (self._flush or (self._dirty and now >= self._next_display)):
            return None
        self._flush = self._dirty = False
        self._next_display = _next_tick(self._next_display, self._display_every, now)
        image = now >= self._next_image or self.done or self.clock.paused
        if image:
            self._next_image = _next_tick(self._next_image, self._image_every, now)
        return self.display.emit(with_image=image)

    def close(self) -> None:
        """Stop the trial where it is (its generator is closed; no result)."""
        self._frames.close()


def _next_tick(due: float, period: float, now: float) -> float:
    """The next redraw after one due at `due`: a period later, so a late one is made up by
    the next; after a long stall (more than a period late), a period from now."""
    nxt = due + period
    return nxt if nxt > now - period else now + period
