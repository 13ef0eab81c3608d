"""Stopping `paperviz serve` as a user does (Ctrl-C, a real process) while an API run is going:
within the grace a stop waits, the run finishes and is kept; past it, the run is cut off and
listed as interrupted with its partial log, after the restart too. Nothing is lost silently."""

from __future__ import annotations

import json
import signal
import subprocess
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from paperviz.log.reader import LogReader
from tests.net import Server, get_json
from tests.waiting import wait_until

RUN = {"scenario": "two-handed", "trigger": "vision", "paper": "A4"}  # ~2 s of wall time on a quiet machine


def served(data_dir: Path, grace_s: float) -> Server:
    """`paperviz serve` over data_dir with one simulation slot and this stop grace."""
    return Server(data_dir, max_simulations=1, env={"PAPERVIZ_STOP_GRACE_S": str(grace_s)})


def post_run_in_background(server: Server) -> tuple[threading.Thread, dict]:
    box: dict = {}

    def go() -> None:
        req = urllib.request.Request(server.url + "/api/runs", data=json.dumps(RUN).encode(), method="POST",
                                     headers={"content-type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=120) as r:
                box["status"], box["body"] = r.status, json.load(r)
        except urllib.error.HTTPError as e:
            box["status"], box["body"] = e.code, e.read().decode()
        except OSError as e:  # the connection closed under it
            box["error"] = e

    t = threading.Thread(target=go, daemon=True)
    t.start()
    return t, box


def running_run(server: Server) -> str:
    """The id of the run going on now (its record says running)."""
    return wait_until(lambda: next((x["id"] for x in runs_of(server).values() if x["status"] == "running"), None),
                      timeout_s=60, every_s=0.05)


def ctrl_c(server: Server) -> float:
    """SIGINT, as Ctrl-C sends; the seconds until the process has exited."""
    start = time.monotonic()
    server.proc.send_signal(signal.SIGINT)
    try:
        server.proc.wait(60)
    except subprocess.TimeoutExpired:
        server.stop()
        pytest.fail(f"the server had not stopped 60 s after Ctrl-C: {server.log_path.read_text()[-2000:]}")
    server.log.close()
    return time.monotonic() - start


def runs_of(server: Server) -> dict[str, dict]:
    return {x["id"]: x for x in get_json(server.url + "/api/runs")["runs"]}


def test_a_run_going_when_the_server_is_stopped_finishes_within_the_grace_and_is_kept(tmp_path):
    data = tmp_path / "data"
    server = served(data, grace_s=60)
    t, box = post_run_in_background(server)
    run_id = running_run(server)
    waited = ctrl_c(server)
    t.join(30)
    assert box.get("status") == 201 and box["body"]["id"] == run_id and box["body"]["status"] == "finished", box
    assert waited < 60
    again = served(data, grace_s=60)
    try:
        assert runs_of(again)[run_id]["status"] == "finished"
        assert run_id in {s["id"] for s in get_json(again.url + "/api/sessions")["sessions"]}
    finally:
        ctrl_c(again)


def test_a_run_still_going_past_the_grace_is_cut_off_and_listed_as_interrupted_after_the_restart(tmp_path):
    data = tmp_path / "data"
    server = served(data, grace_s=0.2)
    t, box = post_run_in_background(server)
    run_id = running_run(server)
    partial = data / "runs" / f"{run_id}.mcap.partial"
    # Recording: its first bytes on disk (the file is empty for its first ~0.3 s, then grows
    # ~0.7 MB/s through the ~2 s run, so the run is still going when the grace of 0.2 s ends).
    wait_until(lambda: partial.exists() and partial.stat().st_size > 0, timeout_s=60, every_s=0.02)
    waited = ctrl_c(server)
    t.join(30)
    assert not t.is_alive() and box.get("status") != 201, box  # its client was not told it finished
    assert waited < 30, f"the stop took {waited:.1f} s with a grace of 0.2 s"
    again = served(data, grace_s=60)
    try:
        record = runs_of(again)[run_id]
        assert record["status"] == "interrupted" and "server stopped" in record["reason"], record
        assert run_id not in {s["id"] for s in get_json(again.url + "/api/sessions")["sessions"]}
        got = tmp_path / "partial.mcap"
        with urllib.request.urlopen(again.url + record["log"], timeout=10) as r:
            got.write_bytes(r.read())
        assert LogReader(got).summary().recovered  # what it recorded before the stop is readable
    finally:
        ctrl_c(again)
