"""Phase programs as data: each phase has targets and an exit condition.

A program is what the seed paper's experiment section lists as its procedure, e.g. for two
hands: initial grasp, align convex up, push until t1 (long edge straight), hold, align
convex down, pull until t2 (short edge straight), hold, push. Targets are named actuator
set-points (a rig turns them into joint targets); how a phase ends is an `Exit`:

- `Exit.after(s)`: a duration;
- `Exit.at(s)`: a fixed time since the trial started;
- `Exit.on_straight(edge, timeout_s)`: the moment the trigger says `edge` went straight.
  In open-loop mode the same phase ends at the fixed time tuned for the nominal trial
  (`fallback_s`); past `timeout_s` the program gives up on the trigger and moves on, and
  says so.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal, Mapping, get_args

from paperviz.errors import InvalidParameter

ExitKind = Literal["duration", "time", "straight"]
EDGES = ("alpha", "beta")


@dataclass(frozen=True)
class Exit:
    kind: ExitKind
    seconds: float = 0.0  # duration (s) or absolute time (s) or trigger timeout (s)
    edge: str = ""
    fallback_s: float | None = None  # open-loop: phase length to use instead of the trigger
    trigger: str = ""  # a straight exit's name in the seed paper's procedure ("t", "t1", "t2")

    def __post_init__(self) -> None:
        if self.kind not in ("duration", "time", "straight"):
            raise InvalidParameter("exit.kind", self.kind, "'duration', 'time' or 'straight'")
        if not self.seconds >= 0.0:
            raise InvalidParameter("exit.seconds", self.seconds, "a time ≥ 0 s")
        if self.kind == "straight" and self.edge not in EDGES:
            raise InvalidParameter("exit.edge", self.edge, "'alpha' or 'beta'")

    @classmethod
    def after(cls, seconds: float) -> "Exit":
        return cls("duration", seconds)

    @classmethod
    def at(cls, time_s: float) -> "Exit":
        return cls("time", time_s)

    @classmethod
    def on_straight(cls, edge: str, timeout_s: float, fallback_s: float | None = None, trigger: str = "t") -> "Exit":
        return cls("straight", timeout_s, edge, fallback_s, trigger)


@dataclass(frozen=True)
class Phase:
    """name; targets: actuator name → set-point (SI); ramp_s: time to move to the targets
    (linear); exit: how the phase ends; setup: the phase sets the trial up (the hand takes
    the flat sheet, which sags into its start shape): the trial's shapes count from its end."""

    name: str
    targets: Mapping[str, float]
    exit: Exit
    ramp_s: float = 0.0
    setup: bool = False

    @property
    def switch_name(self) -> str | None:
        """A straight exit's name in the seed's procedure ("t", "t1", "t2"; the phase's own
        name when its exit has none); None for other exits."""
        return (self.exit.trigger or self.name) if self.exit.kind == "straight" else None


@dataclass(frozen=True)
class Program:
    """name; phases in order; initial: every actuator's set-point before the first phase."""

    name: str
    phases: tuple[Phase, ...]
    initial: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.phases:
            raise InvalidParameter("phases", self.phases, "at least one phase")
        names = [p.name for p in self.phases]
        if len(set(names)) != len(names):
            raise InvalidParameter("phases", names, "distinct phase names")

    @property
    def straight_phases(self) -> tuple[Phase, ...]:
        """The phases that end when an edge goes straight, in order (their exits name the
        triggers: t for one hand, t1 and t2 for two)."""
        return tuple(p for p in self.phases if p.exit.kind == "straight")

    def phase(self, name: str) -> Phase:
        for p in self.phases:
            if p.name == name:
                return p
        raise InvalidParameter("phase", name, "one of " + ", ".join(p.name for p in self.phases))

    def with_phases(self, *changed: Phase) -> "Program":
        """The program with each of these phases in place of its phase of the same name."""
        by_name = {p.name: p for p in changed}
        for name in by_name:
            self.phase(name)  # an unknown name is refused
        return replace(self, phases=tuple(by_name.get(p.name, p) for p in self.phases))


@dataclass(frozen=True)
class Switch:
    """The program left `phase` at time_s for `reason` ("duration", "time", "trigger",
    "open-loop", "timeout")."""

    phase: str
    time_s: float
    reason: str


TriggerMode = Literal["vision", "open-loop", "oracle", "predictive"]
TRIGGER_MODES: tuple[str, ...] = get_args(TriggerMode)  # every place that lists the modes takes them from here
TRIGGER_MODES_ALLOWED = ", ".join(f"'{m}'" for m in TRIGGER_MODES[:-1]) + f" or '{TRIGGER_MODES[-1]}'"
# The modes whose straight exits wait for a trigger (open loop waits for a clock).
TRIGGERED_MODES = ("vision", "oracle", "predictive")


@dataclass
class ProgramRunner:
    """Steps through a program; tells the current targets and records every switch.

    mode: "vision", "predictive" and "oracle" end straight-exits on trigger events (from the
    camera; from the camera with hidden dots predicted by the sheet model; from the
    simulator's ground truth); "open-loop" uses each exit's fallback_s instead.
    """

    program: Program
    mode: TriggerMode = "vision"
    switches: list[Switch] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.mode not in TRIGGER_MODES:
            raise InvalidParameter("trigger", self.mode, TRIGGER_MODES_ALLOWED)
        self._index = 0
        self._start_s = 0.0
        self._from: dict[str, float] = dict(self.program.initial)
        self._current: dict[str, float] = dict(self.program.initial)

    @property
    def phase_start_s(self) -> float:
        """When the current phase began (s)."""
        return self._start_s

    @property
    def done(self) -> bool:
        return self._index >= len(self.program.phases)

    @property
    def phase(self) -> Phase | None:
        return None if self.done else self.program.phases[self._index]

    def targets(self, t: float) -> dict[str, float]:
        """Actuator set-points at time t (s): ramped linearly from the previous phase's."""
        phase = self.phase
        if phase is None:
            return dict(self._current)
        out = dict(self._current)
        u = 1.0 if phase.ramp_s <= 0 else min(1.0, max(0.0, (t - self._start_s) / phase.ramp_s))
        for k, v in phase.targets.items():
            a = self._from.get(k, v)
            out[k] = a + u * (v - a)
        return out

    def update(self, t: float, straight_edges: frozenset[str] | set[str] = frozenset()) -> Switch | None:
        """Advance to time t (s) given the edges reported straight this step; return a switch."""
        phase = self.phase
        if phase is None:
            return None
        ex = phase.exit
        elapsed = t - self._start_s
        reason = None
        if ex.kind == "duration" and elapsed >= ex.seconds:
            reason = "duration"
        elif ex.kind == "time" and t >= ex.seconds:
            reason = "time"
        elif ex.kind == "straight":
            if self.mode == "open-loop":
                if elapsed >= (ex.fallback_s if ex.fallback_s is not None else ex.seconds):
                    reason = "open-loop"
            elif ex.edge in straight_edges:
                reason = "trigger"
            elif elapsed >= ex.seconds:
                reason = "timeout"
        if reason is None:
            return None
        self._current = self.targets(t)
        self._from = dict(self._current)
        switch = Switch(phase.name, t, reason)
        self.switches.append(switch)
        self._index += 1
        self._start_s = t
        return switch

    def switch_time(self, phase: str) -> float | None:
        return next((s.time_s for s in self.switches if s.phase == phase), None)
