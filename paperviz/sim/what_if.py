"""What-if presets: one change each to a nominal trial, each showing a failure the seed
paper describes (a crease, gravity winning, a switch at the wrong moment, a lost marker).

Each preset is data: the trial's parameters and how its program differs from the
operation's. `what_if(name)` looks one up; `WhatIf.trial_config()` and `WhatIf.program(spec)`
give what a Trial needs.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

from paperviz.control import operations
from paperviz.control.program import Exit, Phase, Program
from paperviz.errors import InvalidParameter
from paperviz.paper.spec import PaperSpec
from paperviz.sim.config import TrialConfig


def _direct(spec: PaperSpec) -> Program:
    """From the sagging D straight to A's pose in one quick move (0.1 s), skipping B and C."""
    k = spec.size_x_m / operations.REFERENCE_WIDTH_M
    return Program("skip-the-flat-stage", (
        Phase("grasp", {}, Exit.after(0.5), setup=True),
        Phase("to-A", {"tilt_rad": 0.5, "inward_m": 0.04 * k}, Exit.after(0.1), ramp_s=0.1),
        Phase("hold", {}, Exit.after(0.6)),
    ), initial={"inward_m": 0.0, "tilt_rad": 0.0, "lift_m": 0.0})


def _changed(program: Program, name: str, phase: str, **changes) -> Program:
    """The program with one phase changed (its ramp_s, or its exit's fields)."""
    ph = program.phase(phase)
    ramp = changes.pop("ramp_s", ph.ramp_s)
    changed = replace(ph, ramp_s=ramp, exit=replace(ph.exit, **changes) if changes else ph.exit)
    return replace(program.with_phases(changed), name=name)


def _slow_swing(spec: PaperSpec) -> Program:
    # The same swing-down spread over 0.7 s instead of 0.22 s: a third of the speed.
    return _changed(operations.one_handed(spec), "slow-swing", "swing-down", ramp_s=0.7)


LATE_BY_S = 0.004


def _late_switch(spec: PaperSpec) -> Program:
    # The pull's fixed switch 4 ms after the tuned time: on A4 in open loop +3 ms still gives A.
    program = operations.two_handed(spec)
    tuned = program.phase("pull").exit.fallback_s
    return _changed(program, "late-switch", "pull", fallback_s=tuned + LATE_BY_S)


def _as_it_is(spec: PaperSpec) -> Program:
    return operations.one_handed(spec)


@dataclass(frozen=True)
class WhatIf:
    """name: the preset's key; title: a button's text; explains: what happens and why, in a
    sentence; failure: how the trial fails; config: TrialConfig fields; program: the
    program for the trial's sheet."""

    name: str
    title: str
    explains: str
    failure: str
    config: dict = field(default_factory=dict)
    program: Callable[[PaperSpec], Program] = operations.two_handed

    def trial_config(self, **overrides) -> TrialConfig:
        return TrialConfig(**{**self.config, **overrides})


WHAT_IFS: tuple[WhatIf, ...] = (
    WhatIf("skip-flat", "Skip the flat stage",
           "Two hands move from the sagging D straight to A in 0.1 s, never passing B and C: the "
           "sheet folds sharply on one line and creases.",
           "crease", {"scenario": "two-handed", "trigger": "open-loop", "paper": "A4"}, _direct),
    WhatIf("slow-swing", "Swing too slowly",
           "One hand swings down at a third of the speed: inertia never bends the free end past "
           "flat, the camera never sees β straighten, gravity wins and the sheet stays in D.",
           "wrong-final-shape", {"scenario": "one-handed", "trigger": "vision", "paper": "A4"}, _slow_swing),
    WhatIf("late-switch", "Switch too late",
           "Two hands pull for 4 ms longer than the tuned 0.246 s before re-curving: the window "
           "is a few ms wide, the sheet is overstretched near the pads and creases.",
           "crease", {"scenario": "two-handed", "trigger": "open-loop", "paper": "A4"}, _late_switch),
    WhatIf("lost-marker", "Lose a marker",
           "A finger hides one printed dot during the swing: the camera cannot see β go straight, "
           "the arm swings on to the end of its swing before the hand gives up waiting and "
           "pushes, far too late: the sheet creases.",
           "marker-lost", {"scenario": "one-handed", "trigger": "vision", "paper": "A4", "occlusion": (1.25, 0.8)},
           _as_it_is),
)


def what_if(name: str) -> WhatIf:
    for w in WHAT_IFS:
        if w.name == name:
            return w
    raise InvalidParameter("what_if", name, "one of " + ", ".join(w.name for w in WHAT_IFS))
