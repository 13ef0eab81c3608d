"""`paperviz run`: every RunOptions field is an option, a sample recording can be re-created
from the command line, and a recorded trial says where its log is."""

from __future__ import annotations

import json
import re
from pathlib import Path

from typer.testing import CliRunner

from paperviz.cli import app
from paperviz.log.reader import LogReader
from paperviz.sim.options import RunOptions
from paperviz.sim.config import TrialConfig

runner = CliRunner()
REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "sessions" / "one-handed-A4-open-loop.mcap"  # A4 gripped by its short edge


def last_json(result) -> dict:
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout.strip().splitlines()[-1])


def outcome(path: Path) -> dict:
    (message,) = LogReader(path).messages("/trial/outcome")
    return message.data


def test_run_has_an_option_for_every_field_by_its_kebab_name():
    help_text = runner.invoke(app, ["run", "--help"]).stdout
    options = set(re.findall(r"^\s+(--[a-z-]+)", help_text, flags=re.M))
    assert options == {"--" + f.replace("_", "-") for f in RunOptions.model_fields} | {"--json", "--record", "--expect", "--help"}


def test_the_short_edge_sample_is_re_created_from_the_command_line():
    config = json.loads(LogReader(SAMPLE).summary().metadata["config"])
    assert config["orientation"] == "short"  # the option `run` did not have
    args = ["run", "--json"]
    for name, value in config.items():
        if value is not None:
            args += ["--" + name.replace("_", "-"), *(map(str, value) if isinstance(value, list) else [str(value)])]
    got = last_json(runner.invoke(app, args))
    sample = outcome(SAMPLE)
    assert {k: got["config"][k] for k in config} == config
    assert all(got["config"][k] == getattr(TrialConfig(), k) for k in set(got["config"]) - set(config))  # newer
    assert got["shape_sequence"] == sample["shape_sequence"] and sample["shape_sequence"][-1] == "D"
    assert got["shape_sequence"][0] == "D"  # the set-up's flat sheet is not a shape of the trial
    assert got["trigger_times"] == sample["trigger_times"]
    assert (got["success"], got["failure"]) == (False, "wrong-final-shape")


def test_run_json_with_record_says_where_the_log_is(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = ["run", "--paper", "paper-sim", "--trigger", "open-loop", "--noise-sigma", "2", "--occlusion", "1.3",
            "0.1", "--json", "--record", "trial.mcap"]
    got = last_json(runner.invoke(app, args))
    log = Path(got["log"])
    assert log.is_absolute() and log == tmp_path / "trial.mcap"  # absolute, whatever was typed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trial.mcap"]  # no .partial left
    recorded = outcome(log)
    assert recorded["shape_sequence"] == got["shape_sequence"] and recorded["success"] == got["success"]
    config = json.loads(LogReader(log).summary().metadata["config"])
    assert config["noise_sigma"] == 2.0 and config["occlusion"] == [1.3, 0.1] == got["config"]["occlusion"]



def test_docs_cli_lists_every_subcommand_and_run_option():
    from typer.main import get_command

    text = (REPO / "docs" / "cli.md").read_text()
    for name in get_command(app).commands:
        assert f"**`{name}" in text, name
    for field in RunOptions.model_fields:
        assert f"| `--{field.replace('_', '-')}" in text and f"| `{field}` |" in text, field
