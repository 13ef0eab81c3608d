"""`paperviz run --expect success|failure`: a CI pipeline gates on a trial's outcome. The
result is printed either way; an outcome other than the one expected exits 1 with an
`error:` line saying what the trial did, the expected one exits 0."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from paperviz.cli import app

runner = CliRunner()
SUCCEEDS = ["--trigger", "open-loop"]  # two hands, A4: D → C → B → C → A
FAILS = ["--scenario", "one-handed", "--trigger", "open-loop", "--orientation", "short"]  # ends back in D


def run(args: list[str]):
    result = runner.invoke(app, ["run", "--json", *args])
    return result, json.loads(result.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("trial, outcome", [(SUCCEEDS, "success"), (FAILS, "failure")], ids=["succeeds", "fails"])
def test_the_expected_outcome_exits_0_and_the_other_exits_1(trial, outcome):
    other = "failure" if outcome == "success" else "success"
    met, printed = run([*trial, "--expect", outcome])
    assert printed["success"] is (outcome == "success")  # the trial did what this test takes it to do
    assert met.exit_code == 0, met.output
    assert met.stderr == ""
    missed, again = run([*trial, "--expect", other])
    assert missed.exit_code == 1
    assert again["success"] == printed["success"]  # the result is printed before the exit
    got = "success" if printed["success"] else f"failure ({printed['failure']})"
    assert missed.stderr.strip() == f"error: --expect {other}: the trial ended in {got}"


def test_without_expect_a_failed_trial_is_a_result_and_exits_0():
    result, printed = run(FAILS)
    assert result.exit_code == 0 and printed["success"] is False


def test_a_bad_expect_value_exits_2_before_the_trial():
    result = runner.invoke(app, ["run", "--expect", "maybe"])
    assert result.exit_code == 2
    assert result.stderr.strip() == "error: --expect maybe: must be one of 'success', 'failure'"
    assert result.stdout == ""  # nothing was run
