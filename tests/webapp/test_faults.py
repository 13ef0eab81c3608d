"""Faults: a simulation worker killed mid-run, the disk full while a run records or an upload
is stored, a server restart with a run in flight. The server keeps serving, says what
happened, and neither loses nor half-lists anything.

The disk full is real: a small tmpfs mounted over the runs or uploads folder (writes fail
with ENOSPC as on a full disk; chmod would not stop root). Without the right to mount
(not root, or no CAP_SYS_ADMIN) those tests are skipped.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from paperviz.log.reader import LogReader
from tests.waiting import wait_until
from tests.webapp.live_tabs import viser_tab
from webapp.config import Settings
from webapp.main import create_app

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "sessions" / "one-handed-A5-vision.mcap"  # 0.8 MB, a complete recording
RUN = {"scenario": "one-handed", "trigger": "vision", "paper": "paper-sim"}


def started(c: TestClient) -> None:
    wait_until(lambda: c.get("/api/health").json()["status"] == "ok", timeout_s=300)


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """The app (two simulation slots: a killed one and one that carries on) and its client."""
    with TestClient(create_app(Settings(data_dir=tmp_path_factory.mktemp("faults"), max_simulations=2))) as c:
        started(c)
        yield c.app, c


def post_run_in_background(c: TestClient) -> tuple[threading.Thread, dict]:
    box: dict = {}

    def go() -> None:
        box["response"] = c.post("/api/runs", json=RUN)

    t = threading.Thread(target=go, daemon=True)
    t.start()
    return t, box


def run_pid(app) -> int:
    """The process of the API run going on now, found through the server's Simulations."""
    pids = wait_until(lambda: {who: pid for who, pid in app.state.simulations.pids().items() if who.startswith("run")})
    return next(iter(pids.values()))


@pytest.fixture
def small_disk(request):
    """mount(folder, kib): a tmpfs of that size over folder, unmounted after the test."""
    mounted: list[Path] = []

    def mount(folder: Path, kib: int) -> Path:
        folder.mkdir(parents=True, exist_ok=True)
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={kib}k", "tmpfs", str(folder)],
                              capture_output=True, text=True)
        if done.returncode != 0:
            pytest.skip(f"cannot mount a small tmpfs here (needs root): {done.stderr.strip()}")
        mounted.append(folder)
        return folder

    yield mount
    for folder in mounted:
        subprocess.run(["umount", "-l", str(folder)], check=False)


# ------------------------------------------------------------------ a worker killed mid-run

def test_an_api_run_whose_worker_is_killed_fails_with_the_reason_and_the_next_run_gets_a_fresh_worker(served):
    app, c = served
    runs_dir = app.state.settings.runs_dir
    t, box = post_run_in_background(c)
    pid = run_pid(app)
    wait_until(lambda: list(runs_dir.glob("*.mcap.partial")))  # recording: mid-run
    os.kill(pid, signal.SIGKILL)
    t.join(60)
    assert not t.is_alive(), "the request hung after its worker was killed"
    r = box["response"]
    assert r.status_code == 503
    detail = r.json()["detail"]
    assert "killed (SIGKILL)" in detail
    run_id = detail.split()[1]
    record = c.get(f"/api/runs/{run_id}").json()
    assert record["status"] == "failed" and "killed (SIGKILL)" in record["reason"]
    assert any(x["id"] == run_id and x["status"] == "failed" for x in c.get("/api/runs").json()["runs"])
    # What it recorded before it died is readable (not listed as a session: it is half-written).
    partial = c.get(record["log"])
    assert partial.status_code == 200
    assert run_id not in {s["id"] for s in c.get("/api/sessions").json()["sessions"]}
    # The server carries on, and the next run gets a fresh worker that finishes.
    assert c.get("/api/health").status_code == 200
    t, box = post_run_in_background(c)
    assert run_pid(app) != pid
    t.join(120)
    assert box["response"].status_code == 201 and box["response"].json()["status"] == "finished"


def test_a_live_tab_whose_worker_is_killed_is_told_why_and_others_carry_on(served):
    app, c = served
    ws1, stop1, tab = viser_tab(app)
    ws2, stop2, other = viser_tab(app)
    ws3, stop3, watcher = viser_tab(app)
    try:
        tab.start()
        other.start()
        wait_until(lambda: tab.run is not None and other.run is not None and "samples" in other.status.content)
        watcher.watch_choice.value = app.state.hub.label(tab)
        watcher.watch()
        assert watcher.watching is tab
        pid = tab.worker.pid
        os.kill(pid, signal.SIGKILL)
        text = wait_until(lambda: "stopped" in tab.status.content and tab.status.content, timeout_s=30)
        assert "killed (SIGKILL)" in text
        # A tab watching it is told too, and no longer shows a simulation that is gone.
        told = wait_until(lambda: "stopped" in watcher.status.content and watcher.status.content, timeout_s=30)
        assert f"Tab {tab.id}" in told and "killed (SIGKILL)" in told and watcher.watching is None
        # The other tab's simulation goes on; the first one starts again on a fresh worker.
        seen = other.status.content
        wait_until(lambda: other.status.content != seen)
        assert "Something went wrong" not in other.status.content
        tab.start()
        wait_until(lambda: tab.worker is not None and tab.run is not None and "samples" in tab.status.content)
        assert tab.worker.pid != pid
    finally:
        for stop, ws in ((stop1, ws1), (stop2, ws2), (stop3, ws3)):
            stop.set()
            ws.close()
        wait_until(lambda: app.state.simulations.running == 0, timeout_s=30)


# ------------------------------------------------------------------ the disk full

def test_a_run_recording_onto_a_full_disk_fails_clearly_and_its_partial_log_is_recoverable(served, small_disk):
    app, c = served
    runs_dir = small_disk(app.state.settings.runs_dir, 192)
    r = c.post("/api/runs", json=RUN)
    assert r.status_code == 507
    assert "No space left on device" in r.json()["detail"]
    partials = list(runs_dir.glob("*.mcap.partial"))
    assert len(partials) == 1
    # `paperviz inspect` reads what was recorded and says it is damaged but partly recovered.
    done = subprocess.run([sys.executable, "-m", "paperviz.cli", "inspect", str(partials[0])],
                          capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 3, done.stdout + done.stderr
    assert "recovered" in (done.stdout + done.stderr).lower()
    # Nothing half-written is listed, neither as a session nor as a finished run; the server goes on.
    run_id = partials[0].name.split(".")[0]
    assert run_id not in {s["id"] for s in c.get("/api/sessions").json()["sessions"]}
    assert all(x.get("status") != "finished" for x in c.get("/api/runs").json()["runs"] if x["id"] == run_id)
    assert c.get("/api/health").status_code == 200


def test_an_upload_onto_a_full_disk_is_refused_clearly_and_nothing_of_it_is_kept(served, small_disk):
    app, c = served
    uploads = small_disk(app.state.sessions.uploads_dir, 64)
    r = c.post("/api/sessions", files={"file": ("big.mcap", SAMPLE.read_bytes(), "application/octet-stream")})
    assert r.status_code == 507
    assert "No space left on device" in r.json()["detail"]
    assert [s for s in c.get("/api/sessions").json()["sessions"] if s["kind"] == "upload"] == []
    assert list(uploads.iterdir()) == []
    assert c.get("/api/health").status_code == 200


# ------------------------------------------------------------------ a restart

def test_after_a_restart_every_run_and_upload_is_listed_and_a_crashed_run_is_interrupted(tmp_path):
    with TestClient(create_app(Settings(data_dir=tmp_path, max_simulations=1))) as c:
        started(c)
        run = c.post("/api/runs", json=RUN)
        assert run.status_code == 201
        upload = c.post("/api/sessions", files={"file": ("a5.mcap", SAMPLE.read_bytes(), "application/octet-stream")})
        assert upload.status_code == 201
    run_id, upload_id = run.json()["id"], upload.json()["id"]
    # A server that crashed mid-run leaves the run's record saying running and its partial log.
    crashed = "0123456789abcdef0123456789abcdef"
    runs_dir = tmp_path / "runs"
    (runs_dir / f"{crashed}.json").write_text(json.dumps({"id": crashed, "status": "running", "reason": ""}))
    whole = (runs_dir / f"{run_id}.mcap").read_bytes()
    (runs_dir / f"{crashed}.mcap.partial").write_bytes(whole[: len(whole) // 2])

    with TestClient(create_app(Settings(data_dir=tmp_path, max_simulations=1))) as c:
        started(c)
        listed = {s["id"]: s["kind"] for s in c.get("/api/sessions").json()["sessions"]}
        assert listed.get(run_id) == "run" and listed.get(upload_id) == "upload"
        assert crashed not in listed
        runs = {x["id"]: x for x in c.get("/api/runs").json()["runs"]}
        assert runs[run_id]["status"] == "finished"
        assert runs[crashed]["status"] == "interrupted" and "server stopped" in runs[crashed]["reason"]
        log = c.get(runs[crashed]["log"])
        assert log.status_code == 200
        got = tmp_path / "downloaded.mcap"
        got.write_bytes(log.content)
        summary = LogReader(got).summary()
        assert summary.recovered and summary.messages > 0


def test_run_pressed_twice_at_once_takes_one_slot_and_gives_it_back_when_the_tab_goes(served):
    app, c = served
    ws, stop, tab = viser_tab(app)
    try:
        presses = [threading.Thread(target=tab.start) for _ in range(2)]
        for t in presses:
            t.start()
        for t in presses:
            t.join(120)
        wait_until(lambda: tab.run is not None)
        assert app.state.simulations.running == 1
    finally:
        stop.set()
        ws.close()
    # The tab is gone: no slot stays taken (a leaked one would refuse every later run).
    wait_until(lambda: app.state.simulations.running == 0, timeout_s=30)
    assert c.post("/api/runs", json=RUN).status_code == 201
