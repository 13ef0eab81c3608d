"""`paperviz window`: bad values end before any trial with one `error:` line; a real small scan."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

import paperviz.studies.window
from paperviz.cli import app
from paperviz.studies.window import Grid, TriggerScan, WindowScan

runner = CliRunner()


@pytest.fixture
def no_trials(monkeypatch):
    def boom(*args, **kwargs):
        raise AssertionError("a trial ran")

    monkeypatch.setattr(paperviz.studies.window, "scan_window", boom)


@pytest.mark.parametrize("args, start", [
    (["--scenario", "sideways"], "error: --scenario sideways: must be one of 'two-handed', 'one-handed'"),
    (["--paper", "A3"], "error: --paper A3: must be one of"),
    (["--orientation", "up"], "error: --orientation up: must be 'short', 'long'"),
    (["--step", "0"], "error: --step 0: must be a number of seconds > 0"),
    (["--step", "-0.01"], "error: --step -0.01: must be a number of seconds > 0"),
    (["--from", "0.02", "--to", "0.01"], "error: --from 0.02: must be less than --to"),
    (["--from", "-0.01", "--to", "-0.01"], "error: --from -0.01: must be less than --to"),
    (["--from", "0.01"], "error: --from 0.01: must be ≤ 0"),
    (["--scenario", "one-handed", "--to", "-0.1"], "error: --to -0.1: must be ≥ 0"),
    (["--from", "-1", "--to", "1", "--step", "0.001"], "error: --step 0.001: must be large enough for at most 401"),
    (["--from", "soon"], "error: --from soon: must be a number of seconds"),
    (["--to", "inf"], "error: --to inf: must be a finite number of seconds"),
    (["--workers", "-1"], "error: --workers -1: must be an integer ≥ 0"),
    (["--plot", "chart.xyz"], "error: --plot chart.xyz: must be a file name ending in"),
    (["--sheet-solver", "magic"], "error: --sheet-solver magic: must be"),
    (["--crease-rule", "never"], "error: --crease-rule never: must be"),
])
def test_a_bad_value_exits_2_with_one_line_before_any_trial(no_trials, args, start):
    result = runner.invoke(app, ["window", *args])
    assert result.exit_code == 2, result.output
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith(start), line
    assert result.stdout == "" and "Traceback" not in result.output


def test_a_plot_in_a_missing_folder_exits_1_before_any_trial(no_trials, tmp_path):
    result = runner.invoke(app, ["window", "--plot", str(tmp_path / "gone" / "w.png")])
    assert result.exit_code == 1
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("error: --plot ") and "folder does not exist" in line


def test_the_human_output_has_a_table_and_the_window_line(monkeypatch):
    t = TriggerScan(trigger="t", phase="swing-down", edge="beta", trigger_s=1.392, elapsed_s=0.191,
                    offsets_s=[-0.02, -0.013, -0.012, 0.0, 0.02, 0.038, 0.039, 0.04],
                    outcomes=["crease", "crease", "success", "success", "success", "success", "slip", "slip"],
                    shapes=[["D", "A"]] * 8, switched_s=[1.372, 1.379, 1.38, 1.392, 1.412, 1.43, 1.431, 1.432],
                    window_s=[-0.012, 0.038], window_ms=50.0, open_ends=[False, False],
                    refined_s=[-0.013, -0.012, 0.038, 0.039])
    scan = WindowScan(scenario="one-handed", paper="A4", orientation="long", grid=Grid(-0.02, 0.04, 0.02),
                      resolution_s=0.001, vision={"success": True, "failure": None, "shape_sequence": ["D", "A"]},
                      switches={"t": t}, trials=9, wall_s=1.0)
    monkeypatch.setattr(paperviz.studies.window, "scan_window", lambda *a, **k: scan)
    result = runner.invoke(app, ["window", "--scenario", "one-handed"])
    assert result.exit_code == 0, result.output
    assert "t: window −12 ms … +38 ms (50 ms wide) around the vision trigger at 1.392 s" in result.stdout
    assert "refined" in result.stdout and "slip" in result.stdout and "D → A" in result.stdout
    out = runner.invoke(app, ["window", "--scenario", "one-handed", "--json"])
    assert json.loads(out.stdout.strip().splitlines()[-1])["window_ms"] == 50.0


def test_a_small_real_scan_prints_one_json_object_and_a_chart(tmp_path):
    chart = tmp_path / "w.png"
    result = runner.invoke(app, ["window", "--scenario", "one-handed", "--paper", "A4", "--from", "-0.02",
                                 "--to", "0.02", "--step", "0.02", "--workers", "2", "--json", "--plot", str(chart)])
    assert result.exit_code == 0, result.output
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 1
    out = json.loads(lines[0])
    assert (out["scenario"], out["paper"], out["orientation"]) == ("one-handed", "A4", "long")
    # the grid, and the points the walk added at the window's edges
    assert {-0.02, 0.0, 0.02} <= set(out["offsets_s"]) and len(out["outcomes"]) == len(out["offsets_s"])
    assert out["outcomes"][out["offsets_s"].index(0.0)] == "success"
    assert out["window_s"][0] <= 0.0 <= out["window_s"][1]
    assert out["window_ms"] == pytest.approx((out["window_s"][1] - out["window_s"][0]) * 1000)
    t = out["switches"]["t"]
    assert t["offsets_s"] == out["offsets_s"] and t["phase"] == "swing-down" and t["edge"] == "beta"
    assert len(t["shapes"]) == len(t["offsets_s"]) and len(t["open_ends"]) == 2 and t["trigger_s"] > 1.0
    assert chart.stat().st_size > 5000


def test_the_physics_options_reach_every_trial_of_the_scan_and_its_json(monkeypatch):
    seen = []
    t = TriggerScan(trigger="t", phase="swing-down", edge="beta", trigger_s=1.332, elapsed_s=0.17,
                    offsets_s=[0.0], outcomes=["success"], shapes=[["D", "C", "E", "A"]], switched_s=[1.332],
                    window_s=[-0.004, 0.06], window_ms=64.0, open_ends=[False, False], refined_s=[])

    def fake_scan(config, grid, **kw):
        seen.append(config)
        return WindowScan(scenario="one-handed", paper="A4", orientation="long", grid=grid, resolution_s=0.001,
                          vision={"success": True, "failure": None, "shape_sequence": ["D", "C", "E", "A"]},
                          switches={"t": t}, trials=1, wall_s=1.0)

    monkeypatch.setattr(paperviz.studies.window, "scan_window", fake_scan)
    out = runner.invoke(app, ["window", "--scenario", "one-handed", "--sheet-solver", "cg", "--air", "pressure",
                              "--crease-rule", "yield", "--fingers", "pads", "--json"])
    assert out.exit_code == 0, out.output
    (config,) = seen
    assert (config.sheet_solver, config.air, config.crease_rule, config.fingers) == ("cg", "pressure", "yield", "pads")
    physics = json.loads(out.stdout.strip().splitlines()[-1])["physics"]
    assert physics == {"air": "pressure", "sheet_solver": "cg", "crease_rule": "yield", "fingers": "pads"}
    runner.invoke(app, ["window", "--scenario", "one-handed", "--json"])
    assert (seen[-1].sheet_solver, seen[-1].air) == ("hinges", "linear")  # today's physics by default
