"""What the command line prints: plain flags in --help, and rich output into a pipe or a file
at its full width (no table cut to 80 columns, no line wrapped)."""

from __future__ import annotations

import io
import re
import shutil
from pathlib import Path

import pytest
from rich.table import Table
from typer.testing import CliRunner

from paperviz.cli import app
from paperviz.cli.common import stdout_console

runner = CliRunner()
REPO = Path(__file__).resolve().parents[2]
COMMANDS = ["validate", "demo", "run", "inspect", "experiment", "convert"]


@pytest.mark.parametrize("command", COMMANDS)
def test_boolean_flags_show_as_plain_flags_in_help(command):
    result = runner.invoke(app, [command, "--help"])
    assert result.exit_code == 0, result.output
    text = result.stdout
    for noise in ("--no-json", "<bool>", "BOOLEAN", "--no-skip-undecodable", "--no-help"):
        assert noise not in text
    for flag in ("--json", "--skip-undecodable", "--help"):
        if flag in text:
            assert re.search(rf"^\s+{flag}\s{{2,}}\S", text, flags=re.M), f"{flag} takes no value:\n{text}"


def test_a_meaningful_negative_flag_stays():
    text = runner.invoke(app, ["inspect", "--help"]).stdout
    assert "--decode / --no-decode" in text


def test_a_table_into_a_file_is_as_wide_as_its_content():
    out = io.StringIO()
    console = stdout_console(out)
    assert not console.is_terminal
    table = Table(title="wide")
    cell = "/a/long/path/" + "x" * 150 + ".mcap"
    for col in ("topic", "path", "messages"):
        table.add_column(col)
    table.add_row("/camera/image", cell, "1234")
    console.print(table)
    console.print("a line of text " * 12)
    text = out.getvalue()
    row = next(line for line in text.splitlines() if "/camera/image" in line)
    assert cell in row and "1234" in row and len(row) > 80  # one row, nothing cut or folded
    assert "…" not in text
    assert ("a line of text " * 12).strip() in text


def test_inspect_into_a_pipe_prints_a_long_path_whole(tmp_path):
    folder = tmp_path / ("a-folder-with-a-long-name-" * 4)
    folder.mkdir()
    log = folder / "one-handed-A4-open-loop.mcap"
    shutil.copy(REPO / "sessions" / log.name, log)
    result = runner.invoke(app, ["inspect", str(log)])
    assert result.exit_code == 0, result.output
    title = result.stdout.splitlines()[0]
    assert str(log) in title and "paperviz log" in title
    assert any(line.lstrip().startswith("config: {") and line.rstrip().endswith("}") for line in result.stdout.splitlines())
