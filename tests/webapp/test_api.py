"""The headless API as a CI pipeline uses it: run a trial, fetch its result and its log."""

from __future__ import annotations

import json
import threading

import pytest

from paperviz.log.reader import LogReader
from tests.waiting import wait_until

BODY = {"scenario": "one-handed", "trigger": "open-loop", "paper": "paper-sim", "seed": 3}


def without_timings(result: dict) -> dict:
    return {k: v for k, v in result.items() if k not in ("timings", "id", "log")}


@pytest.fixture(scope="module")
def made(client):
    r = client.post("/api/runs", json=BODY)
    assert r.status_code == 201, r.text
    return r.json()


def test_health_reports_ok_and_the_version(client):
    body = client.get("/api/health").json()
    assert body == {"status": "ok", "version": body["version"]} and body["version"]


def test_a_run_returns_the_run_json_object_with_an_id(made):
    for key in ("success", "failure", "shape_sequence", "trigger_times", "triggers", "crease", "slip", "config",
                "timings"):
        assert key in made
    assert set(made["triggers"]) == {"t"} and made["triggers"]["t"]["phase"] == "swing-down"  # the seed's name
    assert len(made["id"]) == 32 and made["log"] == f"/api/runs/{made['id']}/log.mcap"
    assert made["config"]["scenario"] == "one-handed" and made["config"]["seed"] == 3
    assert made["shape_sequence"][0] in "CD" and made["timings"]["sim_s"] > 2.0


def test_the_result_and_the_log_can_be_fetched_again(client, made, data_dir):
    again = client.get(f"/api/runs/{made['id']}")
    assert again.status_code == 200 and again.json() == made
    log = client.get(made["log"])
    assert log.status_code == 200 and log.content.startswith(b"\x89MCAP0\r\n")
    path = data_dir / "runs" / f"{made['id']}.mcap"
    assert path.read_bytes() == log.content
    outcome = [m.data for m in LogReader(path).messages("/trial/outcome")]
    assert outcome[0]["shape_sequence"] == made["shape_sequence"]


def test_range_requests_on_the_log_return_the_asked_bytes(client, made):
    whole = client.get(made["log"]).content
    part = client.get(made["log"], headers={"Range": "bytes=0-99"})
    assert part.status_code == 206 and part.content == whole[:100]
    assert part.headers["content-range"] == f"bytes 0-99/{len(whole)}"
    tail = client.get(made["log"], headers={"Range": "bytes=-16"})
    assert tail.status_code == 206 and tail.content == whole[-16:]
    assert client.get(made["log"], headers={"Range": f"bytes={len(whole) + 10}-"}).status_code == 416


def test_the_same_body_gives_the_same_result(client, made):
    second = client.post("/api/runs", json=BODY).json()
    assert second["id"] != made["id"]
    assert without_timings(second) == without_timings(made)


@pytest.mark.parametrize("body, field", [
    ({"seed": -1}, "seed"),
    ({"seed": 1.5}, "seed"),
    ({"seed": False}, "seed"),
    ({"fps": False}, "fps"),
    ({"fps": 20}, "fps"),
    ({"paper": "A3"}, "paper"),
    ({"scenario": "three-handed"}, "scenario"),
    ({"trigger": "psychic"}, "trigger"),
    ({"noise_sigma": -1}, "noise_sigma"),
    ({"stiffness_factor": 0}, "stiffness_factor"),
    ({"orientation": "diagonal"}, "orientation"),
    ({"grip_offset_m": 1.0}, "grip_offset_m"),
    ({"occlusion": [1.0]}, "occlusion"),
    ({"occlusion": [-1.0, 0.1]}, "occlusion"),
    ({"occluded_marker": 7}, "occluded_marker"),
    ({"colour": "red"}, "colour"),
])
def test_a_bad_parameter_is_a_422_naming_the_field(client, body, field):
    r = client.post("/api/runs", json=body)
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert [d["loc"] for d in detail] == [["body", field]]
    assert detail[0]["msg"].startswith(("must be", "is not an option"))


def test_a_body_that_is_not_an_object_is_a_422(client):
    r = client.post("/api/runs", content=b"[1, 2]", headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body"]
    r = client.post("/api/runs", content=b"{not json", headers={"content-type": "application/json"})
    assert r.status_code == 422


def test_unknown_runs_and_hostile_ids_are_404s(client):
    assert client.get("/api/runs/0123456789abcdef0123456789abcdef").status_code == 404
    for bad in ("..%2F..%2Fetc%2Fpasswd", "x" * 40, "..", "%00"):
        assert client.get(f"/api/runs/{bad}").status_code == 404
        assert client.get(f"/api/runs/{bad}/log.mcap").status_code == 404


def test_over_the_cap_a_run_is_refused_with_retry_after(client):
    sims = client.app.state.simulations
    first: dict = {}
    t = threading.Thread(target=lambda: first.update(r=client.post("/api/runs", json={**BODY, "seed": 4})))
    t.start()
    try:
        wait_until(lambda: sims.running == 1, timeout_s=60)
        second = client.post("/api/runs", json=BODY)
        assert second.status_code == 429
        assert int(second.headers["retry-after"]) > 0 and "cap" in second.json()["detail"]
    finally:
        t.join(120)
    assert first["r"].status_code == 201  # the one that got the slot ran to the end
    assert sims.running == 0


def test_the_openapi_document_describes_the_run_options(client):
    spec = client.get("/openapi.json").json()
    schema = spec["components"]["schemas"]["RunOptions"]
    assert schema["additionalProperties"] is False
    assert schema["properties"]["seed"]["minimum"] == 0
    assert "/api/runs/{run_id}/log.mcap" in spec["paths"]
    assert client.get("/docs").status_code == 200


def test_a_predictive_run_says_how_many_frames_it_predicted_and_logs_them(client, tmp_path):
    body = {"scenario": "one-handed", "trigger": "predictive", "paper": "A4", "seed": 0,
            "occlusion": [1.24, 0.2], "occluded_marker": 1}
    r = client.post("/api/runs", json=body)
    assert r.status_code == 201, r.text
    run = r.json()
    assert run["success"] and run["config"]["trigger"] == "predictive"
    assert run["predicted_frames"] >= 50  # the hidden dot went on being seen, through the model
    spec = client.get("/openapi.json").json()
    assert "predictive" in spec["components"]["schemas"]["RunOptions"]["properties"]["trigger"]["enum"]
    log = tmp_path / "run.mcap"
    log.write_bytes(client.get(run["log"]).content)
    flagged = [m for m in LogReader(log).messages("/vision/curvature")
               if any(any(e.get("markers_predicted", [])) for e in json.loads(m.raw)["edges"])]
    assert len(flagged) == run["predicted_frames"]
