"""docs/ci.md's example, run as a pipeline would run it: `docs/ci/gate.py` against a real
`paperviz serve` posts the runs of `docs/ci/runs.json`, exits 0 when each ends as expected and
1 when one does not, and keeps every run's result and MCAP log as artifacts."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from paperviz.log.reader import LogReader
from tests.net import Server

ROOT = Path(__file__).resolve().parents[2]
GATE = ROOT / "docs" / "ci" / "gate.py"
RUNS = ROOT / "docs" / "ci" / "runs.json"


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with Server(tmp_path_factory.mktemp("ci-server"), max_simulations=1) as s:
        yield s


def gate(server: Server, runs: Path, artifacts: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(GATE), server.url, str(runs), str(artifacts)], capture_output=True,
                          text=True, timeout=900)


def test_the_documented_runs_pass_the_gate_and_leave_their_logs(server, tmp_path):
    runs = json.loads(RUNS.read_text())["runs"]
    assert {r["expect"] for r in runs} == {"success", "failure"}  # it gates both ways
    done = gate(server, RUNS, tmp_path / "artifacts")
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.splitlines()[-1].startswith(f"{len(runs)} of {len(runs)} runs ended as expected")
    for run in runs:
        result = json.loads((tmp_path / "artifacts" / f"{run['name']}.json").read_text())
        assert result["success"] is (run["expect"] == "success")
        log = LogReader(tmp_path / "artifacts" / f"{run['name']}.mcap")
        (outcome,) = log.messages("/trial/outcome")
        assert outcome.data["shape_sequence"] == result["shape_sequence"]  # the log is that run's
        assert f"{run['name']}: " in done.stdout and "expected " + run["expect"] + ": ok" in done.stdout


def test_a_run_that_ends_otherwise_than_expected_fails_the_gate(server, tmp_path):
    (run, *_) = [r for r in json.loads(RUNS.read_text())["runs"] if r["expect"] == "failure"]
    flipped = tmp_path / "runs.json"
    flipped.write_text(json.dumps({"runs": [{**run, "expect": "success"}]}))
    done = gate(server, flipped, tmp_path / "artifacts")
    assert done.returncode == 1, done.stdout + done.stderr
    assert f"{run['name']}: failure (" in done.stdout and "expected success: NOT AS EXPECTED" in done.stdout
    assert (tmp_path / "artifacts" / f"{run['name']}.mcap").stat().st_size > 0  # kept for whoever looks into it


def test_options_the_server_refuses_are_not_a_verdict(server, tmp_path):
    bad = tmp_path / "runs.json"
    bad.write_text(json.dumps({"runs": [{"name": "fast", "expect": "success", "options": {"fps": 5000}}]}))
    done = gate(server, bad, tmp_path / "artifacts")
    assert done.returncode == 2
    assert done.stderr.startswith("error: fast: the server refused its options:") and "fps" in done.stderr
