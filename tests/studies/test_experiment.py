"""The success-rate experiment: deterministic draws from documented sources, both modes on the
same sheet, honest intervals, and the seed paper's figures beside ours."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import pytest
from typer.testing import CliRunner

from paperviz.studies import experiment as ex
from paperviz.cli import app
from paperviz.studies.experiment import MODES, Outcome, draws, seed_figures, summarise, wilson_interval
from paperviz.sim.config import TrialConfig

DOC = Path(__file__).resolve().parents[2] / "docs" / "experiment.md"


def test_the_same_seed_draws_the_same_trials_and_another_seed_does_not():
    assert draws(10, 0) == draws(10, 0)
    assert draws(10, 0) != draws(10, 1)
    assert draws(10, 0, "two-handed") == draws(10, 0, "two-handed") != draws(10, 0)
    assert draws(5, 0) == draws(10, 0)[:5]  # more trials extend the same stream


def test_the_draws_stay_in_the_documented_ranges_and_vary_every_source():
    d = draws(300, 3)
    assert {x.paper for x in d} == set(ex.PAPERS)
    assert {x.orientation for x in d} == {"short", "long"}
    assert 0.65 < sum(x.orientation == "long" for x in d) / len(d) < 0.85
    lo, hi = ex.STIFFNESS_RANGE
    assert all(lo <= x.stiffness_factor <= hi for x in d)
    assert all(abs(x.grip_offset_m) <= ex.GRIP_OFFSET_M for x in d)
    assert all(ex.NOISE_SIGMA_RANGE[0] <= x.noise_sigma <= ex.NOISE_SIGMA_RANGE[1] for x in d)
    assert all(ex.LATENCY_RANGE_S[0] <= x.servo_latency_s <= ex.LATENCY_RANGE_S[1] for x in d)
    assert all(ex.SWING_TIME_RANGE[0] <= x.swing_time_factor <= ex.SWING_TIME_RANGE[1] for x in d)
    assert all(x.exposure_s == ex.EXPOSURE_S for x in d)
    for x in d:  # curl: a lift of at most CURL_LIFT_M over the sheet's length along the curl
        spec = x.config("vision").spec()
        length = spec.size_y_m if x.curl_axis == "beta" else spec.size_x_m
        assert abs(x.curl_per_m) <= 8 * ex.CURL_LIFT_M / length ** 2 + 1e-12
    assert {x.curl_axis for x in d} == {"alpha", "beta"}
    assert min(x.curl_per_m for x in d) < 0 < max(x.curl_per_m for x in d)
    hidden = [x for x in d if x.occlusion]
    assert 0.05 < len(hidden) / len(d) < 0.16  # OCCLUSION_CHANCE = 10 %
    (start,) = ex.occlusion_windows("one-handed")  # the swing-down's nominal start
    for x in hidden:
        assert start + ex.OCCLUSION_START_S[0] <= x.occlusion[0] <= start + ex.OCCLUSION_START_S[1]
        assert ex.OCCLUSION_DURATION_S[0] <= x.occlusion[1] <= ex.OCCLUSION_DURATION_S[1]
    for x in d[:5]:  # every draw is a valid trial in both modes
        for mode in MODES:
            assert isinstance(x.config(mode), TrialConfig) and x.config(mode).trigger == mode


def test_two_handed_draws_hold_the_sheet_as_the_seed_did_and_hide_the_t2_edge_during_the_pull():
    d = draws(200, 1, "two-handed")
    assert {x.operation for x in d} == {"two-handed"} and {x.orientation for x in d} == {"short"}
    starts = ex.occlusion_windows("two-handed")
    assert starts  # the pull, waiting for α (the first tracked edge, whose dot a finger hides)
    for x in d:
        if x.occlusion:
            assert any(s + 0.05 <= x.occlusion[0] <= s + 0.2 for s in starts)


def test_every_source_of_the_draws_is_in_the_documented_table():
    text = DOC.read_text()
    table = "\n".join(line for line in text.splitlines() if line.startswith("|"))

    def num(v: float) -> str:
        return f"{v:g}"

    expected = [
        f"{num(ex.STIFFNESS_RANGE[0])}–{num(ex.STIFFNESS_RANGE[1])}",
        f"±{num(ex.GRIP_OFFSET_M * 1e3)} mm",
        f"{num(ex.NOISE_SIGMA_RANGE[0])}–{num(ex.NOISE_SIGMA_RANGE[1])}",
        f"{num(ex.LATENCY_RANGE_S[0] * 1e3)}–{num(ex.LATENCY_RANGE_S[1] * 1e3)} ms",
        f"{num(ex.SWING_TIME_RANGE[0])}–{num(ex.SWING_TIME_RANGE[1])}",
        f"{num(ex.CURL_LIFT_M * 1e3)} mm",
        f"{num(ex.EXPOSURE_S * 1e3)} ms",
        f"{round(ex.OCCLUSION_CHANCE * 100):g} %",
        f"{num(ex.OCCLUSION_DURATION_S[0] * 1e3)}–{num(ex.OCCLUSION_DURATION_S[1] * 1e3)} ms",
        f"{round(ex.LONG_EDGE_GRIPPED * 100):g} %",
    ]
    for figure in expected:
        assert figure in table, figure
    for source in ("paper", "stiffness", "grip", "curl", "noise", "finger", "latency", "swing", "exposure"):
        assert re.search(source, table, re.I), source


def test_wilson_interval_matches_known_values():
    lo, hi = wilson_interval(27, 30)  # the seed paper's 90 %
    assert lo == pytest.approx(0.744, abs=0.002) and hi == pytest.approx(0.965, abs=0.002)
    assert wilson_interval(0, 10)[0] == pytest.approx(0.0, abs=1e-12)
    assert wilson_interval(10, 10)[1] == pytest.approx(1.0, abs=1e-12)


def test_the_seed_papers_figures_are_its_own():
    s = seed_figures()
    assert s["trials"] == 30 and s["operation"] == "one-handed"
    assert s["vision"]["success_rate"] == pytest.approx(0.90) and s["vision"]["successes"] == 27
    assert s["open-loop"]["success_rate"] == pytest.approx(0.633, abs=5e-4) and s["open-loop"]["successes"] == 19
    assert s["vision"]["ci95"] == pytest.approx([0.744, 0.965], abs=0.002)
    assert s["open-loop"]["ci95"] == pytest.approx([0.455, 0.781], abs=0.002)


def test_summary_counts_failures_timing_and_rates_per_paper():
    d = draws(4, 0)
    outs = [Outcome(d[0], "vision", True, None, {"t": -0.004}, {"t": "on time"}),
            Outcome(d[1], "vision", False, "crease", {"t": 0.03}, {"t": "late"}),
            Outcome(d[0], "open-loop", False, "wrong-final-shape"),
            Outcome(d[1], "open-loop", False, "early", {"t": -0.05}, {"t": "early"})]
    s = summarise(outs)
    assert s["vision"]["success_rate"] == 0.5 and s["vision"]["trials"] == 2 and s["vision"]["successes"] == 1
    assert s["vision"]["failures"] == {"crease": 1}
    assert s["vision"]["failures_off_time"] == {"late": 1}  # the crease came from a late switch
    assert s["open-loop"]["failures"] == {"wrong-final-shape": 1, "early": 1}
    assert s["open-loop"]["switch_error_ms"]["t"] == [-50.0, -50.0, -50.0]
    assert set(MODES) <= set(s) and s["operation"] == "one-handed"
    assert set(s["operations"]) == {"one-handed"} and s["seed"] == seed_figures()


def test_the_summary_sets_the_draws_with_a_hidden_dot_apart():
    d = [x for x in draws(60, 0) if x.occlusion is not None][:2] + [x for x in draws(60, 0) if x.occlusion is None][:2]
    outs = [Outcome(d[0], "predictive", True, None, predicted_frames=40),
            Outcome(d[1], "predictive", True, None, predicted_frames=30),
            Outcome(d[2], "predictive", False, "crease", predicted_frames=5),
            Outcome(d[3], "predictive", True, None),
            Outcome(d[0], "vision", False, "marker-lost"), Outcome(d[1], "vision", False, "marker-lost")]
    s = summarise(outs)
    assert s["predictive"]["occluded"] == {"trials": 2, "successes": 2}
    assert s["predictive"]["unoccluded"] == {"trials": 2, "successes": 1}
    assert s["predictive"]["predicted_frames"] == 75
    assert s["vision"]["occluded"] == {"trials": 2, "successes": 0} and s["vision"]["failures"] == {"marker-lost": 2}
    assert "predictive" in MODES and "predictive" not in s["seed"]  # the seed paper had no such mode


def run_json(*args: str) -> dict:
    out = CliRunner().invoke(app, ["experiment", "--json", *args])
    assert out.exit_code == 0, out.output
    return json.loads(out.output.strip().splitlines()[-1])


def test_experiment_json_runs_both_modes_on_the_same_draws_and_is_deterministic(tmp_path):
    args = ["--trials", "2", "--seed", "5", "--workers", "2", "--plot", str(tmp_path / "c.png")]
    a = run_json(*args)
    for mode in MODES:
        m = a[mode]
        assert m["trials"] == 2 and 0.0 <= m["success_rate"] <= 1.0
        assert m["ci95"][0] <= m["success_rate"] <= m["ci95"][1]
        assert set(m) >= {"success_rate", "ci95", "trials", "failures", "by_paper", "failures_off_time"}
    assert a["seed"]["vision"]["success_rate"] == 0.9 and a["operations"]["one-handed"]["vision"] == a["vision"]
    assert (tmp_path / "c.png").stat().st_size > 5000
    assert run_json("--trials", "2", "--seed", "5", "--workers", "1") == a  # whatever the workers


def test_the_two_handed_operation_runs_on_its_own_draws():
    a = run_json("--trials", "1", "--seed", "2", "--operation", "two-handed")
    assert a["operation"] == "two-handed" and set(a["operations"]) == {"two-handed"}
    assert a["vision"]["trials"] == 1 and a["seed"]["operation"] == "one-handed"


def test_a_bad_operation_is_refused_before_any_trial():
    out = CliRunner().invoke(app, ["experiment", "--operation", "three-handed"])
    assert out.exit_code == 2 and "--operation" in out.output and "both" in out.output


@pytest.mark.parametrize("operation", ex.OPERATIONS)
def test_the_fixed_timing_is_the_nominal_a4_vision_trials(operation):
    """Open loop switches each straight phase when the vision trigger did on the nominal A4
    trial (within 2 ms), as the seed's fixed timing would have been tuned once."""
    from paperviz.control.operations import operation as program_of
    from paperviz.sim.run import run_trial

    config = TrialConfig(operation, "vision", "A4")  # type: ignore[arg-type]
    r = run_trial(config)
    program = program_of(operation, config.spec())
    starts = {s.phase: prev.time_s for prev, s in zip(r.switches, r.switches[1:])}
    assert r.triggers and all(t["reason"] == "trigger" for t in r.triggers.values())
    for name, t in r.triggers.items():
        elapsed = t["time_s"] - starts[t["phase"]]
        assert program.phase(t["phase"]).exit.fallback_s == pytest.approx(elapsed, abs=0.002), name


def _fake_trials(monkeypatch, verdicts):
    """run_trial replaced: each call takes the next (crease_verdict, success) and records its config."""
    from types import SimpleNamespace

    ran, answers = [], iter(verdicts)

    def fake(config):
        verdict, success = next(answers)
        ran.append(config)
        return SimpleNamespace(crease_verdict=verdict, success=success, failure=None if success else "unresolved",
                               switch_errors_s={}, switch_timing={}, predicted_frames=0)

    monkeypatch.setattr(ex, "run_trial", fake)
    return ran


def test_an_unresolved_trial_is_run_again_on_the_finer_grid_and_that_run_counts(monkeypatch):
    from paperviz.studies.converge import default_substeps

    draw = draws(1, 0)[0]
    physics = {"crease_rule": "yield"}
    ran = _fake_trials(monkeypatch, [("unresolved", False), ("none", True)])
    out = ex._run_one((draw, "vision", physics, True))
    assert out.success and out.refined and out.failure is None
    coarse, fine = ran
    assert coarse == replace(draw.config("vision"), **physics) and coarse.grid_refinement == 1
    assert (fine.grid_refinement, fine.substeps) == (2, 2 * default_substeps(coarse))
    assert fine.crease_rule == "yield" and fine.paper == draw.paper and fine.seed == draw.seed

    ran = _fake_trials(monkeypatch, [("none", True)])
    assert not ex._run_one((draw, "vision", physics, True)).refined and len(ran) == 1  # resolved: one run
    ran = _fake_trials(monkeypatch, [("unresolved", False)])
    out = ex._run_one((draw, "vision", physics, False))
    assert not out.success and not out.refined and len(ran) == 1  # not asked: the verdict stands


def test_the_summary_counts_the_trials_run_again_and_how_they_ended():
    d = draws(3, 0)
    outs = [Outcome(d[0], "vision", True, None, refined=True), Outcome(d[1], "vision", False, "crease", refined=True),
            Outcome(d[2], "vision", True, None)]
    assert summarise(outs)["vision"]["refined"] == {"trials": 2, "successes": 1}


def test_refine_unresolved_reaches_the_experiment_and_its_json(monkeypatch):
    seen = {}

    def fake_run(trials, seed, **kw):
        seen.update(kw)
        return [Outcome(d, mode, True, None) for d in draws(trials, seed) for mode in MODES]

    monkeypatch.setattr(ex, "run_experiment", fake_run)
    a = run_json("--trials", "1", "--refine-unresolved", "--crease-rule", "yield")
    assert seen["refine_unresolved"] is True and a["refine_unresolved"] is True
    assert a["vision"]["refined"] == {"trials": 0, "successes": 0}
    assert run_json("--trials", "1")["refine_unresolved"] is False
