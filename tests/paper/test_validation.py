"""Cantilever validation against beam theory, and the `paperviz validate` command."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from paperviz.cli import app
from paperviz.paper.spec import bending_rigidity_from_grammage
from paperviz.paper.validation import (
    elastica_tip_deflection,
    euler_bernoulli_tip_deflection,
    run_validation,
)

D_80GSM = bending_rigidity_from_grammage(80.0)  # ≈ 3.2e-4 N·m
LOAD_80GSM = 0.080 * 9.81  # N/m², the strip's own weight


@pytest.fixture(scope="module")
def cases():
    return run_validation()


def test_four_cases_small_and_large_deflection_at_two_grids(cases):
    assert len(cases) == 4
    assert {c.reference_model for c in cases} == {"euler-bernoulli", "elastica"}
    assert len({c.grid for c in cases}) == 2
    assert len({c.name for c in cases}) == 4


def test_simulated_droop_is_within_10_percent_of_theory(cases):
    for c in cases:
        assert c.simulated > 0 and c.reference > 0, c
        assert c.relative_error == pytest.approx(abs(c.simulated - c.reference) / c.reference)
        assert c.relative_error < 0.10, c


def test_elastica_tends_to_euler_bernoulli_for_a_tiny_load():
    load = LOAD_80GSM * 1e-3
    eb = euler_bernoulli_tip_deflection(load, 0.05, D_80GSM)
    assert elastica_tip_deflection(load, 0.05, D_80GSM) == pytest.approx(eb, rel=0.01)


def test_15_cm_strip_droops_well_short_of_euler_bernoulli():
    eb = euler_bernoulli_tip_deflection(LOAD_80GSM, 0.15, D_80GSM)
    elastica = elastica_tip_deflection(LOAD_80GSM, 0.15, D_80GSM)
    assert eb > 0.15  # small-deflection theory puts the tip lower than the strip is long
    assert elastica < 0.8 * eb
    assert elastica < 0.15  # an inextensible strip cannot droop further than its length


def test_validate_command_prints_one_json_object():
    result = CliRunner().invoke(app, ["validate", "--json"])
    assert result.exit_code == 0, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1
    report = json.loads(lines[0])
    assert len(report["cases"]) == 4
    for case in report["cases"]:
        assert {"name", "simulated", "reference", "relative_error"} <= set(case)
        assert case["relative_error"] < 0.10
