"""What a real rig varies, each doing what it says: the hand's latency, the sheet's curl, the
exposure's motion blur, the swing's repeatability; and a switch off its moment is called
early or late, against the moment the edge really went straight."""

from __future__ import annotations

from dataclasses import replace
from itertools import islice

import cv2
import numpy as np
import pytest

from paperviz.control import operations
from paperviz.control.scripted import scenario_spec
from paperviz.errors import InvalidParameter
from paperviz.hand.drive import CommandDelay, OneHandDrive, TwoHandDrive
from paperviz.hand.grip import TwoHandPads
from paperviz.hand.rig import rig_preset
from paperviz.paper.pinned import GripControl
from paperviz.paper.model import build_model
from paperviz.paper.solver import step
from paperviz.paper.spec import paper_preset
from paperviz.paper.state import SheetState
from paperviz.sim.config import TrialConfig
from paperviz.sim.assembly import curled_rest_angles
from paperviz.sim.run import run_trial
from paperviz.sim.trial import Trial
from paperviz.vision.camera import camera_preset
from paperviz.vision.markers import MARKER_PRESETS
from paperviz.vision.render import FrameRenderer, exposure_samples

DT = 0.001


# -- latency


def ramp(seconds: float, rate: float) -> list[dict]:
    """Commands of a pitch ramp that starts after 10 ms, one per ms (and the one after)."""
    return [{"pitch_rad": max(0.0, (k - 10) * DT * rate), "push_m": 0.0} for k in range(int(seconds / DT) + 1)]


def pitches(drive, commands: list[dict]) -> np.ndarray:
    return np.array([drive.step(a, b, DT)["pitch_rad"] for a, b in zip(commands, commands[1:])])


@pytest.mark.parametrize("latency_ms", [3, 2.5])
def test_a_latency_delays_the_reached_pose_by_that_much(latency_ms):
    rig = rig_preset("one-handed", paper_preset("A4").rotated())
    commands = ramp(0.2, 2.0)
    now = pitches(OneHandDrive(rig), commands)
    late = pitches(OneHandDrive(rig, latency_s=latency_ms * 1e-3), commands)
    k = int(latency_ms)
    if latency_ms == k:  # a whole number of servo periods: the same motion, k periods later
        np.testing.assert_array_equal(late[k:], now[:-k])
        np.testing.assert_array_equal(late[:k], 0.0)
    else:  # between two periods: between the two shifted motions, halfway for a ramp
        np.testing.assert_allclose(late[k + 1:], 0.5 * (now[:-k - 1] + now[1:-k]), atol=2e-5)
    assert np.abs(late - now).max() > 1e-3  # and the latency did delay it


def test_a_two_handed_drive_answers_late_too():
    spec = paper_preset("A4")
    pads = TwoHandPads.on(build_model(spec), 2, 3)
    commands = [{"inward_m": 0.02 if k >= 5 else 0.0} for k in range(101)]
    runs = []
    for latency in (0.0, 0.004):
        drive = TwoHandDrive(rig_preset("two-handed", spec), pads.column_m, latency_s=latency)
        runs.append(np.array([drive.step(a, b, DT)["inward_m"][0] for a, b in zip(commands, commands[1:])]))
    np.testing.assert_array_equal(runs[1][4:], runs[0][:-4])


def test_no_latency_passes_the_commands_through_and_a_bad_one_is_refused():
    delay = CommandDelay(0.0)
    a, b = {"pitch_rad": 0.1}, {"pitch_rad": 0.2}
    assert delay.pair(a, b, DT) == (a, b)
    for bad in (-0.001, float("nan"), float("inf"), True):
        with pytest.raises(InvalidParameter):
            CommandDelay(bad)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameter, match="servo_latency_s"):
        TrialConfig(servo_latency_s=0.2)


# -- curl


def settled(spec, curvature: float, axis: str, steps: int = 1000) -> np.ndarray:
    """A free sheet without gravity whose hinges rest curled, after `steps` ms."""
    model = build_model(spec)
    state = SheetState.rest(model)
    state.hinge_rest_angle[:] = curled_rest_angles(model, curvature, axis)
    for _ in range(steps):
        step(model, state, state, GripControl.free())
    return model, state.particle_q


def circle_curvature(s: np.ndarray, z: np.ndarray) -> float:
    """Signed curvature of the circle through points (s, z): + when its centre is above them."""
    a = np.c_[s, z, np.ones_like(s)]
    c = np.linalg.lstsq(a, s * s + z * z, rcond=None)[0]
    r = np.sqrt(c[2] + c[0] ** 2 / 4 + c[1] ** 2 / 4)
    return (1.0 if c[1] / 2 > z.mean() else -1.0) / r


@pytest.mark.parametrize("curvature, axis", [(2.0, "beta"), (-0.5, "alpha")])
def test_a_curled_sheet_rests_curled_to_the_stated_curvature(curvature, axis):
    spec = TrialConfig(paper="A5").spec().with_(gravity_m_s2=0.0)
    model, q = settled(spec, curvature, axis)
    nx, ny = model.nx, model.ny
    across = np.arange(ny) * nx + nx // 2 if axis == "beta" else (ny // 2) * nx + np.arange(nx)  # along the curl
    along = (ny // 2) * nx + np.arange(nx) if axis == "beta" else np.arange(ny) * nx + nx // 2  # along its axis
    j = 1 if axis == "beta" else 0
    assert circle_curvature(q[across, j], q[across, 2]) == pytest.approx(curvature, rel=0.03)
    assert np.ptp(q[along, 2]) < 1e-4  # a cylinder: straight along its axis


def test_a_trial_curls_its_sheet_only_when_asked():
    plain = Trial(TrialConfig("one-handed", "open-loop", "A5"))
    assert not plain.state.hinge_rest_angle.any()  # the nominal sheet is flat, as before
    curled = Trial(TrialConfig("one-handed", "open-loop", "A5", curl_per_m=-0.6, curl_axis="alpha"))
    np.testing.assert_array_equal(curled.state.hinge_rest_angle, curled_rest_angles(curled.model, -0.6, "alpha"))
    with pytest.raises(InvalidParameter, match="curl_axis"):
        TrialConfig(curl_axis="gamma")  # type: ignore[arg-type]


# -- motion blur


@pytest.fixture(scope="module")
def scene():
    model = build_model(scenario_spec())
    return model, FrameRenderer(model, camera_preset("two-handed"), MARKER_PRESETS["two-handed"])


def dot_extents(frame: np.ndarray) -> list[tuple[int, int]]:
    """(width, height) in pixels of every dot's blob: what a dot darkened on the paper."""
    paper = int(np.median(frame[frame > 100]))
    n, _, stats, _ = cv2.connectedComponentsWithStats((frame < paper - 15).astype(np.uint8), connectivity=8)
    return [(int(w), int(h)) for _, _, w, h, area in stats[1:] if area < 2000]


def test_an_exposure_is_sampled_at_the_middles_of_its_parts_between_the_physics_steps():
    past = [np.full((1, 3), float(k)) for k in range(4)]  # newest first: 0 at the frame, 1 a step before
    qs = exposure_samples(past, DT, 0.002, sample_s=0.0005)
    np.testing.assert_allclose([q[0, 0] for q in qs], [1.75, 1.25, 0.75, 0.25])
    assert exposure_samples(past, DT, 0.0)[0] is past[0]
    assert [q[0, 0] for q in exposure_samples(past[:2], DT, 0.004, sample_s=0.001)] == [1.0, 1.0, 1.0, 0.5]


def test_blur_smears_a_moving_dot_along_its_motion_and_leaves_a_still_one_unchanged(scene):
    model, renderer = scene
    q = model.particle_q_rest
    moving = [q + [0.004 * k, 0.0, 0.0] for k in range(3)]  # 4 mm per ms along x, newest first
    sharp = renderer.render(q)
    blurred = renderer.render_exposure(exposure_samples(moving, DT, 0.002))
    still = renderer.render_exposure(exposure_samples([q, q, q], DT, 0.002))
    np.testing.assert_array_equal(still, sharp)
    before, after = sorted(dot_extents(sharp)), sorted(dot_extents(blurred))
    assert len(before) == len(after) == 8
    uv = camera_preset("two-handed").project(np.array([[0.0, 0.0, 0.0], [0.007, 0.0, 0.0]]))[0]
    du, dv = np.abs(uv[1] - uv[0])  # pixels the sheet moves over the 4 samples' span (7 of the 8 mm)
    assert du > 3 * dv
    # Each dot (paired by size: perspective orders them alike) grows along the motion, mostly
    # along u, by most of it, and across it by no more than the motion's v part.
    for (w0, h0), (w1, h1) in zip(before, after):
        assert w1 - w0 >= 0.6 * du and h1 - h0 <= dv + 2, ((w0, h0), (w1, h1), (du, dv))


def test_a_trial_with_an_exposure_blurs_its_frames_not_its_physics(monkeypatch):
    exposures = []
    real = FrameRenderer.render_exposure

    def spy(self, qs, occluders=(), out=None):
        exposures.append(len(qs))
        return real(self, qs, occluders, out)

    monkeypatch.setattr(FrameRenderer, "render_exposure", spy)
    runs = {}
    for exposure in (0.0, 0.002):
        t = Trial(TrialConfig("one-handed", "vision", "paper-sim", exposure_s=exposure))
        runs[exposure] = [(f.particle_q, f.frame) for f in islice(t.frames(), 600)]
    assert exposures == [4] * 600  # 4 scenes per frame for 2 ms (one per 0.5 ms), none without exposure
    sharp, blurred = runs[0.0], runs[0.002]
    assert all(np.array_equal(a[0], b[0]) for a, b in zip(sharp, blurred))  # the same sheet, seen blurred
    moved = [np.abs(a[1].astype(int) - b[1]).max() for a, b in zip(sharp[300:], blurred[300:])]  # the swing
    assert max(moved) > 60
    with pytest.raises(InvalidParameter, match="exposure_s"):
        TrialConfig(exposure_s=0.003)  # longer than a frame at 500 frames/s


# -- the swing's repeatability


def test_the_swing_time_factor_scales_the_moves_into_a_straight_edge_only():
    config = TrialConfig("one-handed", "open-loop", "A4", swing_time_factor=1.02)
    nominal = operations.one_handed(config.spec())
    timed = config.timed(nominal)
    for a, b in zip(nominal.phases, timed.phases):
        assert b.ramp_s == pytest.approx(a.ramp_s * (1.02 if a.exit.kind == "straight" else 1.0))
        assert b.exit == a.exit  # the fixed timing stays what it was tuned to
    assert TrialConfig().timed(nominal) is nominal
    assert Trial(config).program.phase("swing-down").ramp_s == pytest.approx(1.02 * nominal.phase("swing-down").ramp_s)


# -- early and late


def tuned(scenario: str, paper: str = "A4"):
    """program(spec, shifted, offset_s): the operation with every straight exit's fixed time
    set to when the nominal vision trial switched it (so open loop repeats that trial), and
    the one named `shifted` moved by offset_s."""
    vision = run_trial(TrialConfig(scenario, "vision", paper))
    starts = {s.phase: prev.time_s for prev, s in zip(vision.switches, vision.switches[1:])}
    elapsed = {name: t["time_s"] - starts[t["phase"]] for name, t in vision.triggers.items()}

    def program(spec, shifted: str, offset_s: float):
        p = operations.operation(scenario, spec)
        phases = []
        for ph in p.phases:
            if ph.exit.kind == "straight":
                name = ph.exit.trigger or ph.name
                fixed = elapsed[name] + (offset_s if name == shifted else 0.0)
                ph = replace(ph, exit=replace(ph.exit, fallback_s=max(0.0, fixed)))
            phases.append(ph)
        return replace(p, phases=tuple(phases))
    return program


@pytest.fixture(scope="module")
def two_hands():
    return tuned("two-handed")


def test_a_switch_forced_too_early_fails_early_against_when_the_edge_would_have_gone_straight(two_hands):
    # Two hands re-curve 45 ms before the camera did: α never goes straight, the sheet stays B.
    config = TrialConfig("two-handed", "open-loop", "A4")
    r = run_trial(config, program=two_hands(config.spec(), "t2", -0.045))
    assert not r.success and r.failure == "early", r.to_dict()
    assert r.switch_errors_s["t2"] < -0.03 and r.switch_timing["t2"] == "early"
    assert all(v == "on time" for k, v in r.switch_timing.items() if k != "t2")
    assert "t2 came early" in r.note
    assert r.to_dict()["switch_errors_s"]["t2"] == round(r.switch_errors_s["t2"], 4)


def test_a_switch_forced_too_late_fails_late(two_hands):
    config = TrialConfig("two-handed", "open-loop", "A4")
    r = run_trial(config, program=two_hands(config.spec(), "t2", 0.05))
    assert not r.success and r.failure in ("late", "crease", "slip"), r.to_dict()
    assert r.switch_errors_s["t2"] > 0.0 and r.switch_timing["t2"] == "late"
    assert "t2 came late" in r.note


def test_the_fixed_times_of_the_nominal_vision_trial_switch_on_time(two_hands):
    config = TrialConfig("two-handed", "open-loop", "A4")
    t = Trial(config, two_hands(config.spec(), "t2", 0.0))
    r = t.run()
    assert r.success and set(r.switch_timing.values()) == {"on time"}, r.to_dict()
    lo, hi = t.timing_window_s(r.triggers["t2"]["phase"])
    assert lo <= r.switch_errors_s["t2"] <= hi
    assert hi - lo == pytest.approx(2 * 2 / 500)  # two frames either way


def test_a_crease_from_an_early_switch_stays_a_crease_and_says_the_switch_was_early():
    # One hand pushes at once, on a sheet still drooping from the swing. The truth is when the
    # edge would have gone straight had the swing gone on.
    config = TrialConfig("one-handed", "open-loop", "A4")
    p = operations.one_handed(config.spec())
    early = replace(p, phases=tuple(replace(ph, exit=replace(ph.exit, fallback_s=0.0)) if ph.exit.kind == "straight"
                                    else ph for ph in p.phases))
    r = run_trial(config, program=early)
    assert not r.success and r.switch_timing == {"t": "early"} and r.switch_errors_s["t"] < -0.05
    assert r.failure in ("crease", "early") and "came early" in r.note
    if r.failure == "crease":
        assert "creased" in r.note
