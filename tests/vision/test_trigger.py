"""The straightness trigger fires once, at the right frame, whatever the noise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from paperviz.errors import InvalidParameter
from paperviz.vision.curvature import fit_spline
from paperviz.vision.trigger import StraightnessTrigger, TriggerEvent, TriggerSettings

FPS = 500.0
CROSSING_S = 0.05  # the noise-free bend crosses zero here


def swing(n_frames: int = 150) -> tuple[np.ndarray, np.ndarray]:
    """Frame times and a bend going from +0.5 to −0.5 through zero (a 0.1 s swing), then held."""
    t = np.arange(n_frames) / FPS
    bend = 0.5 * np.cos(np.pi * np.clip(t, 0.0, 0.1) / 0.1)
    return t, bend


def run(trigger: StraightnessTrigger, times, bends) -> list[TriggerEvent]:
    events = []
    for time_s, bend in zip(times, bends):
        event = trigger.update(float(time_s), None if bend is None else float(bend))
        if event is not None:
            events.append(event)
    return events


@pytest.mark.parametrize("seed", range(20))
def test_a_noisy_swing_through_straight_fires_exactly_once_near_the_crossing(seed):
    rng = np.random.default_rng(seed)
    t, bend = swing()
    events = run(StraightnessTrigger(), t, bend + rng.normal(0.0, 0.02, bend.shape))
    assert len(events) == 1
    (event,) = events
    assert abs(event.time_s - CROSSING_S) <= 2 / FPS
    assert event.from_sign == 1


def test_the_event_reports_the_firing_frame_and_its_time():
    t, bend = swing()
    (event,) = run(StraightnessTrigger(), t, bend)
    first_straight = int(np.flatnonzero(np.abs(bend) < 0.02)[0])
    assert event.frame == first_straight
    assert event.time_s == t[first_straight]
    assert event.reason == "straight" and event.bend == pytest.approx(bend[first_straight])


def test_a_bend_hovering_around_zero_never_fires():
    rng = np.random.default_rng(11)
    trigger = StraightnessTrigger()
    t = np.arange(3000) / FPS
    assert run(trigger, t, rng.normal(0.0, 0.02, t.shape)) == []
    assert trigger.armed_sign == 0


def test_a_jump_across_zero_between_two_frames_fires_as_a_sign_change():
    trigger = StraightnessTrigger()
    (event,) = run(trigger, [0.0, 0.002, 0.004, 0.006], [-0.3, -0.3, 0.3, 0.3])
    assert event.reason == "sign-change" and event.from_sign == -1 and event.frame == 2
    assert event.time_s == 0.004


def test_after_firing_it_stays_quiet_until_clearly_curved_again():
    trigger = StraightnessTrigger()
    t = np.arange(40) / FPS
    bends = [0.5] * 5 + [0.0] + [0.0, 0.05, 0.11, -0.05, 0.0, 0.1, 0.0] * 2 + [0.4] * 10 + [0.0] * 11
    events = run(trigger, t, bends)
    assert [e.frame for e in events] == [5, 30]
    assert all(e.from_sign == 1 for e in events)


def test_it_arms_only_after_the_sign_persisted_for_the_debounce_frames():
    trigger = StraightnessTrigger(TriggerSettings(debounce_frames=3))
    t = np.arange(20) / FPS
    # A 2-frame spike and alternating signs never arm; 3 steady frames do.
    bends = [0.0, 0.5, 0.5, 0.0, 0.5, -0.5, 0.5, -0.5, 0.0, -0.3, -0.3, -0.3, 0.0]
    events = run(trigger, t, bends)
    assert [(e.frame, e.from_sign) for e in events] == [(12, -1)]


def test_unmeasured_frames_are_skipped_without_firing_or_disarming():
    trigger = StraightnessTrigger()
    t = np.arange(10) / FPS
    bends = [0.5, None, 0.5, None, math.nan, None, 0.01, None, None, 0.0]
    events = run(trigger, t, bends)
    assert [(e.frame, e.time_s) for e in events] == [(6, t[6])]
    trigger.reset()
    assert run(trigger, t, [None] * 10) == [] and trigger.armed_sign == 0


def test_a_skipped_frame_does_not_break_the_debounce_count():
    trigger = StraightnessTrigger()
    trigger.update(0.000, 0.3)
    trigger.update(0.002, None)
    trigger.update(0.004, 0.3)
    assert trigger.armed_sign == 1


def test_no_second_firing_within_the_refractory_period():
    settings = TriggerSettings(debounce_frames=1, refractory_s=0.010)
    trigger = StraightnessTrigger(settings)
    t = np.arange(20) / FPS
    # Fires at frame 1 (2 ms); re-curving at once (frames 2 and 4, before 12 ms) does not re-arm.
    bends = [0.3, 0.0, -0.3, 0.0, -0.3, 0.0, 0.0, -0.3, 0.0]
    events = run(trigger, t, bends)
    assert [e.frame for e in events] == [1, 8]
    assert events[1].time_s - events[0].time_s >= settings.refractory_s


def test_armed_sign_and_reset():
    trigger = StraightnessTrigger()
    assert trigger.armed_sign == 0
    run(trigger, [0.0, 0.002], [-0.2, -0.2])
    assert trigger.armed_sign == -1
    trigger.reset()
    assert trigger.armed_sign == 0
    assert trigger.update(0.0, 0.0) is None  # disarmed after reset, and time may restart


def test_a_lead_fires_that_much_before_a_steadily_straightening_edge_is_straight():
    # A bend falling linearly from 0.5 to 0 over 0.1 s reaches straight (0.02) at 96 ms.
    t = np.arange(100) / FPS
    bend = np.maximum(0.5 - 5.0 * t, -0.2)
    (on_time,) = run(StraightnessTrigger(), t, bend)
    (early,) = run(StraightnessTrigger(TriggerSettings(lead_s=0.008)), t, bend)
    assert on_time.reason == "straight" and early.reason == "lead"
    assert on_time.time_s - early.time_s == pytest.approx(0.008, abs=1 / FPS)
    assert early.bend > 0.02  # it fired on a still-curved frame


def test_a_lead_never_fires_on_an_edge_that_holds_its_curvature():
    rng = np.random.default_rng(3)
    t = np.arange(1000) / FPS
    held = 0.3 + rng.normal(0.0, 0.002, t.shape)  # curved, steady, a little noise
    assert run(StraightnessTrigger(TriggerSettings(lead_s=0.008)), t, held) == []


def test_time_going_backwards_is_refused():
    trigger = StraightnessTrigger()
    trigger.update(1.0, 0.3)
    with pytest.raises(InvalidParameter, match="time_s"):
        trigger.update(0.5, 0.3)
    with pytest.raises(InvalidParameter, match="time_s"):
        trigger.update(math.nan, 0.3)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"straight_bend": 0.2},
        {"straight_bend": -0.1},
        {"debounce_frames": 0},
        {"refractory_s": -1.0},
        {"arm_bend": math.inf},
        {"lead_s": -0.001},
        {"lead_s": 0.5},
        {"lead_s": math.nan},
    ],
)
def test_bad_settings_raise_invalid_parameter(kwargs):
    with pytest.raises(InvalidParameter):
        TriggerSettings(**kwargs)


def test_markers_of_an_edge_straightening_fire_the_trigger_at_the_flat_frame():
    """From 4 marker positions (as tracked) through the spline to the trigger."""
    u = np.array([200.0, 320.0, 440.0, 560.0])
    trigger = StraightnessTrigger()
    events = []
    n = 60
    for k in range(n):
        sag = 40.0 * math.cos(math.pi * k / (n - 1))  # +40 px (∩) … −40 px (∪)
        v = 300.0 + sag * ((u - 380.0) / 180.0) ** 2
        event = trigger.update(k / FPS, fit_spline(np.column_stack((u, v))).bend)
        if event is not None:
            events.append(event)
    assert len(events) == 1
    assert events[0].from_sign == 1
    assert abs(events[0].frame - (n - 1) / 2) <= 1
