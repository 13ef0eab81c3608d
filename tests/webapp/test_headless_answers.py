"""What a script or a CI job gets back from the API when it sends something wrong: a body that
is not JSON is told so; a time that is infinite, NaN or absurd is a 422 naming the parameter
(never a 500); and no refused upload shows where the server keeps files or what it called
the file meanwhile: the answer names the file as its owner named it, and so does the
`paperviz convert` command it suggests."""

from __future__ import annotations

import io
import shutil
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from mcap_ros2.writer import Writer

from tests.log.conftest import MSG_DEFINITIONS
from tests.log.hostile import chunk, mcap, message_records, with_channel
from tests.waiting import wait_until
from webapp.config import Settings
from webapp.main import create_app

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = "one-handed-A4-vision"
ROBOT = "robot-one-handed-A4-synthetic"
MiB = 1 << 20


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("data")
    for name in (SAMPLE, ROBOT):
        shutil.copy(ROOT / "sessions" / f"{name}.mcap", folder / f"{name}.mcap")
    return folder


@pytest.fixture(scope="module")
def client(data_dir):
    with TestClient(create_app(Settings(data_dir=data_dir, max_simulations=1))) as c:
        wait_until(lambda: c.get("/api/health").json()["status"] == "ok")
        yield c


# -- a body that is not JSON

@pytest.mark.parametrize("path", ["/api/runs", f"/api/sessions/{SAMPLE}/fit"])
@pytest.mark.parametrize("body", [b"{not json", b'{"seed": 1,}', b"scenario=one-handed", b"{"])
def test_a_body_that_is_not_json_is_told_so(client, path, body):
    r = client.post(path, content=body, headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    (error,) = r.json()["detail"]
    assert error["loc"] == ["body"] and error["msg"].startswith("the body is not valid JSON: ")
    assert "must be an object" not in r.text


def test_json_sent_as_something_else_is_told_how_to_send_it(client):
    r = client.post("/api/runs", content=b'{"seed": 1}', headers={"content-type": "text/plain"})
    assert r.status_code == 422
    (error,) = r.json()["detail"]
    assert error["msg"] == "the body is not valid JSON as sent: send it as Content-Type: application/json"


def test_a_body_that_is_not_even_text_is_told_it_is_not_json(client):
    r = client.post("/api/runs", content=b"\xff\xfe{", headers={"content-type": "application/json"})
    assert r.status_code == 400
    assert r.json() == {"detail": "the body is not valid JSON: it is not UTF-8 text"}


def test_json_that_is_not_an_object_still_names_the_fields(client):
    r = client.post("/api/runs", content=b"[1, 2]", headers={"content-type": "application/json"})
    assert r.status_code == 422
    assert r.json()["detail"][0]["msg"].startswith("must be an object with the fields scenario")


# -- numbers in the query

NOT_TIMES = ["inf", "-inf", "nan", "1e308", "-1e308", "1e400", "1e20", "-1"]


@pytest.mark.parametrize("value", NOT_TIMES)
def test_a_frame_time_that_is_not_a_time_in_a_recording_is_a_422_naming_t(client, value):
    r = client.get(f"/api/sessions/{SAMPLE}/frame", params={"t": value})
    assert r.status_code == 422, r.text
    assert [e["loc"] for e in r.json()["detail"]] == [["query", "t"]]


@pytest.mark.parametrize("name", ["start", "end"])
@pytest.mark.parametrize("value", NOT_TIMES)
def test_a_series_bound_that_is_not_a_time_is_a_422_naming_it(client, name, value):
    r = client.get(f"/api/sessions/{SAMPLE}/series", params={"topic": "/trial/phase", name: value})
    assert r.status_code == 422, r.text
    assert [e["loc"] for e in r.json()["detail"]] == [["query", name]]


@pytest.mark.parametrize("value", ["inf", "nan", "1e400"])
def test_a_replay_time_that_is_not_finite_is_a_422_naming_t(client, value):
    r = client.get("/replay", params={"t": value})
    assert r.status_code == 422, r.text
    assert [e["loc"] for e in r.json()["detail"]] == [["query", "t"]]


def test_the_largest_time_allowed_is_answered(client):
    # 1e10 s: past the recording's end, the last frame; an empty series.
    assert client.get(f"/api/sessions/{SAMPLE}/frame", params={"t": "1e10"}).status_code == 200
    r = client.get(f"/api/sessions/{SAMPLE}/series", params={"topic": "/trial/phase", "start": "1e10"})
    assert r.status_code == 200 and r.json()["time_s"] == []


# -- uploads: no server path, no temporary name, the user's own file named

def ros2_bag(topics: list[tuple[str, str, dict]]) -> bytes:
    """A rosbag2 MCAP (the ROS 2 encoder's) with one message on each (topic, type, message)."""
    out = io.BytesIO()
    writer = Writer(out)
    schemas: dict = {}
    for i, (topic, ros_type, message) in enumerate(topics):
        if ros_type not in schemas:
            schemas[ros_type] = writer.register_msgdef(ros_type, MSG_DEFINITIONS[ros_type])
        writer.write_message(topic, schemas[ros_type], message, log_time=(i + 1) * 1_000_000)
    writer.finish()
    return out.getvalue()


def joints(name: str) -> dict:
    return {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}, "name": [name], "position": [0.1],
            "velocity": [], "effort": []}


def cut_sample() -> bytes:
    whole = (ROOT / "sessions" / f"{SAMPLE}.mcap").read_bytes()
    return whole[: len(whole) // 2]


BROKEN = {  # name → (what makes the file, words its refusal says)
    "my_bag.db3": (lambda: b"SQLite format 3\x00" + bytes(4000), "does not start with the MCAP magic bytes"),
    "empty.mcap": (lambda: b"", "is empty"),
    "cut.mcap": (cut_sample, "damaged or unfinished"),
    "bomb.mcap": (lambda: mcap([chunk(bytes(60 * MiB))]), "uncompressed"),
    "nothing_to_replay.mcap": (lambda: ros2_bag([("/chatter", "std_msgs/msg/String", {"data": "hi"})]),
                               "paperviz convert nothing_to_replay.mcap OUT.mcap --scenario"),
    "two_arms.mcap": (lambda: ros2_bag([("/left/joint_states", "sensor_msgs/msg/JointState", joints("a")),
                                        ("/right/joint_states", "sensor_msgs/msg/JointState", joints("b"))]),
                      "paperviz convert two_arms.mcap OUT.mcap --scenario"),
}


def leaks(text: str, data_dir: Path) -> list[str]:
    """What of the server's own files a text shows."""
    return [s for s in ("/tmp", str(data_dir), data_dir.name, ".upload-", "uploads/") if s in text]


@pytest.mark.parametrize("name", BROKEN)
def test_a_refused_upload_names_the_users_file_and_nothing_of_the_servers(client, data_dir, name):
    make, words = BROKEN[name]
    r = client.post("/api/sessions", files={"file": (name, make(), "application/octet-stream")})
    assert r.status_code == 400, r.text
    assert leaks(r.text, data_dir) == []
    detail = r.json()["detail"]
    assert detail.startswith(f"{name!r} ") and words in detail


@pytest.mark.parametrize("sent", ["/tmp/lab/run.mcap", "../../etc/run.mcap", "C:\\Users\\me\\run.mcap"])
def test_an_upload_sent_with_a_path_is_named_by_its_last_part(client, data_dir, sent):
    r = client.post("/api/sessions", files={"file": (sent, b"not an mcap", "application/octet-stream")})
    assert r.status_code == 400
    assert r.json()["detail"].startswith("'run.mcap' is not a recording") and leaks(r.text, data_dir) == []


def test_an_upload_with_a_long_or_no_name_is_still_answered(client, data_dir):
    long = "漢" * 120 + ".mcap"  # 365 bytes of UTF-8: more than a disk takes in one name
    r = client.post("/api/sessions", files={"file": (long, b"not an mcap", "application/octet-stream")})
    assert r.status_code == 400 and r.json()["detail"].startswith("'漢漢漢") and leaks(r.text, data_dir) == []
    r = client.post("/api/sessions", files={"file": ("..", b"not an mcap", "application/octet-stream")})
    assert r.status_code == 400 and r.json()["detail"].startswith("the file is not a recording paperviz can read")


def test_a_converted_robot_bag_keeps_no_temporary_name(client, data_dir):
    robot = (ROOT / "sessions" / f"{ROBOT}.mcap").read_bytes()
    r = client.post("/api/sessions", files={"file": ("lab_run_3.mcap", robot, "application/octet-stream")})
    assert r.status_code == 201, r.text
    assert leaks(r.text, data_dir) == []
    log = client.get(f"/api/sessions/{r.json()['id']}/log.mcap").content
    assert b".upload-" not in log and b"lab_run_3.mcap" in log  # the converted log names the bag it came from
    assert not [p for p in (data_dir / "uploads").iterdir() if p.name.startswith(".")]  # nothing left behind


def test_a_recording_whose_message_cannot_be_read_says_why_without_its_path(client, data_dir):
    (data_dir / "bad-phase.mcap").write_bytes(mcap([chunk(with_channel(message_records([b'{"phase": 3}'])))]))
    r = client.get("/api/sessions/bad-phase/series", params={"topic": "/trial/phase"})
    assert r.status_code == 422
    assert r.json()["detail"] == ("the session's file cannot be read there: the /trial/phase message at 0.000000 s: "
                                  "phase is an integer, not a string")


def test_a_fit_that_cannot_be_made_says_why_without_the_sessions_path(client, data_dir):
    (data_dir / "no-curvature.mcap").write_bytes(mcap([chunk(with_channel(message_records([b'{"phase": "grip"}'])))]))
    job = client.post("/api/sessions/no-curvature/fit", json={})
    assert job.status_code == 202, job.text
    url = job.json()["url"]
    wait_until(lambda: client.get(url).json()["status"] != "running", timeout_s=60)
    failed = client.get(url).json()
    assert failed["status"] == "failed" and failed["error"].startswith("it ")  # "it does not say which operation…"
    assert leaks(failed["error"], data_dir) == []
