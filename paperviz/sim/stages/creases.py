"""The crease stage: after every step, a fold concentrated past the threshold becomes a crease."""

from __future__ import annotations

from paperviz.paper.crease import CreaseEvent, CreaseMonitor
from paperviz.paper.state import SheetState
from paperviz.sim.frames import TrialEvent


class CreaseStage:
    """Checks the sheet after each step (monitor: the paper's CreaseMonitor, which makes a
    crease plastic in the state: its hinges rest bent and softened) and reports each new
    crease as a "crease" event; events keeps them all, for the result."""

    def __init__(self, monitor: CreaseMonitor, events: list[TrialEvent]) -> None:
        self.monitor = monitor
        self._events = events

    @property
    def creased(self) -> bool:
        return self.monitor.creased

    @property
    def events(self) -> list[CreaseEvent]:
        return self.monitor.events

    def update(self, state: SheetState) -> list[CreaseEvent]:
        """The creases that formed in the step that led to state."""
        new = self.monitor.update(state)
        for c in new:
            self._events.append(TrialEvent(state.time_s, "crease", c.to_dict()))
        return new
