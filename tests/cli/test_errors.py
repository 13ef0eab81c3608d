"""Mistakes on the command line: one `error:` line naming the option, the same exit code for
the same kind of mistake in every subcommand, said before any trial runs, nothing left behind."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from paperviz.cli import app
from paperviz.cli.common import FAILED_EXIT, USAGE_EXIT

runner = CliRunner()


@pytest.fixture
def no_work(monkeypatch):
    """Any trial, scripted scenario or experiment that starts fails the test: the errors
    under test must come before the work."""
    def ran(*args, **kwargs):
        raise AssertionError("the work started before the error was found")

    import paperviz.control.scripted
    import paperviz.studies.experiment
    import paperviz.sim.run

    monkeypatch.setattr(paperviz.sim.run, "make_trial", ran)
    monkeypatch.setattr(paperviz.studies.experiment, "run_experiment", ran)
    monkeypatch.setattr(paperviz.control.scripted, "run_two_hand", ran)
    monkeypatch.setattr(paperviz.control.scripted, "run_one_hand", ran)


def one_error_line(result, code: int, *words: str) -> str:
    assert result.exit_code == code, result.output
    assert "Traceback" not in result.output and not isinstance(result.exception, AssertionError)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert result.stdout == ""
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize("args, words", [
    (["demo", "--seed", "-1"], ["--seed -1", "from 0 to 2147483647"]),
    (["run", "--seed", "-1"], ["--seed -1", "from 0 to 2147483647"]),
    (["experiment", "--seed", "-1"], ["--seed -1", "from 0 to 2147483647"]),
    (["experiment", "--workers", "-1"], ["--workers -1", "≥ 0"]),
    (["experiment", "--workers", "many"], ["--workers"]),
    (["experiment", "--trials", "0"], ["--trials"]),
    (["experiment", "--plot", "chart.xyz"], ["--plot chart.xyz", ".png", ".pdf"]),
    (["experiment", "--plot", "chart"], ["--plot chart", ".png"]),
    (["demo", "--scenario", "sideways"], ["--scenario sideways", "staged", "swing-fast"]),
    (["run", "--scenario", "three-handed"], ["--scenario three-handed", "'two-handed'"]),
    (["run", "--trigger", "psychic"], ["--trigger psychic", "'open-loop'"]),
    (["run", "--paper", "A3"], ["--paper A3", "'Letter'"]),
    (["run", "--fps", "20"], ["--fps 20", "from 50 to 1000 frames/s"]),
    (["run", "--fps", "fast"], ["--fps fast", "a number"]),
    (["run", "--noise-sigma", "-1"], ["--noise-sigma -1", "from 0 to 50"]),
    (["run", "--stiffness-factor", "0"], ["--stiffness-factor 0", "from 0.1 to 10"]),
    (["run", "--orientation", "diagonal"], ["--orientation diagonal", "'short', 'long'"]),
    (["run", "--grip-offset-m", "0.2"], ["--grip-offset-m 0.2", "from -0.05 to 0.05 m"]),
    (["run", "--occlusion", "1.3", "0"], ["--occlusion 1.3 0", "duration_s > 0"]),
    (["run", "--occluded-marker", "4"], ["--occluded-marker 4", "from 0 to 3"]),
    (["run", "--record", "trial.txt"], ["--record trial.txt", ".mcap"]),
    (["run", "--colour", "red"], ["--colour"]),  # typer's own usage errors end the same way
    (["run", "--occlusion", "1.3"], ["--occlusion"]),
    (["inspect"], ["missing argument 'file'"]),
    (["convert", "bag.mcap", "out.mcap", "--scenario", "sideways"], ["--scenario sideways", "'two-handed'"]),
    (["convert", "bag.mcap", "out.mcap", "--paper", "A3"], ["--paper A3", "'A4'"]),
])
def test_a_bad_option_value_exits_2_with_one_line_naming_it(no_work, args, words):
    one_error_line(runner.invoke(app, args), USAGE_EXIT, *words)


def test_every_bad_run_option_gets_its_own_line(no_work):
    result = runner.invoke(app, ["run", "--seed", "-1", "--fps", "20", "--paper", "A3"])
    assert result.exit_code == USAGE_EXIT
    lines = result.stderr.strip().splitlines()
    assert [line.split()[1] for line in lines] == ["--paper", "--seed", "--fps"]
    assert all(line.startswith("error: ") for line in lines) and "Traceback" not in result.output


def test_a_record_path_that_is_a_folder_fails_before_the_trial_and_leaves_nothing(no_work, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d.mcap").mkdir()
    line = one_error_line(runner.invoke(app, ["run", "--record", "d.mcap"]), FAILED_EXIT, "--record", "d.mcap",
                          "is a folder")
    assert "d.mcap" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.mcap"] and not any((tmp_path / "d.mcap").iterdir())


def test_a_record_path_in_a_missing_folder_fails_before_the_trial_and_creates_nothing(no_work, tmp_path):
    target = tmp_path / "nowhere" / "trial.mcap"
    one_error_line(runner.invoke(app, ["run", "--record", str(target)]), FAILED_EXIT, "--record", str(target),
                   "folder does not exist")
    assert list(tmp_path.iterdir()) == []


def test_the_log_writer_refuses_a_folder_before_it_creates_a_file(tmp_path):
    from paperviz.log.errors import LogError
    from paperviz.log.writer import LogWriter

    (tmp_path / "d.mcap").mkdir()
    with pytest.raises(LogError, match="is a folder"):
        LogWriter(tmp_path / "d.mcap", {})
    (tmp_path / "e.mcap.partial").mkdir()
    with pytest.raises(LogError, match="is a folder"):
        LogWriter(tmp_path / "e.mcap", {})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.mcap", "e.mcap.partial"]


def test_a_chart_into_a_missing_folder_fails_before_any_trial(no_work, tmp_path):
    target = tmp_path / "nowhere" / "chart.png"
    one_error_line(runner.invoke(app, ["experiment", "--trials", "2", "--plot", str(target)]), FAILED_EXIT,
                   "--plot", str(target), "folder does not exist")
    assert list(tmp_path.iterdir()) == []


def test_a_chart_path_that_is_a_folder_fails_before_any_trial(no_work, tmp_path):
    (tmp_path / "chart.png").mkdir()
    one_error_line(runner.invoke(app, ["experiment", "--plot", str(tmp_path / "chart.png")]), FAILED_EXIT,
                   "--plot", "is a folder")


@pytest.mark.parametrize("args, words", [
    (["inspect", "missing.mcap"], ["missing.mcap"]),
    (["convert", "missing.mcap", "out.mcap"], ["missing.mcap"]),
])
def test_an_input_that_cannot_be_read_exits_1(no_work, tmp_path, monkeypatch, args, words):
    monkeypatch.chdir(tmp_path)
    one_error_line(runner.invoke(app, args), FAILED_EXIT, *words)
    assert list(tmp_path.iterdir()) == []


def test_an_output_that_cannot_be_written_exits_1_in_convert_too(no_work, tmp_path):
    bag = tmp_path / "bag.mcap"
    bag.write_bytes(b"")
    out = tmp_path / "nowhere" / "out.mcap"
    one_error_line(runner.invoke(app, ["convert", str(bag), str(out)]), FAILED_EXIT, str(out))
