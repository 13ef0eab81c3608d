"""A trial's frames are snapshots a server can queue, record or stream while the trial goes on."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from paperviz.control import operations
from paperviz.control.program import Exit, Phase, Program
from paperviz.errors import SimulationDiverged
from paperviz.log.recorder import TrialRecorder
from paperviz.sim.config import TrialConfig
from paperviz.recording import record_trial
from paperviz.sim.run import run_trial
from paperviz.sim.trial import Trial, TrialNotFinished
from tests.sequences import swing_locked_a


@pytest.fixture(scope="module")
def kept():
    """Every frame of a one-handed vision trial, kept until the end."""
    trial = Trial(TrialConfig("one-handed", "vision", "A4"))
    return trial, list(trial.frames())


def test_kept_frames_are_snapshots_that_differ(kept):
    trial, frames = kept
    first, mid, last = frames[0], frames[len(frames) // 2], frames[-1]
    # The sheet moved: frames kept to the end still show where it was at their own time.
    assert not np.allclose(first.particle_q, last.particle_q)
    z = np.array([f.particle_q[:, 2].mean() for f in frames])
    assert len(np.unique(z)) > 0.9 * len(frames)
    np.testing.assert_allclose(last.particle_q, trial.state.particle_q)
    assert not np.shares_memory(first.particle_q, last.particle_q)
    # So did the hand: the arm swung up and down, the joints and pads with it.
    pitch = np.array([f.reached["pitch_rad"] for f in frames])
    assert pitch.max() > 0.3 and pitch.min() < -0.3
    assert not np.allclose(first.joints.position, mid.joints.position)
    assert not np.allclose(first.pads["middle"].translation, mid.pads["middle"].translation)
    assert first.fingers.shape == (3, 3, 3) and not np.allclose(first.fingers, mid.fingers)
    # Each finger's drawn tip is its pad.
    for i, name in enumerate(trial.setup.finger_names):
        np.testing.assert_allclose(mid.fingers[i, 2], mid.pads[name].translation, atol=1e-12)
    # What the camera saw: its own pixels and marker positions per frame.
    seen = [f for f in frames if f.vision is not None]
    assert len(seen) == trial.result.frames
    assert not np.array_equal(seen[0].frame, seen[-1].frame)
    uv0, uv1 = seen[0].vision.edges[0].track.uv, seen[len(seen) // 2].vision.edges[0].track.uv
    assert not np.allclose(uv0, uv1)


def test_frames_carry_the_events_since_the_previous_frame(kept):
    trial, frames = kept
    events = [e for f in frames for e in f.events]
    switches = [e.detail["phase"] for e in events if e.kind == "switch"]
    assert switches == [p.name for p in trial.program.phases]  # every phase ended, the last one too
    assert [e.time_s for e in events] == sorted(e.time_s for e in events)
    for f in frames:
        for e in f.events:
            assert e.time_s <= f.time_s + 1e-9
    down = next(e for e in events if e.kind == "switch" and e.detail["phase"] == "swing-down")
    assert down.detail["reason"] == "trigger" and down.detail["edge"] == "beta" and down.detail["next"] == "push"
    fired = [e for e in events if e.kind == "trigger"]
    assert any(abs(e.time_s - down.time_s) < 1e-9 and e.detail["edge"] == "beta" for e in fired)
    shapes = [e.detail["shape"] for e in events if e.kind == "shape"]
    assert shapes[-1] == "A" and "E" in shapes
    assert swing_locked_a(trial.result.shape_sequence)


def test_the_result_is_public_once_the_frames_are_exhausted():
    trial = Trial(TrialConfig("one-handed", "open-loop", "paper-sim"))
    frames = trial.frames()
    next(frames)
    with pytest.raises(TrialNotFinished, match="has not finished"):
        trial.result
    for _ in frames:
        pass
    assert trial.result.sim_s > 2.0 and trial.result.program == "one-handed"
    with pytest.raises(Exception, match="runs once"):
        next(trial.frames())


def test_a_diverging_simulation_becomes_a_result_not_an_exception(monkeypatch):
    import paperviz.sim.stages.physics as trial_module

    real_step = trial_module.step

    def blows_up(model, state_in, state_out, control):  # a solver that blows up at step 300
        if state_in.step == 300:
            raise SimulationDiverged(301, "positions or velocities are not finite (NaN or inf)")
        return real_step(model, state_in, state_out, control)

    monkeypatch.setattr(trial_module, "step", blows_up)
    trial = Trial(TrialConfig("one-handed", "open-loop", "paper-sim"))
    frames = list(trial.frames())  # ends, does not raise
    assert len(frames) == 150
    r = trial.result
    assert r.failure == "diverged" and not r.success and "step 301" in r.note
    assert r.to_dict()["note"] == r.note


def _hold_longer(hold_s: float):
    def make(spec):
        p = operations.one_handed(spec)
        return Program(p.name, tuple(Phase(ph.name, ph.targets, Exit.after(hold_s) if ph.name == "hold" else ph.exit,
                                           ph.ramp_s) for ph in p.phases), p.initial)
    return make


def test_two_trials_with_different_programs_in_one_process_do_not_interfere():
    config = TrialConfig("one-handed", "open-loop", "paper-sim")
    long_program = _hold_longer(1.5)(config.spec())
    alone_default = run_trial(config).to_dict()
    alone_long = run_trial(config, program=long_program).to_dict()
    a, b = Trial(config), Trial(config, program=long_program)
    fa, fb = a.frames(), b.frames()
    for _ in zip(fa, fb):  # stepped in turn, frame by frame, until the shorter one ends
        pass
    for _ in fb:
        pass
    ra, rb = a.result.to_dict(), b.result.to_dict()
    assert rb["timings"]["sim_s"] == pytest.approx(ra["timings"]["sim_s"] + 0.9, abs=0.002)
    for d in (ra, rb, alone_default, alone_long):
        d.pop("timings")
    assert ra == alone_default and rb == alone_long
    assert Trial(config).program.phase("hold").exit.seconds == 0.6  # the operation's own table is untouched


def test_a_long_trial_keeps_no_per_step_history():
    """Memory that stays with a finished trial does not grow with its length."""
    config = TrialConfig("one-handed", "open-loop", "paper-sim")
    retained = {}
    for hold_s in (0.5, 4.5):
        tracemalloc.start()
        trial = Trial(config, program=_hold_longer(hold_s)(config.spec()))
        before = tracemalloc.get_traced_memory()[0]
        for _ in trial.frames():
            pass
        retained[hold_s] = tracemalloc.get_traced_memory()[0] - before
        tracemalloc.stop()
        assert trial.result.sim_s > 1.9 + hold_s  # the phases before the hold last 1.96 s
    # 4 s more at 1 kHz: a pose log (two dicts a step) alone would keep megabytes.
    assert retained[4.5] - retained[0.5] < 100_000, retained


def test_a_recorder_fed_kept_frames_writes_the_same_log_as_one_fed_live(tmp_path):
    config = TrialConfig("one-handed", "open-loop", "paper-sim", seed=3)
    live = tmp_path / "live.mcap"
    record_trial(Trial(config), live)
    trial = Trial(config)
    frames = list(trial.frames())  # all kept first: only snapshots can be recorded afterwards
    later = tmp_path / "later.mcap"
    recorder = TrialRecorder(trial.setup, later)
    for f in frames:
        recorder.frame(f)
    recorder.finish(trial.result)
    assert later.read_bytes() == live.read_bytes()
