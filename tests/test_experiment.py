"""The success-rate experiment: deterministic draws, both modes on the same sheet, honest intervals."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from paperviz.cli import app
from paperviz.experiment import MODES, draws, summarise, wilson_interval, Outcome


def test_the_same_seed_draws_the_same_trials_and_another_seed_does_not():
    assert draws(10, 0) == draws(10, 0)
    assert draws(10, 0) != draws(10, 1)
    d = draws(200, 3)
    assert {x.paper for x in d} == {"A4", "A5", "B5", "Letter"}
    assert {x.orientation for x in d} == {"short", "long"}
    assert all(0.7 <= x.stiffness_factor <= 1.3 for x in d)
    assert any(x.occlusion for x in d) and not all(x.occlusion for x in d)


def test_wilson_interval_matches_known_values():
    lo, hi = wilson_interval(27, 30)  # the seed paper's 90 %
    assert lo == pytest.approx(0.744, abs=0.002) and hi == pytest.approx(0.965, abs=0.002)
    assert wilson_interval(0, 10)[0] == pytest.approx(0.0, abs=1e-12)
    assert wilson_interval(10, 10)[1] == pytest.approx(1.0, abs=1e-12)


def test_summary_counts_failures_and_rates_per_paper():
    d = draws(4, 0)
    outs = [Outcome(d[0], "vision", True, None), Outcome(d[1], "vision", False, "crease"),
            Outcome(d[0], "open-loop", False, "wrong-final-shape"), Outcome(d[1], "open-loop", False, "crease")]
    s = summarise(outs)
    assert s["vision"]["success_rate"] == 0.5 and s["vision"]["trials"] == 2
    assert s["vision"]["failures"] == {"crease": 1}
    assert s["open-loop"]["failures"] == {"wrong-final-shape": 1, "crease": 1}
    assert set(s) == set(MODES)


def test_experiment_json_runs_both_modes_on_the_same_draws_and_is_deterministic(tmp_path):
    args = ["experiment", "--trials", "2", "--seed", "5", "--json", "--workers", "2", "--plot", str(tmp_path / "c.png")]
    first = CliRunner().invoke(app, args)
    assert first.exit_code == 0, first.output
    a = json.loads(first.output.strip().splitlines()[-1])
    for mode in MODES:
        m = a[mode]
        assert m["trials"] == 2 and 0.0 <= m["success_rate"] <= 1.0
        assert m["ci95"][0] <= m["success_rate"] <= m["ci95"][1]
        assert set(m) >= {"success_rate", "ci95", "trials", "failures", "by_paper"}
    assert (tmp_path / "c.png").stat().st_size > 5000
    second = CliRunner().invoke(app, args)
    assert json.loads(second.output.strip().splitlines()[-1]) == a
