"""Recorded sessions through the API: list, upload (good and hostile files), read, delete."""

from __future__ import annotations

import shutil
import threading
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from tests.waiting import wait_until
from webapp.config import Settings
from webapp.main import create_app

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sessions"
SAMPLE = "one-handed-A4-vision"
ROBOT = "robot-one-handed-A4-synthetic"


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("data")
    for p in SAMPLES.glob("*.mcap"):
        shutil.copy(p, folder / p.name)
    return folder


def make_client(data_dir, **settings):
    return TestClient(create_app(Settings(data_dir=data_dir, max_simulations=1, **settings)))


@pytest.fixture(scope="module")
def client(data_dir):
    with make_client(data_dir, max_upload_mb=5) as c:
        wait_until(lambda: c.get("/api/health").json()["status"] == "ok")
        yield c


def upload(client, name: str, content: bytes):
    return client.post("/api/sessions", files={"file": (name, content, "application/octet-stream")})


def listed_ids(client) -> set[str]:
    return {s["id"] for s in client.get("/api/sessions").json()["sessions"]}


def test_the_samples_are_listed_with_their_summaries_and_filters_work(client):
    sessions = {s["id"]: s for s in client.get("/api/sessions").json()["sessions"]}
    assert {SAMPLE, "two-handed-A4-vision", ROBOT} <= set(sessions)
    s = sessions[SAMPLE]
    assert s["kind"] == "sample" and not s["deletable"] and s["operation"] == "one-handed"
    assert s["outcome"]["success"] is True and s["source"] == "simulator" and s["duration_s"] > 2
    assert "/camera/image" in s["topics"] and "path" not in s  # no server path leaves the server
    robot = sessions[ROBOT]
    assert robot["source"] == "hardware" and robot["synthetic"] is True
    two = {s["id"] for s in client.get("/api/sessions", params={"operation": "two-handed"}).json()["sessions"]}
    assert two == {"two-handed-A4-vision"}
    failed = {s["id"] for s in client.get("/api/sessions", params={"outcome": "failure"}).json()["sessions"]}
    assert failed == {"one-handed-A4-open-loop"}
    hardware = {s["id"] for s in client.get("/api/sessions", params={"source": "hardware"}).json()["sessions"]}
    assert hardware == {ROBOT}
    assert client.get("/api/sessions", params={"source": "the-moon"}).status_code == 422


def test_a_frame_near_a_time_is_the_stored_image(client):
    r = client.get(f"/api/sessions/{SAMPLE}/frame", params={"t": 1.393})  # images every 20 ms: 1.38, 1.40
    assert r.status_code == 200 and r.headers["content-type"] == "image/jpeg"
    assert r.content[:2] == b"\xff\xd8" and float(r.headers["x-frame-time"]) == pytest.approx(1.40)
    assert client.get(f"/api/sessions/{SAMPLE}/frame", params={"t": "nan"}).status_code == 422
    assert client.get(f"/api/sessions/{SAMPLE}/frame").status_code == 422


def test_series_are_json_arrays_over_a_range(client):
    r = client.get(f"/api/sessions/{SAMPLE}/series", params={"topic": "/vision/curvature", "start": 1.0, "end": 1.5})
    assert r.status_code == 200
    d = r.json()
    assert len(d["time_s"]) == 250 and all(1.0 <= t < 1.5 for t in d["time_s"])
    assert len(d["beta"]["bend_3d"]) == 250 and "alpha" in d["true_bend"]
    joints = client.get(f"/api/sessions/{SAMPLE}/series", params={"topic": "/hand/joints"}).json()
    assert "arm" in joints["names"] and len(joints["position"]) == len(joints["time_s"]) > 200
    assert client.get(f"/api/sessions/{SAMPLE}/series", params={"topic": "/etc/passwd"}).status_code == 422
    assert client.get(f"/api/sessions/{SAMPLE}/series",
                      params={"topic": "/trial/phase", "start": 2, "end": 1}).status_code == 422


def test_the_log_is_served_whole_and_by_range(client):
    whole = client.get(f"/api/sessions/{SAMPLE}/log.mcap")
    assert whole.content == (SAMPLES / f"{SAMPLE}.mcap").read_bytes()
    assert client.get(f"/api/sessions/{SAMPLE}/log.mcap", headers={"Range": "bytes=0-7"}).content == whole.content[:8]


@pytest.mark.parametrize("bad", ["../one-handed-A4-vision", "..%2F..%2Fetc%2Fpasswd", "%2Fetc%2Fpasswd",
                                 "/etc/passwd", "....//", "0" * 32, "runs", ".converted", "x" * 200, "%00"])
def test_hostile_or_unknown_ids_are_404(client, bad):
    for path in ("", "/log.mcap", "/frame?t=1", "/series?topic=/trial/phase"):
        r = client.get(f"/api/sessions/{bad}{path}")
        assert r.status_code == 404, (bad, path, r.status_code)
    assert client.delete(f"/api/sessions/{bad}").status_code == 404


def test_a_good_upload_is_stored_listed_and_readable_and_deletable(client, data_dir):
    content = (SAMPLES / "one-handed-A5-vision.mcap").read_bytes()
    r = upload(client, "mine.mcap", content)
    assert r.status_code == 201, r.text
    s = r.json()
    assert s["kind"] == "upload" and s["deletable"] and s["paper"] == "A5" and len(s["id"]) == 32
    assert s["id"] in listed_ids(client)
    assert (data_dir / "uploads" / f"{s['id']}.mcap").read_bytes() == content
    assert not [p for p in (data_dir / "uploads").iterdir() if p.name.startswith(".")]  # nothing half-written
    assert client.delete(f"/api/sessions/{s['id']}").status_code == 204
    assert s["id"] not in listed_ids(client)
    assert client.delete(f"/api/sessions/{SAMPLE}").status_code == 403  # never a shipped sample


@pytest.mark.parametrize("name, content, words", [
    ("notes.mcap", b"hello, this is not a recording", "not an MCAP"),
    ("empty.mcap", b"", "empty"),
    ("cut.mcap", None, "damaged or unfinished"),
    ("flipped.mcap", "flip", "damaged"),
])
def test_a_bad_upload_is_a_400_with_the_reason_and_nothing_is_stored(client, data_dir, name, content, words):
    good = (SAMPLES / SAMPLE).with_suffix(".mcap").read_bytes()
    if content is None:
        content = good[: len(good) // 2]
    elif content == "flip":
        mid = len(good) // 2
        content = good[:mid] + bytes([good[mid] ^ 0xFF]) + good[mid + 1:]
    before = listed_ids(client)
    r = upload(client, name, content)
    assert r.status_code == 400, r.text
    assert words in r.json()["detail"]
    assert listed_ids(client) == before
    assert not [p for p in (data_dir / "uploads").glob("*") if p.suffix == ".mcap" and p.stem not in before]


def test_an_oversized_upload_is_a_413_before_it_is_stored(client, data_dir):
    before = listed_ids(client)
    r = upload(client, "big.mcap", b"\x89MCAP0\r\n" + bytes(6_000_000))
    assert r.status_code == 413 and "limit" in r.json()["detail"]
    assert listed_ids(client) == before
    assert not [p for p in (data_dir / "uploads").glob(".upload-*")]


def test_a_raw_rosbag2_is_converted_on_upload_and_plays_like_any_session(client, shared_data):
    robot = (SAMPLES / f"{ROBOT}.mcap").read_bytes()
    r = upload(client, "robot.mcap", robot)
    assert r.status_code == 201, r.text
    s = r.json()
    assert s["source"] == "hardware" and s["synthetic"] is True and "/vision/curvature" in s["topics"]
    frame = client.get(f"/api/sessions/{s['id']}/frame", params={"t": 1.39})
    assert frame.status_code == 200
    # A real ROS 2 bag with nothing a player can show is refused with how to convert it.
    talker = upload(client, "talker.mcap", (shared_data / "rosbag2" / "talker.mcap").read_bytes())
    assert talker.status_code == 400 and "paperviz convert" in talker.json()["detail"]


def test_the_same_file_uploaded_twice_at_once_is_two_sessions_with_random_ids(client):
    # Ids are random (issue 13), not the content's hash: whoever has a file must not learn the
    # id of someone else's upload of it (and so be able to delete it).
    content = (SAMPLES / "two-handed-A4-vision.mcap").read_bytes()
    results = []
    threads = [threading.Thread(target=lambda: results.append(upload(client, "same.mcap", content)))
               for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert [r.status_code for r in results] == [201, 201]
    first, second = (r.json()["id"] for r in results)
    assert first != second and {first, second} <= listed_ids(client)
    assert client.delete(f"/api/sessions/{first}").status_code == 204
    assert first not in listed_ids(client) and second in listed_ids(client)
    assert client.get(f"/api/sessions/{second}/log.mcap").content == content


def test_a_restarted_server_lists_what_was_stored(data_dir):
    content = (SAMPLES / "one-handed-A4-open-loop.mcap").read_bytes()
    with make_client(data_dir) as first:
        sid = upload(first, "kept.mcap", content).json()["id"]
    with make_client(data_dir) as second:
        assert sid in listed_ids(second)
        assert second.get(f"/api/sessions/{sid}").json()["trigger"] == "open-loop"


def test_uploads_and_deletes_can_be_turned_off(data_dir):
    with make_client(data_dir) as open_server:
        sid = upload(open_server, "x.mcap", (SAMPLES / "two-handed-A4-vision.mcap").read_bytes()).json()["id"]
    with make_client(data_dir, allow_uploads=False, allow_delete=False) as c:
        r = upload(c, "y.mcap", (SAMPLES / "one-handed-A5-vision.mcap").read_bytes())
        assert r.status_code == 403 and "turned off" in r.json()["detail"]
        assert c.delete(f"/api/sessions/{sid}").status_code == 403
        assert sid in listed_ids(c)
