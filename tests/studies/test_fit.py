"""paperviz.studies.fit: a recording made with known parameters is fitted back to them; the robot bag
fits; candidates replay the recording's switches exactly; names and files that cannot be
fitted say why."""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from paperviz.errors import InvalidParameter
from paperviz.log.errors import LogError
from paperviz.replay.fit_target import target_of
from paperviz.studies.fit.objective import candidate_for, residuals, simulate
from paperviz.studies.fit.parameters import PARAMETERS, parse_params
from paperviz.studies.fit.solve import fit
from paperviz.studies.fit.target import FitError, first_firing
from paperviz.sim.config import TrialConfig
from paperviz.recording import record_trial
from paperviz.sim.run import make_trial
from paperviz.sim.config import TRIGGER_LEAD_S
from paperviz.vision.trigger import TriggerSettings

SESSIONS = Path(__file__).resolve().parents[2] / "sessions"
ROBOT_BAG = SESSIONS / "robot-one-handed-A4-synthetic.mcap"
TRUTH = {"bending": 1.12, "drag": 1.3}


@pytest.fixture(scope="module")
def pool():
    with ProcessPoolExecutor(max_workers=2) as ex:
        yield ex


@pytest.fixture(scope="module")
def known(tmp_path_factory):
    """One hand on A4 with the vision trigger, stiffer and with more drag than the preset's."""
    path = tmp_path_factory.mktemp("fit") / "known.mcap"
    record_trial(make_trial(TrialConfig("one-handed", "vision", "A4", stiffness_factor=TRUTH["bending"],
                                        drag_factor=TRUTH["drag"])), path)
    return path


def test_params_are_a_comma_list_of_known_names():
    assert parse_params("bending,drag") == ("bending", "drag")
    assert parse_params(" grip_offset , stiffness_factor") == ("grip_offset", "bending")  # a field name is its name
    for bad in ("bending,stiffness", "", "bending,,drag", "drag,drag"):
        with pytest.raises(InvalidParameter) as err:
            parse_params(bad)
        assert "bending, drag, grip_offset, servo_latency, swing_time, curl" in str(err.value)
    for p in PARAMETERS.values():
        assert p.lower <= p.default <= p.upper and p.scale > 0


def test_a_candidate_with_the_recordings_own_parameters_repeats_it_noise_and_all(tmp_path):
    path = tmp_path / "noisy.mcap"
    record_trial(make_trial(TrialConfig("one-handed", "vision", "A5", seed=3, noise_sigma=4.0, stiffness_factor=0.9)), path)
    target = target_of(path)
    (switch,) = target.switches
    assert switch.name == "t" and switch.trigger_s == switch.switch_s  # the vision trigger decided it
    sim = simulate(candidate_for(target, {"bending": 0.9}))
    r, summary = residuals(target, sim)
    assert summary.rms_rad < 1e-9 and summary.missing == 0 and summary.trigger_ms["t"] == pytest.approx(0, abs=1e-6)
    other = residuals(target, simulate(candidate_for(target, {"bending": 1.0})))[1]
    assert other.rms_rad > 0.01  # and the defaults do not


def test_the_trigger_found_in_a_trace_is_the_one_the_trial_switched_on():
    target = target_of(SESSIONS / "one-handed-A4-vision.mcap")
    (s,) = target.switches
    settings = TriggerSettings(lead_s=TRIGGER_LEAD_S["one-handed"])
    assert first_firing(target.time_s, target.bends["beta"], s.start_s, s.start_s + 1.0, settings) == \
        pytest.approx(s.switch_s, abs=1e-9)


def test_a_recording_with_known_parameters_is_fitted_back_within_10_percent(known, pool):
    seen = []
    result = fit(target_of(known), "bending,drag", executor=pool,
                 progress=lambda done, total: seen.append((done, total)))
    for name, truth in TRUTH.items():
        assert result.values[name] == pytest.approx(truth, rel=0.10), result.values
        assert result.uncertainty[name] is not None and result.uncertainty[name] > 0
    assert result.start == {"bending": 1.0, "drag": 1.0}  # from the simulator's defaults, through the scan
    assert result.scanned != result.start
    assert result.after.rms_rad < 0.25 * result.before.rms_rad
    assert abs(result.after.trigger_ms["t"]) <= 4.0  # its trigger within two frames of the recording's
    assert result.converged, result.message
    assert seen[-1][0] == result.evaluations and [d for d, _ in seen] == sorted(d for d, _ in seen)
    assert result.config.stiffness_factor == result.values["bending"] and result.config.scenario == "one-handed"


@pytest.fixture(scope="module")
def robot():
    return target_of(ROBOT_BAG)


def test_the_same_recording_gives_the_same_fit_on_any_executor(robot, pool):
    here = fit(robot, "bending,drag", workers=1, max_iterations=1, scan=False)  # inline, in this process
    there = fit(robot, "bending,drag", executor=pool, max_iterations=1, scan=False)
    assert here.to_dict() | {"wall_s": 0} == there.to_dict() | {"wall_s": 0}


def test_on_ray_the_fit_gives_the_same_figures_as_locally(robot, pool, local_ray):
    from paperviz.studies.executors import RayExecutor, open_executor

    with open_executor("local:2") as ray_pool:
        assert isinstance(ray_pool, RayExecutor)
        on_ray = fit(robot, "bending,drag", executor=ray_pool, max_iterations=1, scan=False)
    local = fit(robot, "bending,drag", executor=pool, max_iterations=1, scan=False)
    assert on_ray.to_dict() | {"wall_s": 0} == local.to_dict() | {"wall_s": 0}


def test_the_shipped_robot_bag_fits_with_finite_values_and_a_residual_no_larger(robot, pool, tmp_path):
    """The raw ROS 2 bag (converted on the way): joints and camera frames, no 3D sheet. Two
    evaluations of the objective keep this cheap; docs/fit.md has the full fit's figures."""
    target = robot
    assert target.source == "hardware" and target.quantity == "seen" and target.edges == ("beta",)
    (s,) = target.switches
    assert 1.350 <= s.switch_s <= 1.362  # the simulated trial it was made from switched at 1.356 s
    result = fit(target, "bending,drag", executor=pool, max_iterations=2, scan=False)
    assert all(math.isfinite(v) for v in result.values.values())
    assert result.after.cost <= result.before.cost and result.after.rms_rad <= result.before.rms_rad + 1e-12
    out = tmp_path / "bag-fit.png"
    from paperviz.studies.figures import plot_fit

    plot_fit(result, out)
    assert out.stat().st_size > 10_000


def test_what_cannot_be_fitted_says_why(tmp_path):
    with pytest.raises(LogError):
        target_of(tmp_path / "gone.mcap")
    bad = tmp_path / "text.mcap"
    bad.write_text("not a recording")
    with pytest.raises(LogError):
        target_of(bad)
    with pytest.raises(InvalidParameter):
        fit(target_of(SESSIONS / "one-handed-A5-vision.mcap"), "stiffness")


def test_a_robots_recording_without_its_operation_cannot_be_fitted(tmp_path):
    from paperviz.log.writer import LogWriter

    path = tmp_path / "bare.mcap"
    with LogWriter(path, metadata={}, source="hardware") as w:
        w.write("/vision/curvature", 1_000_000, {"edges": [], "true_bend": {}, "true_curvature_per_m": {}})
    with pytest.raises(FitError, match="which operation"):
        target_of(path)
    assert np.isfinite(PARAMETERS["drag"].default)
