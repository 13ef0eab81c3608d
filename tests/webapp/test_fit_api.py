"""POST /api/sessions/{id}/fit starts a fit job and GET follows it to its result; bad names
and unknown sessions are answered at once."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import pytest

from tests.waiting import wait_until

SESSIONS = Path(__file__).resolve().parents[2] / "sessions"
ROBOT = "robot-one-handed-A4-synthetic"


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    data = tmp_path_factory.mktemp("fitdata")
    shutil.copy(SESSIONS / f"{ROBOT}.mcap", data / f"{ROBOT}.mcap")
    return data


def test_an_unknown_parameter_or_session_is_refused_at_once(client):
    r = client.post(f"/api/sessions/{ROBOT}/fit", json={"params": ["bending", "stiffness"]})
    assert r.status_code == 422
    assert "bending, drag, grip_offset, servo_latency, swing_time, curl" in r.json()["detail"]
    assert client.post("/api/sessions/nothing-here/fit", json={}).status_code == 404
    assert client.post(f"/api/sessions/{ROBOT}/fit", json={"max_iterations": 0}).status_code == 422
    assert client.get(f"/api/sessions/{ROBOT}/fit/{'0' * 32}").status_code == 404


def test_a_fit_of_the_robot_bag_runs_as_a_job_to_its_result(client):
    r = client.post(f"/api/sessions/{ROBOT}/fit", json={"params": ["bending", "drag"], "max_iterations": 1,
                                                         "scan": False})
    assert r.status_code == 202, r.text
    job = r.json()
    assert job["status"] == "running" and job["session"] == ROBOT and job["result"] is None
    again = client.post(f"/api/sessions/{ROBOT}/fit", json={"max_iterations": 1, "scan": False})
    assert again.json()["id"] == job["id"]  # the same fit, not a second one
    seen = []

    def finished() -> bool:
        seen.append(client.get(job["url"]).json())
        return seen[-1]["status"] != "running"

    wait_until(finished, 240, every_s=0.5)
    done = seen[-1]
    assert done["status"] == "done", done["error"]
    res = done["result"]
    assert all(math.isfinite(v) for v in res["values"].values())
    assert res["after"]["rms_rad"] <= res["before"]["rms_rad"] and res["source"] == "hardware"
    assert res["config"]["scenario"] == "one-handed" and "drag_factor" in res["config"]
    assert done["done"] == res["evaluations"] == done["total"]
    assert all(s["done"] <= s["total"] for s in seen)
