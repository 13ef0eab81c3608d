"""The hand-and-grip stage: the PD-driven joints follow the program's command, the sheet's
held particles follow the pose the joints reached, and two hands' pads slip once the pull
passes their friction limit."""

from __future__ import annotations

import copy

import numpy as np

from paperviz.hand.drive import OneHandDrive, TwoHandDrive
from paperviz.hand.grip import OneHandFingers, SlipWatch, TwoHandPads
from paperviz.paper.pinned import GripControl, Keyframes, StepGrip
from paperviz.sim.frames import TrialEvent


class HandStage:
    """The hand (drive) holding the sheet by grip's particles, grip_offset_m off-centre along x.

    step(command, command_next, t0, t1) moves the joints from one command to the next over
    dt_s and returns the pose they reached and the solver's grip for the step (held_ids
    moving from the last reached pose's positions to this one's); check_slip(t) then, two
    hands (slip given), lets the right pad go once it slips, reporting a "slip" event.
    """

    def __init__(self, drive: OneHandDrive | TwoHandDrive, grip: TwoHandPads | OneHandFingers,
                 grip_offset_m: float, dt_s: float, slip: SlipWatch | None, events: list[TrialEvent]) -> None:
        self.drive, self.grip, self.dt_s = drive, grip, dt_s
        self.slip_watch = slip
        self._events = events
        self._offset = np.array([grip_offset_m, 0.0, 0.0])
        self.held_q = self.targets(drive.pose())  # (P, 3) where the held particles are now (m)
        # (P,) int32, checked once here: StepGrip does not re-check them 1000 times a second.
        self.held_ids = GripControl(grip.ids, Keyframes(np.zeros(1), self.held_q[None])).particle_ids
        self.keep: np.ndarray | None = None  # after a slip: which of the grip's particles are held

    @property
    def slipped(self) -> bool:
        return self.slip_watch is not None and self.slip_watch.slip is not None

    def targets(self, reached: dict) -> np.ndarray:
        """(P, 3) held-particle positions for the pose the hand's joints reached. A grip
        offset: the sheet sits off-centre in the hand, so the hand (and its pivot) are
        displaced along x relative to the sheet (and the camera, fixed to the world)."""
        return self.grip.held_positions(reached) + self._offset

    def step(self, command: dict, command_next: dict, t0: float, t1: float) -> tuple[dict, StepGrip]:
        reached = self.drive.step(command, command_next, self.dt_s)
        a, b = self.held_q, self.targets(reached)
        self.held_q = b
        keep = self.keep
        if keep is None:
            return reached, StepGrip(self.held_ids, t0, t1, a, b)
        return reached, StepGrip(self.held_ids, t0, t1, a[keep], b[keep])

    def check_slip(self, t: float) -> None:
        """After the step to t (s): does the pull at the held positions make a pad slip?"""
        if self.slip_watch is not None and (slip := self.slip_watch.check(t, self.held_q)) is not None:
            self.keep = self.slip_watch.held_mask()
            self.held_ids = self.grip.ids[self.keep]
            self._events.append(TrialEvent(t, "slip", slip.to_dict()))

    def fork(self) -> HandStage:
        """A copy that moves on by itself (its own drive, no slip checks, no events): the
        hand of a what-if run from here."""
        other = copy.copy(self)
        other.drive = copy.deepcopy(self.drive)
        other.slip_watch, other._events = None, []
        return other
