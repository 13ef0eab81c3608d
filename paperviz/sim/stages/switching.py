"""The switching stage: at each camera frame the trial's trigger says which edges went
straight; at each step the program ends its phase on one of them, on its time or on its
timeout. The trigger is the mode's: the camera's (`vision`, `predictive`), the same trigger
on the simulator's true bend (`oracle`), or none (`open-loop`: the program's fixed times).
Each switch out of a straight phase is told with the one thing that ended it (its source:
the camera, a predicted dot, the oracle, a fixed time, or nothing: a timeout).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from paperviz.control.oracle import marker_spline_bend
from paperviz.control.program import Phase, ProgramRunner, Switch
from paperviz.paper.model import SheetModel
from paperviz.sim.frames import TrialEvent
from paperviz.vision.markers import MarkerLayout
from paperviz.vision.pipeline import VisionResult
from paperviz.vision.trigger import StraightnessTrigger, TriggerSettings

NOTHING_STRAIGHT: frozenset[str] = frozenset()  # between camera frames no trigger speaks

# A firing's detail: {reason (the trigger's: "straight", "sign-change", "lead"), bend, source}.
Fired = dict[str, dict]


class Trigger(Protocol):
    def straight_edges(self, t: float, vision: VisionResult | None, q: np.ndarray) -> Fired:
        """The edges that went straight at the camera frame at t (s), from what the camera
        saw (vision) or the sheet's true positions q (N, 3) m: edge → the firing's detail."""


class NoTrigger:
    """Open loop: the program switches on its fixed times."""

    def straight_edges(self, t: float, vision: VisionResult | None, q: np.ndarray) -> Fired:
        return {}


class VisionTrigger:
    """The camera's straightness triggers (the vision pipeline's); source "predicted dot"
    when a hidden dot of the edge was predicted, else "camera"."""

    def straight_edges(self, t: float, vision: VisionResult | None, q: np.ndarray) -> Fired:
        if vision is None:
            return {}
        return {edge: {"reason": ev.reason, "bend": float(ev.bend),
                       "source": "predicted dot" if vision.edge(edge).predicted is not None else "camera"}
                for edge, ev in vision.triggers}


class OracleTrigger:
    """The same straightness trigger (settings) fed with each tracked edge's true bend
    between its dots, for diagnosis: source "oracle"."""

    def __init__(self, model: SheetModel, layouts: tuple[MarkerLayout, ...], settings: TriggerSettings) -> None:
        self.model, self.layouts = model, layouts
        self.triggers = {layout.edge: StraightnessTrigger(settings) for layout in layouts}

    def straight_edges(self, t: float, vision: VisionResult | None, q: np.ndarray) -> Fired:
        out: Fired = {}
        for layout in self.layouts:
            ev = self.triggers[layout.edge].update(t, marker_spline_bend(self.model, q, layout))
            if ev:
                out[layout.edge] = {"reason": ev.reason, "bend": float(ev.bend), "source": "oracle"}
        return out


# What made a straight phase end, by the switch's reason (a trigger names its own source).
SOURCE_OF_REASON = {"open-loop": "fixed time", "timeout": None}


class SwitchingStage:
    """The program (runner) stepped on the trigger's straight edges.

    straight_edges(t, vision, q) at a camera frame: the edges the trigger says went straight;
    a "trigger" event only for the edge the current phase waits for (the firing that ends
    it: firings while nothing waits for them change nothing and are not told).
    update(t, phase, straight, vision) ends the current phase when its exit says so and
    returns the switch (a "switch" event naming what ended it, its source: the trigger's,
    "fixed time" or none; trigger_times keeps each phase's switch time on a trigger, an
    open-loop time or a timeout); lost_in collects the straight phases in which the camera
    had lost a marker while waiting for their trigger. `mode_source` is the source of a
    trigger switch whose firing was not seen here (the trial always passes through
    straight_edges first).
    """

    def __init__(self, runner: ProgramRunner, trigger: Trigger, events: list[TrialEvent]) -> None:
        self.runner, self.trigger = runner, trigger
        self._events = events
        self.trigger_times: dict[str, float] = {}
        self.lost_in: set[str] = set()
        self.mode_source = {"oracle": "oracle"}.get(runner.mode, "camera")
        self._fired: tuple[float, str, str] | None = None  # (time, edge, source) of the firing told

    def straight_edges(self, t: float, vision: VisionResult | None, q: np.ndarray) -> set[str]:
        """At a camera frame: the edges the trial's trigger says went straight."""
        fired = self.trigger.straight_edges(t, vision, q)
        phase = self.runner.phase
        waited = phase.exit.edge if phase is not None and phase.exit.kind == "straight" else None
        if waited in fired:
            d = fired[waited]
            self._events.append(TrialEvent(t, "trigger", {"edge": waited, **d, "trigger": phase.switch_name,
                                                          "phase": phase.name}))
            self._fired = (t, waited, d["source"])
        return set(fired)

    def update(self, t: float, phase: Phase | None, straight: set[str] | frozenset[str],
               vision: VisionResult | None) -> Switch | None:
        """The step to t (s) in phase (the runner's current one, None once done)."""
        if vision is not None and vision.markers_lost and phase is not None and phase.exit.kind == "straight":
            self.lost_in.add(phase.name)
        began_s = self.runner.phase_start_s
        switch = self.runner.update(t, straight)
        if switch is not None:
            self._switched(switch, phase, switch.time_s - began_s)
        return switch

    def _switched(self, switch: Switch, phase: Phase | None, elapsed_s: float) -> None:
        if switch.reason in ("trigger", "open-loop", "timeout"):
            self.trigger_times[switch.phase] = switch.time_s
        straight = phase is not None and phase.exit.kind == "straight"
        edge = phase.exit.edge if straight else None
        name = phase.switch_name if phase is not None else None
        source = None
        if switch.reason == "trigger":
            told = self._fired
            source = told[2] if told is not None and told[:2] == (switch.time_s, edge) else self.mode_source
        elif straight:
            source = SOURCE_OF_REASON.get(switch.reason)
        nxt = self.runner.phase
        self._events.append(TrialEvent(switch.time_s, "switch", {"phase": switch.phase, "reason": switch.reason,
                                                                 "edge": edge, "trigger": name, "source": source,
                                                                 "elapsed_s": round(elapsed_s, 6),
                                                                 "next": nxt.name if nxt else None}))
