"""The story a trial tells: it starts in D once the hand has taken the sheet, and each
switch is told once, with the one trigger that ended it (t, t1 or t2) and its source."""

from __future__ import annotations

import pytest

from paperviz.sim.config import TrialConfig
from paperviz.sim.run import make_trial

SET_UP_S = 0.5  # the grasp: the flat sheet sags into D while the hand takes it


def _played(config: TrialConfig):
    trial = make_trial(config)
    events = [e for f in trial.frames() for e in f.events]
    return trial.result, events


@pytest.fixture(scope="module")
def one_handed():
    return _played(TrialConfig("one-handed", "vision", "A4"))


@pytest.fixture(scope="module")
def two_handed():
    return _played(TrialConfig("two-handed", "vision", "A4"))


def _told(events):
    """(trigger events, switch events of straight phases, every switch event)."""
    switches = [e for e in events if e.kind == "switch"]
    return [e for e in events if e.kind == "trigger"], [e for e in switches if e.detail["trigger"]], switches


def test_a_trial_starts_in_d_the_flat_start_being_set_up(one_handed, two_handed):
    for (result, _), sequence in ((one_handed, ["D", "E", "C", "A"]), (two_handed, ["D", "C", "B", "C", "A"])):
        assert result.success and result.shape_sequence == sequence, result.shape_sequence
        assert result.shape_changes[0][1] >= SET_UP_S  # counted from the end of the grasp


def test_one_hand_tells_one_trigger_t_from_the_camera_and_nothing_after_it(one_handed):
    result, events = one_handed
    (trigger,), (switch,), switches = _told(events)
    assert trigger.detail["trigger"] == "t" and trigger.detail["phase"] == "swing-down"
    assert trigger.detail["source"] == "camera" and trigger.time_s == switch.time_s == result.triggers["t"]["time_s"]
    assert switch.detail["source"] == "camera" and switch.message.endswith("(trigger t)")
    assert trigger.message.startswith("t: the camera saw the β edge") and events.index(trigger) == events.index(switch) - 1
    # No dot was hidden, none predicted: nothing says one was.
    assert result.predicted_frames == 0 and not any("predicted" in e.message for e in events)
    assert all(s.detail["source"] is None for s in switches if s is not switch)  # durations, not triggers


def test_two_hands_tell_t1_and_t2_each_with_its_switch(two_handed):
    result, events = two_handed
    triggers, straight, _ = _told(events)
    assert [e.detail["trigger"] for e in triggers] == [e.detail["trigger"] for e in straight] == ["t1", "t2"]
    for trigger, switch in zip(triggers, straight):
        assert trigger.time_s == switch.time_s and trigger.detail["edge"] == switch.detail["edge"]
        assert switch.detail["source"] == trigger.detail["source"] == "camera"
        assert trigger.message.startswith(switch.detail["trigger"] + ": the camera saw")
    # Nothing fires into the phases after t2 (the align-up, the push-up) nor before t1.
    assert triggers[-1].time_s == result.triggers["t2"]["time_s"] and triggers[0].time_s > SET_UP_S


def test_open_loop_switches_tell_their_fixed_time_and_no_trigger():
    _, events = _played(TrialConfig("two-handed", "open-loop", "A4"))
    triggers, straight, _ = _told(events)
    assert triggers == [] and [e.detail["source"] for e in straight] == ["fixed time", "fixed time"]
    assert [e.detail["elapsed_s"] for e in straight] == pytest.approx([0.068, 0.246], abs=0.0015)  # their tuned times


def test_a_switch_on_a_predicted_dot_says_so():
    result, events = _played(TrialConfig("one-handed", "predictive", "A4", occlusion=(1.25, 0.2)))
    (trigger,), (switch,), _ = _told(events)
    assert result.success and result.predicted_frames > 0
    assert trigger.detail["source"] == switch.detail["source"] == "predicted dot"
    assert "hidden dot predicted" in trigger.message
