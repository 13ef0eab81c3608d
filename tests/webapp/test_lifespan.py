"""Starting and stopping the app: warming then ok, one public port, nothing left running."""

from __future__ import annotations

import os
import socket

from fastapi.testclient import TestClient

from tests.waiting import wait_until
from webapp.config import Settings
from webapp.main import create_app


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie not yet reaped counts as gone
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_the_lifespan_warms_up_serves_and_cleans_up(tmp_path):
    app = create_app(Settings(data_dir=tmp_path, max_simulations=1))
    with TestClient(app) as client:
        statuses = {client.get("/api/health").json()["status"]}
        wait_until(lambda: client.get("/api/health").json()["status"] == "ok")
        statuses.add("ok")
        assert statuses <= {"warming", "ok"}
        sims = app.state.simulations
        pids = [w.pid for w in sims._idle]
        assert pids and all(_alive(p) for p in pids)
        port = app.state.viser.get_port()
        with socket.create_connection(("127.0.0.1", port), timeout=2):
            pass  # the scene server listens on loopback only
        assert client.get("/").status_code == 200 and "paperviz" in client.get("/").text
        live = client.get("/live")
        assert live.status_code == 200 and "<title>paperviz · live</title>" in live.text
        assert client.get("/api/live").json()["cap"] == 1
    # After shutdown: the workers are gone and the scene server's port is closed.
    wait_until(lambda: not any(_alive(p) for p in pids), timeout_s=10)
    try:
        socket.create_connection(("127.0.0.1", port), timeout=1).close()
        still_open = True
    except OSError:
        still_open = False
    assert not still_open


def test_a_warming_server_says_so(tmp_path):
    app = create_app(Settings(data_dir=tmp_path, max_simulations=1))
    with TestClient(app) as client:
        app.state.simulations.warm.clear()  # as if the first worker were still compiling
        assert client.get("/api/health").json()["status"] == "warming"
        app.state.simulations.warm.set()
        assert client.get("/api/health").json()["status"] == "ok"


def test_settings_come_from_the_environment_and_are_checked(monkeypatch, tmp_path):
    monkeypatch.setenv("PAPERVIZ_PORT", "9123")
    monkeypatch.setenv("PAPERVIZ_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("PAPERVIZ_MAX_SIMULATIONS", "3")
    monkeypatch.setenv("PAPERVIZ_ALLOWED_ORIGINS", "https://class.example.org, http://localhost:8000/")
    s = Settings()
    assert (s.port, s.data_dir, s.max_simulations) == (9123, tmp_path, 3)
    assert s.allowed_origins == ["https://class.example.org", "http://localhost:8000"]
    assert s.runs_dir == tmp_path / "runs"
    assert Settings(port=8001).port == 8001  # a flag wins over the environment
    monkeypatch.setenv("PAPERVIZ_PORT", "0")
    try:
        Settings()
        raise AssertionError("port 0 accepted")
    except ValueError as err:
        assert "port" in str(err)
    monkeypatch.delenv("PAPERVIZ_PORT")
    monkeypatch.setenv("PAPERVIZ_NOT_A_SETTING", "1")  # unknown PAPERVIZ_* variables are not settings
    assert Settings().port == 8000
