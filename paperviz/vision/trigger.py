"""The straightness trigger: fire once when a clearly curved edge becomes straight.

Fed one ``bend`` per frame (``curvature.SplineFit.bend``, dimensionless), it arms when the
edge is clearly curved with a steady sign, fires when the edge then looks straight or its
bend changes sign between two frames, and stays disarmed until the edge is clearly curved
again (hysteresis between ``straight_bend`` and ``arm_bend``), so sensor noise around the
straight shape cannot fire it twice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from paperviz.errors import InvalidParameter


@dataclass(frozen=True)
class TriggerSettings:
    """Thresholds of the straightness trigger.

    Attributes
    ----------
    arm_bend : float
        |bend| at or above which the edge is clearly curved (arms the trigger).
    straight_bend : float
        |bend| below which the edge counts as straight; 0 <= straight_bend < arm_bend.
    debounce_frames : int
        Consecutive measured frames the clearly curved sign must persist before arming.
    refractory_s : float
        Seconds after a firing during which the trigger does not re-arm, so it cannot
        fire again within this time.
    lead_s : float
        Latency compensation: also fire when the bend, extrapolated linearly from the last
        two measured frames, would be straight within this many seconds (a hand that takes
        a few ms to respond is told that much early). 0 (default) fires on the frame only.
    """

    arm_bend: float = 0.12
    straight_bend: float = 0.02
    debounce_frames: int = 2
    refractory_s: float = 0.010
    lead_s: float = 0.0

    def __post_init__(self) -> None:
        if not (0.0 <= self.straight_bend < self.arm_bend and math.isfinite(self.arm_bend)):
            raise InvalidParameter(
                "straight_bend/arm_bend", (self.straight_bend, self.arm_bend), "0 <= straight_bend < arm_bend, finite"
            )
        if not (isinstance(self.debounce_frames, int) and self.debounce_frames >= 1):
            raise InvalidParameter("debounce_frames", self.debounce_frames, "an integer >= 1")
        if not (self.refractory_s >= 0.0 and math.isfinite(self.refractory_s)):
            raise InvalidParameter("refractory_s", self.refractory_s, "a finite duration >= 0 s")
        if not (0.0 <= self.lead_s <= 0.1 and math.isfinite(self.lead_s)):
            raise InvalidParameter("lead_s", self.lead_s, "a lead from 0 to 0.1 s")


@dataclass(frozen=True)
class TriggerEvent:
    """One firing.

    Attributes
    ----------
    time_s : float
        The frame time passed with the firing frame, seconds.
    frame : int
        0-based index of the firing frame among all ``update`` calls since the last reset
        (frames without a measurement count too).
    from_sign : int
        +1 or −1: the sign of the bend the edge was armed with.
    reason : "straight", "sign-change" or "lead"
        |bend| fell below ``straight_bend``, the bend jumped across zero between two
        measured frames without a straight frame in between, or (with ``lead_s``) the
        bend's trend reaches straight within the lead.
    bend : float
        The bend of the firing frame.
    """

    time_s: float
    frame: int
    from_sign: int
    reason: Literal["straight", "sign-change", "lead"]
    bend: float


class StraightnessTrigger:
    """Detect the instant a clearly curved edge looks straight (shape C).

    Parameters
    ----------
    settings : TriggerSettings
    """

    def __init__(self, settings: TriggerSettings = TriggerSettings()) -> None:
        self._settings = settings
        self.reset()

    @property
    def settings(self) -> TriggerSettings:
        return self._settings

    @property
    def armed_sign(self) -> int:
        """+1 or −1: the sign of the clearly curved edge the trigger is armed with; 0 when disarmed."""
        return self._armed

    def reset(self) -> None:
        """Forget everything: disarmed, frame count 0, no refractory period (e.g. after a seek)."""
        self._armed = 0
        self._candidate = 0
        self._candidate_frames = 0
        self._frame = -1
        self._last_time = -math.inf
        self._quiet_until = -math.inf
        self._previous: tuple[float, float] | None = None  # (time, bend) of the last measured frame

    def update(self, time_s: float, bend: float | None) -> TriggerEvent | None:
        """Feed one frame; return the event if the trigger fires on it.

        Parameters
        ----------
        time_s : float
            Frame time in seconds; must not decrease between calls (``reset`` on a seek).
        bend : float or None
            The frame's bend; None or NaN when it was not measured (markers not all
            found): the frame is skipped, neither firing nor disarming nor breaking
            the debounce count.

        Returns
        -------
        TriggerEvent or None

        Raises
        ------
        InvalidParameter
            ``time_s`` is not finite or is earlier than the previous frame's.
        """
        if not math.isfinite(time_s) or time_s < self._last_time:
            raise InvalidParameter("time_s", time_s, f"finite and >= the previous frame time {self._last_time} s")
        self._last_time = time_s
        self._frame += 1
        if bend is None or not math.isfinite(bend):
            return None
        s = self._settings
        if self._armed:
            if abs(bend) < s.straight_bend:
                return self._fire(time_s, bend, "straight")
            if bend * self._armed < 0.0:
                return self._fire(time_s, bend, "sign-change")
            if s.lead_s > 0.0 and self._previous is not None:
                t_prev, b_prev = self._previous
                rate = (abs(b_prev) - abs(bend)) / max(time_s - t_prev, 1e-9)  # |bend| falling per s
                self._previous = (time_s, bend)
                if rate > 0.0 and abs(bend) - rate * s.lead_s < s.straight_bend:
                    return self._fire(time_s, bend, "lead")
            self._previous = (time_s, bend)
            return None
        self._previous = (time_s, bend)
        if time_s < self._quiet_until or abs(bend) < s.arm_bend:
            self._candidate_frames = 0
            return None
        sign = 1 if bend > 0.0 else -1
        if sign == self._candidate:
            self._candidate_frames += 1
        else:
            self._candidate, self._candidate_frames = sign, 1
        if self._candidate_frames >= s.debounce_frames:
            self._armed = sign
        return None

    def _fire(self, time_s: float, bend: float, reason: Literal["straight", "sign-change", "lead"]) -> TriggerEvent:
        event = TriggerEvent(time_s=time_s, frame=self._frame, from_sign=self._armed, reason=reason, bend=bend)
        self._armed = 0
        self._candidate = 0
        self._candidate_frames = 0
        self._quiet_until = time_s + self._settings.refractory_s
        return event
