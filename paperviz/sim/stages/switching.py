"""The switching stage: at each camera frame the trial's trigger says which edges went
straight; at each step the program ends its phase on one of them, on its time or on its
timeout. The trigger is the mode's: the camera's (`vision`, `predictive`), the same trigger
on the simulator's true bend (`oracle`), or none (`open-loop`: the program's fixed times).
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


class Trigger(Protocol):
    def straight_edges(self, t: float, vision: VisionResult | None, q: np.ndarray) -> set[str] | frozenset[str]:
        """The edges that went straight at the camera frame at t (s), from what the camera
        saw (vision) or the sheet's true positions q (N, 3) m; a "trigger" event for each."""


class NoTrigger:
    """Open loop: the program switches on its fixed times."""

    def straight_edges(self, t: float, vision: VisionResult | None, q: np.ndarray) -> frozenset[str]:
        return NOTHING_STRAIGHT


class VisionTrigger:
    """The camera's straightness triggers (the vision pipeline's); source "predictive" when
    a hidden dot of the edge was predicted, else "vision"."""

    def __init__(self, events: list[TrialEvent]) -> None:
        self._events = events

    def straight_edges(self, t: float, vision: VisionResult | None, q: np.ndarray) -> set[str]:
        out: set[str] = set()
        if vision is not None:
            for edge, ev in vision.triggers:
                out.add(edge)
                source = "predictive" if vision.edge(edge).predicted is not None else "vision"
                self._events.append(TrialEvent(t, "trigger", {"edge": edge, "reason": ev.reason,
                                                              "bend": float(ev.bend), "source": source}))
        return out


class OracleTrigger:
    """The same straightness trigger (settings) fed with each tracked edge's true bend
    between its dots, for diagnosis: source "oracle"."""

    def __init__(self, model: SheetModel, layouts: tuple[MarkerLayout, ...], settings: TriggerSettings,
                 events: list[TrialEvent]) -> None:
        self.model, self.layouts = model, layouts
        self.triggers = {layout.edge: StraightnessTrigger(settings) for layout in layouts}
        self._events = events

    def straight_edges(self, t: float, vision: VisionResult | None, q: np.ndarray) -> set[str]:
        out: set[str] = set()
        for layout in self.layouts:
            ev = self.triggers[layout.edge].update(t, marker_spline_bend(self.model, q, layout))
            if ev:
                out.add(layout.edge)
                self._events.append(TrialEvent(t, "trigger", {"edge": layout.edge, "reason": ev.reason,
                                                              "bend": float(ev.bend), "source": "oracle"}))
        return out


class SwitchingStage:
    """The program (runner) stepped on the trigger's straight edges.

    update(t, phase, straight, vision) ends the current phase when its exit says so and
    returns the switch (a "switch" event; trigger_times keeps each phase's switch time on a
    trigger, an open-loop time or a timeout); lost_in collects the straight phases in which
    the camera had lost a marker while waiting for their trigger.
    """

    def __init__(self, runner: ProgramRunner, trigger: Trigger, events: list[TrialEvent]) -> None:
        self.runner, self.trigger = runner, trigger
        self._events = events
        self.trigger_times: dict[str, float] = {}
        self.lost_in: set[str] = set()

    def straight_edges(self, t: float, vision: VisionResult | None, q: np.ndarray) -> set[str] | frozenset[str]:
        """At a camera frame: the edges the trial's trigger says went straight."""
        return self.trigger.straight_edges(t, vision, q)

    def update(self, t: float, phase: Phase | None, straight: set[str] | frozenset[str],
               vision: VisionResult | None) -> Switch | None:
        """The step to t (s) in phase (the runner's current one, None once done)."""
        if vision is not None and vision.markers_lost and phase is not None and phase.exit.kind == "straight":
            self.lost_in.add(phase.name)
        switch = self.runner.update(t, straight)
        if switch is not None:
            self._switched(switch, phase)
        return switch

    def _switched(self, switch: Switch, phase: Phase | None) -> None:
        if switch.reason in ("trigger", "open-loop", "timeout"):
            self.trigger_times[switch.phase] = switch.time_s
        straight = phase is not None and phase.exit.kind == "straight"
        edge = phase.exit.edge if straight else None
        name = phase.switch_name if phase is not None else None
        nxt = self.runner.phase
        self._events.append(TrialEvent(switch.time_s, "switch", {"phase": switch.phase, "reason": switch.reason,
                                                                 "edge": edge, "trigger": name,
                                                                 "next": nxt.name if nxt else None}))
