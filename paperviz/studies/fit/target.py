"""What a fit matches (`Target`): a recording's bends on its frame times, its straight-edge
switches and the set-up every candidate shares, as plain data. Building one from a recording
file is paperviz.replay.fit_target's (it reads logs and converts bags); what here is the
fit's own: which bends count as measured, when each phase of the recorded trial began, and a
robot's switches found by running the trial's trigger over its camera's bends."""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Mapping

import numpy as np

from paperviz.control.operations import operation
from paperviz.control.program import Program, ProgramRunner
from paperviz.errors import PaperVizError
from paperviz.sim.config import TRIGGER_LEAD_S, TrialConfig
from paperviz.vision.trigger import StraightnessTrigger, TriggerSettings

BEND_VALID_RAD = 3.0  # a larger 3D bend is the camera's estimate running off (±15 rad edge-on): not measured
FOLLOW_S = 0.1  # traces are compared until this long after the last straight-edge switch


class FitError(PaperVizError):
    """A recording that cannot be fitted (no curvature, an unknown operation, no switch to
    replay), or a fit that could not be carried out."""

    def __init__(self, what: str, why: str) -> None:
        self.what = what
        self.why = why
        super().__init__(f"{what}: {why}")


@dataclass(frozen=True)
class Switch:
    """A straight-edge switch of the recording: the phase it ended, its edge and name (t, t1,
    t2), when the phase began and when the hand switched (s), and when the recording's vision
    trigger fired for it (None when its trigger did not decide it: open loop, a timeout)."""

    phase: str
    edge: str
    name: str
    start_s: float
    switch_s: float
    trigger_s: float | None


@dataclass(frozen=True)
class Target:
    """What a fit matches: the recording's traces on its frame times time_s (K,), bends
    edge → (K,) rad (NaN where not measured), quantity "seen" (the camera's 3D bend) or
    "true" (the simulator's, a recording without vision), its switches, and the set-up every
    candidate shares (base: the recording's TrialConfig, the fitted fields aside)."""

    path: Path
    label: str
    source: str
    base: TrialConfig
    quantity: str
    time_s: np.ndarray
    bends: dict[str, np.ndarray]
    switches: tuple[Switch, ...]
    end_s: float

    @property
    def edges(self) -> tuple[str, ...]:
        return tuple(self.bends)

    @property
    def until_s(self) -> float:
        """The end of the compared span: FOLLOW_S after the last straight-edge switch (the
        whole recording without one)."""
        return self.switches[-1].switch_s + FOLLOW_S if self.switches else self.end_s

    @cached_property
    def compared(self) -> dict[str, np.ndarray]:
        """edge → (K,) the bends the fit compares: measured (|bend| ≤ BEND_VALID_RAD) and
        within the compared span; NaN elsewhere."""
        inside = self.time_s <= self.until_s + 1e-9
        return {e: np.where(inside, measured(b), np.nan) for e, b in self.bends.items()}

    @cached_property
    def samples(self) -> int:
        """K: the compared samples over every edge."""
        return int(sum(np.isfinite(b).sum() for b in self.compared.values()))


def measured(bend: np.ndarray) -> np.ndarray:
    """bend (rad) with every value past ±BEND_VALID_RAD (or not finite) as NaN: not measured."""
    b = np.asarray(bend, dtype=np.float64)
    return np.where(np.abs(b) <= BEND_VALID_RAD, b, np.nan)


def trial_program(config: TrialConfig) -> Program:
    """The program a trial of config runs (its operation, timed as config says)."""
    return config.timed(operation(config.scenario, config.spec()))


def phase_start(program: Program, phase: str, forced: Mapping[str, float], dt: float, until_s: float) -> float | None:
    """When `phase` begins in a trial whose earlier straight phases end at forced (phase →
    elapsed s), stepping as a trial does: its clock adds dt per physics step (as the solver's
    does, rounding and all: a phase lasts to the first step past its length) and the program
    is updated at each; None if not by until_s."""
    runner = ProgramRunner(with_forced_switches(program, forced), "open-loop")
    if runner.phase is not None and runner.phase.name == phase:
        return 0.0
    t = 0.0
    while t <= until_s and not runner.done:
        t = t + dt
        if runner.update(t) is not None and runner.phase is not None and runner.phase.name == phase:
            return t
    return None


def with_forced_switches(program: Program, elapsed_s: Mapping[str, float]) -> Program:
    """program with each named straight phase ending after its elapsed time (s) in open loop
    (callers pass half a physics step less than they mean, so the step at that time switches
    whatever the rounding)."""
    changed = [replace(p, exit=replace(p.exit, fallback_s=max(0.0, elapsed_s[p.name])))
               for p in program.straight_phases if p.name in elapsed_s]
    return program.with_phases(*changed) if changed else program


def recorded_switches(base: TrialConfig, t: np.ndarray, bends: dict[str, np.ndarray], quantity: str,
                      logged: Mapping[str, tuple[float, str | None]] | None, what: str) -> tuple[Switch, ...]:
    """The recording's straight-edge switches, in program order: a simulated recording's from
    its events (logged: phase → (switch time s, reason)); a robot's (logged None) found by
    running the trial's trigger over its measured bends within each phase (its hand
    switched when its camera's trigger fired)."""
    program = trial_program(base)
    dt = base.spec().dt_s
    vision_decides = quantity == "seen" and base.trigger == "vision"
    settings = TriggerSettings(lead_s=TRIGGER_LEAD_S[base.scenario])
    out: list[Switch] = []
    forced: dict[str, float] = {}
    end = float(t[-1]) if len(t) else 0.0
    for p in program.straight_phases:
        start = phase_start(program, p.name, forced, dt, end)
        if start is None:
            break
        if logged is not None:
            mark = logged.get(p.name)
            if mark is None:  # the recording ended in this phase
                break
            switch_s, reason = mark
            trigger_s = switch_s if (vision_decides and reason == "trigger") else None
        else:
            bend = bends.get(p.exit.edge)
            last = start + p.exit.seconds
            fired = None if bend is None else first_firing(t, bend, start, last, settings)
            if fired is None and end < last:  # the recording ended in this phase
                break
            if fired is None:
                raise FitError(what, f"its camera's bends of the {p.exit.edge} edge never go straight in the "
                                     f"{p.name} phase ({start:.3f}–{last:.3f} s), so when its hand switched "
                                     f"({p.switch_name}) is not known")
            switch_s = trigger_s = fired
        out.append(Switch(p.name, p.exit.edge, p.switch_name or p.name, start, switch_s, trigger_s))
        forced[p.name] = switch_s - start - 0.5 * dt
    return tuple(out)


def first_firing(time_s: np.ndarray, bend: np.ndarray, start_s: float, end_s: float,
                 settings: TriggerSettings) -> float | None:
    """The first time in [start_s, end_s] the straightness trigger fires on this trace (run
    from the trace's first frame, NaN as an unmeasured frame), or None."""
    trig = StraightnessTrigger(settings)
    for t, b in zip(time_s, bend):
        t = float(t)
        if t > end_s + 1e-9:
            break
        ev = trig.update(t, float(b) if np.isfinite(b) else None)
        if ev is not None and t >= start_s - 1e-9:
            return t
    return None
