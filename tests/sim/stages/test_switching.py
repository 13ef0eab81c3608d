"""The switching stage: the program ends a straight phase at the trigger, on its timeout
otherwise; the trigger is the mode's."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from paperviz.sim.config import TrialConfig
from paperviz.sim.stages.switching import NOTHING_STRAIGHT, VisionTrigger
from tests.sim.stages.conftest import bend_program, rolled


def _switching(assembled, trigger: str = "vision", timeout_s: float = 1.0):
    parts = assembled(TrialConfig("one-handed", trigger, "paper-sim"), bend_program("beta", timeout_s))
    return parts, parts.switching, parts.runner


def test_the_phase_switches_at_the_trigger_on_its_edge(assembled):
    parts, switching, runner = _switching(assembled)
    assert switching.update(0.05, runner.phase, NOTHING_STRAIGHT, None) is None
    assert switching.update(0.06, runner.phase, {"alpha"}, None) is None  # not the phase's edge
    switch = switching.update(0.07, runner.phase, {"beta"}, None)
    assert (switch.phase, switch.time_s, switch.reason) == ("bend", 0.07, "trigger")
    assert runner.phase.name == "hold" and switching.trigger_times == {"bend": 0.07}
    (event,) = parts.events
    assert event.kind == "switch" and event.time_s == 0.07
    assert event.detail == {"phase": "bend", "reason": "trigger", "edge": "beta", "trigger": "t", "source": "camera",
                            "elapsed_s": 0.07, "next": "hold"}


def test_without_a_trigger_the_phase_ends_on_its_timeout(assembled):
    parts, switching, runner = _switching(assembled, timeout_s=0.5)
    assert switching.update(0.499, runner.phase, NOTHING_STRAIGHT, None) is None
    switch = switching.update(0.5, runner.phase, NOTHING_STRAIGHT, None)
    assert switch.reason == "timeout" and switching.trigger_times == {"bend": 0.5}


@dataclass
class _Seen:
    """What the camera saw, as the switching stage reads it."""

    markers_lost: bool
    triggers: tuple = ()


def test_a_marker_lost_while_waiting_for_the_trigger_is_remembered_for_the_verdict(assembled):
    _, switching, runner = _switching(assembled)
    switching.update(0.1, runner.phase, NOTHING_STRAIGHT, _Seen(markers_lost=False))
    assert switching.lost_in == set()
    switching.update(0.2, runner.phase, NOTHING_STRAIGHT, _Seen(markers_lost=True))
    assert switching.lost_in == {"bend"}
    switching.update(0.3, runner.phase, {"beta"}, None)
    switching.update(0.4, runner.phase, NOTHING_STRAIGHT, _Seen(markers_lost=True))  # the hold waits for no edge
    assert switching.lost_in == {"bend"}


def test_open_loop_hears_no_trigger_and_switches_on_the_fixed_time(assembled):
    parts, switching, runner = _switching(assembled, "open-loop")
    flat = parts.setup.model.particle_q_rest.copy()
    assert switching.straight_edges(0.1, None, flat) == set()
    assert switching.update(0.1, runner.phase, {"beta"}, None) is None  # straight or not: it keeps to its time
    assert switching.update(0.3, runner.phase, NOTHING_STRAIGHT, None).reason == "open-loop"


def test_the_oracle_fires_when_the_true_edge_goes_straight(assembled):
    parts, switching, runner = _switching(assembled, "oracle")
    model = parts.setup.model
    t, fired = 0.0, []
    for bend in [0.6] * 10 + [0.0] * 5:
        t += 0.002
        if switching.straight_edges(t, None, rolled(model, bend)):
            fired.append(t)
    assert fired and fired[0] <= 0.022 + 1e-9  # at the first flat frame, or ahead of it by the lead
    (event,) = [e for e in parts.events if e.kind == "trigger"]
    assert event.detail["edge"] == "beta" and event.detail["source"] == "oracle"


@dataclass
class _Edge:
    predicted: object


@dataclass
class _Fired:
    """A frame in which the camera's trigger fired on beta (predicted: a hidden dot was)."""

    predicted: bool

    @property
    def triggers(self):
        return (("beta", _Event()),)

    def edge(self, name):
        return _Edge(object() if self.predicted else None)


@dataclass
class _Event:
    reason: str = "straight"
    bend: float = 0.01


@pytest.mark.parametrize("predicted, source", [(False, "camera"), (True, "predicted dot")])
def test_the_camera_trigger_reports_its_edge_and_whether_a_hidden_dot_was_predicted(predicted, source):
    assert VisionTrigger().straight_edges(0.1, _Fired(predicted), None) == {
        "beta": {"reason": "straight", "bend": 0.01, "source": source}}
    assert VisionTrigger().straight_edges(0.1, None, None) == {}  # no frame seen: nothing fired


def test_only_the_firing_that_ends_the_phase_is_told_and_its_switch_names_it(assembled):
    """A firing on the edge the phase waits for is told (a "trigger" event) with the switch
    it causes, which names its source; one on another edge, or once nothing waits, is not."""
    parts, switching, runner = _switching(assembled)
    fired = {"alpha": {"reason": "straight", "bend": 0.01, "source": "camera"}}
    switching.trigger = _Firing(fired)
    assert switching.straight_edges(0.06, None, None) == {"alpha"}
    assert switching.update(0.06, runner.phase, {"alpha"}, None) is None and parts.events == []
    fired["beta"] = {"reason": "lead", "bend": 0.2, "source": "predicted dot"}
    straight = switching.straight_edges(0.08, None, None)
    switching.update(0.08, runner.phase, straight, None)
    trigger, switch = parts.events
    assert trigger.kind == "trigger" and trigger.detail["edge"] == "beta" and trigger.detail["trigger"] == "t"
    assert switch.kind == "switch" and switch.detail["source"] == "predicted dot"
    assert "hidden dot predicted" in trigger.message and switch.message.endswith("(trigger t)")
    switching.straight_edges(0.1, None, None)  # the hold waits for no edge
    assert len(parts.events) == 2


@dataclass
class _Firing:
    """A trigger that fires on the given edges at every frame."""

    fired: dict

    def straight_edges(self, t, vision, q):
        return dict(self.fired)
