"""`paperviz fit`: mistakes end before any trial with one `error:` line and the CLI's exit
codes; a real small fit prints its table, or one JSON object, and writes its plot."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

import paperviz.studies.fit.solve
from paperviz.cli import app

runner = CliRunner()
A5 = str(Path(__file__).resolve().parents[2] / "sessions" / "one-handed-A5-vision.mcap")


@pytest.fixture
def no_fit(monkeypatch):
    def boom(*args, **kwargs):
        raise AssertionError("a fit ran")

    monkeypatch.setattr(paperviz.studies.fit.solve, "fit", boom)


@pytest.mark.parametrize("args, start", [
    (["--params", "bending,stiffness"], "error: --params bending,stiffness: must be a comma list of bending, drag, "
                                        "grip_offset, servo_latency, swing_time, curl ('stiffness' is not one)"),
    (["--params", ""], "error: --params '': must be a comma list of bending, drag"),
    (["--params", "drag,drag"], "error: --params drag,drag: must be a comma list of bending, drag"),
    (["--max-iterations", "0"], "error: --max-iterations 0: must be an integer ≥ 1"),
    (["--workers", "-1"], "error: --workers -1: must be an integer ≥ 0"),
    (["--plot", "fit.xyz"], "error: --plot fit.xyz: must be a file name ending in"),
    (["--cluster", "ray:/nowhere"], "error: --cluster: invalid cluster 'ray:/nowhere'"),
])
def test_a_bad_option_exits_2_with_one_line_before_any_trial(no_fit, args, start):
    result = runner.invoke(app, ["fit", A5, *args])
    assert result.exit_code == 2, result.output
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith(start), line
    assert result.stdout == "" and "Traceback" not in result.output


def test_a_file_that_is_not_a_recording_exits_1_naming_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    bad = tmp_path / "notes.mcap"
    bad.write_text("not a recording")
    for path in (bad, tmp_path / "gone.mcap"):
        result = runner.invoke(app, ["fit", str(path)])
        assert result.exit_code == 1, result.output
        (line,) = result.stderr.strip().splitlines()
        assert line.startswith("error: ") and path.name in line, line
        assert "Traceback" not in result.output
    assert not list(tmp_path.glob("*.png"))  # nothing written


def test_a_plot_in_a_missing_folder_exits_1_before_any_trial(no_fit, tmp_path):
    result = runner.invoke(app, ["fit", A5, "--plot", str(tmp_path / "gone" / "fit.png")])
    assert result.exit_code == 1
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("error: --plot ") and "folder does not exist" in line


def test_a_small_fit_prints_one_json_object_and_writes_its_plot(tmp_path):
    plot = tmp_path / "a5.png"
    result = runner.invoke(app, ["fit", A5, "--params", "bending", "--max-iterations", "1", "--no-scan",
                                 "--workers", "1", "--plot", str(plot), "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout.strip().splitlines()[-1])
    assert out["params"] == ["bending"] and out["fields"] == {"bending": "stiffness_factor"}
    assert out["start"] == {"bending": 1.0} and out["values"]["bending"] == pytest.approx(1.0, abs=0.01)
    assert out["after"]["rms_rad"] <= out["before"]["rms_rad"] + 1e-12
    assert set(out) >= {"uncertainty", "evaluations", "iterations", "converged", "config", "switches", "wall_s"}
    assert out["plot"] == str(plot) and plot.stat().st_size > 10_000


def test_the_default_plot_goes_to_the_working_directory_and_the_table_says_so(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["fit", A5, "--params", "bending", "--max-iterations", "1", "--no-scan",
                                 "--workers", "1"])
    assert result.exit_code == 0, result.output
    text = result.stdout
    assert "stiffness_factor" in text and "residual before: RMS bend" in text and "residual after: RMS bend" in text
    assert f"plot: {tmp_path / 'one-handed-A5-vision-fit.png'}" in text
    assert (tmp_path / "one-handed-A5-vision-fit.png").is_file()
