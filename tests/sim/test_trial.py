"""Trials closed loop: what a presenter would see happen to the sheet."""

from __future__ import annotations

import json

import numpy as np

import pytest
from typer.testing import CliRunner

from paperviz.cli import app
from paperviz.control import operations
from paperviz.control.program import Exit, Phase, Program
from paperviz.errors import InvalidParameter
from paperviz.sim.config import TrialConfig
from paperviz.sim.run import run_trial
from paperviz.sim.trial import Trial
from tests.sequences import swing_locked_a


@pytest.mark.parametrize("trigger", ["vision", "open-loop"])
def test_a_nominal_a4_two_handed_trial_goes_d_b_c_a_and_succeeds(trigger):
    r = run_trial(TrialConfig("two-handed", trigger, "A4"))
    assert r.success and r.failure is None
    # D, pressed until β is flat (t1: C), re-curved down (B), pulled flat (t2: C), pushed to A
    assert r.shape_sequence[-5:] == ["D", "C", "B", "C", "A"]
    assert not r.crease and not r.slip
    assert list(r.triggers) == ["t1", "t2"]  # β went straight, then α


def test_the_vision_trigger_switches_within_4_ms_of_the_oracle():
    vision = run_trial(TrialConfig("two-handed", "vision", "A4"))
    oracle = run_trial(TrialConfig("two-handed", "oracle", "A4"))
    assert abs(vision.trigger_times["pull"] - oracle.trigger_times["pull"]) <= 0.004
    assert [s.reason for s in vision.switches if s.phase == "pull"] == ["trigger"]


def test_a_nominal_a4_one_handed_trial_goes_d_c_e_a_with_the_vision_trigger():
    r = run_trial(TrialConfig("one-handed", "vision", "A4"))
    assert r.success, r.to_dict()
    assert swing_locked_a(r.shape_sequence), r.shape_sequence
    assert [s.reason for s in r.switches if s.phase == "swing-down"] == ["trigger"]


def _direct(move_s):
    def program(spec):
        k = spec.size_x_m / operations.REFERENCE_WIDTH_M
        return Program("direct", (
            Phase("grasp", {}, Exit.after(0.5)),
            Phase("to-A", {"tilt_rad": 0.5, "inward_m": 0.04 * k}, Exit.after(move_s), ramp_s=move_s),
            Phase("hold", {}, Exit.after(0.6)),
        ), initial={"inward_m": 0.0, "tilt_rad": 0.0, "lift_m": 0.0})
    return program


def _program(make, config):
    return make(config.spec())


def test_skipping_the_staged_phases_creases_the_sheet():
    # From the sagging D straight to A's pose in one quick move (0.1 s; at 0.15 s the
    # PD-driven hand's lag softens it enough that the sheet ends in B instead, uncreased).
    config = TrialConfig("two-handed", "open-loop", "A4")
    r = run_trial(config, program=_program(_direct(0.1), config))
    assert not r.success and r.failure == "crease" and r.crease
    assert "A" not in r.shape_sequence


def test_skipping_the_staged_phases_slowly_never_reaches_a():
    config = TrialConfig("two-handed", "open-loop", "A4")
    r = run_trial(config, program=_program(_direct(0.3), config))
    assert not r.success and r.shape_sequence[-1] == "B"


def test_a_slow_swing_fails_gravity_wins():
    def slowed(spec):
        p = operations.one_handed(spec)
        phases = tuple(Phase(ph.name, ph.targets, ph.exit, ramp_s=0.7 if ph.name == "swing-down" else ph.ramp_s)
                       for ph in p.phases)
        return Program(p.name, phases, p.initial)

    config = TrialConfig("one-handed", "vision", "A4")
    r = run_trial(config, program=_program(slowed, config))
    assert not r.success and "E" not in r.shape_sequence  # inertia never bent the free end past flat
    assert r.failure == "wrong-final-shape" and r.shape_sequence[-1] == "D"  # the camera never saw it straight


def test_run_json_prints_one_object_with_the_contract_keys():
    out = CliRunner().invoke(app, ["run", "--scenario", "two-handed", "--trigger", "open-loop", "--paper", "A4",
                                   "--seed", "1", "--json"])
    assert out.exit_code == 0, out.output
    d = json.loads(out.output.strip().splitlines()[-1])
    for key in ("success", "failure", "shape_sequence", "trigger_times", "crease", "slip"):
        assert key in d
    assert isinstance(d["success"], bool) and isinstance(d["trigger_times"], dict)


def test_bad_trial_parameters_say_what_is_allowed():
    with pytest.raises(InvalidParameter, match="paper"):
        TrialConfig(paper="A3")
    with pytest.raises(InvalidParameter, match="trigger"):
        TrialConfig(trigger="psychic")  # type: ignore[arg-type]
    out = CliRunner().invoke(app, ["run", "--scenario", "three-handed"])
    assert out.exit_code == 2 and "scenario" in out.output and "Traceback" not in out.output


def test_overstretching_the_sheet_makes_the_pads_slip():
    def overpull(spec):
        p = operations.two_handed(spec)
        phases = tuple(Phase(ph.name, {**ph.targets, "inward_m": -0.015} if ph.name == "pull" else ph.targets,
                             Exit.after(0.3) if ph.name == "pull" else ph.exit, ph.ramp_s) for ph in p.phases)
        return Program(p.name, phases, p.initial)

    config = TrialConfig("two-handed", "open-loop", "A4")
    r = run_trial(config, program=_program(overpull, config))
    assert r.slip and r.failure == "slip" and not r.success


def test_the_arm_is_a_pd_motor_a_commanded_swing_takes_time_within_its_limits():
    from paperviz.hand.rig import ARM_FIGURES
    from paperviz.sim.trial import Trial

    frames = [f for f in Trial(TrialConfig("one-handed", "open-loop", "A4")).frames() if f.camera]
    t = np.array([f.time_s for f in frames])
    command = np.array([f.command["pitch_rad"] for f in frames])
    actual = np.array([f.reached["pitch_rad"] for f in frames])
    speed = np.abs(np.diff(actual)) / np.diff(t)
    assert speed.max() <= ARM_FIGURES["max_speed_rad_s"] + 1e-9
    # The command stops dead at the bottom of the swing; a torque-limited motor cannot: it
    # runs on past the target (v²/2a ≈ 0.045 rad at 6 rad/s and 400 rad/s²), then settles.
    bottom = t[np.argmax(command <= command.min() + 1e-9)]
    after = (t >= bottom) & (t <= bottom + 0.05)
    assert np.abs(actual[after] - command[after]).max() > 0.02
    settled = (t >= bottom + 0.25) & (t <= bottom + 0.3)
    assert np.abs(actual[settled] - command[settled]).max() < 0.01


def test_two_handed_pads_follow_the_pd_driven_hand_not_the_command():
    from paperviz.sim.trial import Trial

    trial = Trial(TrialConfig("two-handed", "open-loop", "A4"))
    frames = [f for f in trial.frames() if f.camera]
    assert trial.result.success, trial.result.to_dict()
    t = np.array([f.time_s for f in frames])
    command = np.array([f.command["tilt_rad"] for f in frames])
    reached = np.array([f.reached["tilt_rad"][0] for f in frames])
    # align-up (after t2) flips the tilt by 0.6 rad in 50 ms: the fingers lag it, then settle on it.
    flip = next(f.time_s for f in frames if f.phase == "align-up")
    during = (t >= flip) & (t <= flip + 0.05)
    assert np.abs(command[during] - reached[during]).max() > 0.02
    assert np.abs(command[-50:] - reached[-50:]).max() < 1e-3
    names = trial.setup.joint_names
    assert "left-inner/0" in names and "right-wrist/x" in names and len(frames[-1].joints.position) == len(names)


@pytest.mark.parametrize("trigger", ["vision", "open-loop"])
def test_a_two_handed_result_carries_t1_and_t2_and_the_events_name_them(trigger):
    """The seed's two switches: t1 (pressing, the long edge β straight) and t2 (pulling, the
    short edge α straight). The result's `triggers` carry both (phase, edge, time, reason),
    t1 first, and each switch event and its message name its switch."""
    trial = Trial(TrialConfig("two-handed", trigger, "A4"))
    switches = [e for f in trial.frames() for e in f.events if e.kind == "switch"]
    result = trial.result
    reason = "trigger" if trigger == "vision" else "open-loop"
    t1, t2 = result.triggers["t1"], result.triggers["t2"]
    assert (t1["phase"], t1["edge"], t1["reason"]) == ("press-up", "beta", reason)
    assert (t2["phase"], t2["edge"], t2["reason"]) == ("pull", "alpha", reason)
    assert t1["time_s"] < t2["time_s"] and t2["time_s"] == pytest.approx(result.trigger_times["pull"])
    for name, phase in (("t1", "press-up"), ("t2", "pull")):
        (event,) = [e for e in switches if e.detail["phase"] == phase]
        assert event.detail["trigger"] == name and name in event.message
    assert all(e.detail["trigger"] is None for e in switches if e.detail["phase"] not in ("press-up", "pull"))
    assert result.to_dict()["triggers"]["t1"]["time_s"] == pytest.approx(t1["time_s"], abs=1e-4)


def test_the_swing_down_lasts_until_the_trigger_so_its_width_adapts_to_the_sheet():
    """In vision mode the arm stops where the camera saw β straighten: A5, smaller, goes
    straight early in the swing; Letter, longer, needs a wider swing."""
    def stop_pitch(paper: str) -> float:
        trial = Trial(TrialConfig("one-handed", "vision", paper))
        pitch = None
        for f in trial.frames():
            if any(e.kind == "switch" and e.detail["phase"] == "swing-down" for e in f.events):
                pitch = f.command["pitch_rad"]  # where the program left the arm
        assert trial.result.success and trial.result.triggers["t"]["reason"] == "trigger", trial.result.to_dict()
        return pitch

    a5, letter = stop_pitch("A5"), stop_pitch("Letter")
    top = operations.SWING_TOP_RAD
    assert top > a5 > letter > operations.SWING_END_RAD
    assert (top - letter) > 1.5 * (top - a5)  # Letter's swing is well over half as wide again as A5's
