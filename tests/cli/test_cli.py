"""The command line as a user types it."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from paperviz.cli import app

runner = CliRunner()


def test_demo_prints_the_shape_sequence_and_no_crease_for_the_staged_scenario():
    result = runner.invoke(app, ["demo"])
    assert result.exit_code == 0, result.output
    assert "D → B → C → A" in result.output
    assert "no crease" in result.output


def test_demo_reports_the_crease_of_the_direct_scenario():
    result = runner.invoke(app, ["demo", "--scenario", "direct", "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.output.strip().splitlines()[-1])
    assert out["crease"] is True and out["creases"]
    assert out["shape_sequence"][0] == "D"


def test_demo_with_an_unknown_scenario_fails_with_one_line_naming_the_choices():
    result = runner.invoke(app, ["demo", "--scenario", "sideways"])
    assert result.exit_code == 2
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("error: --scenario sideways: must be one of")
    assert "staged" in line and "swing-fast" in line
    assert "Traceback" not in result.output
