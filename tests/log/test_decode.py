"""Decoding a log's messages into arrays: what a replay player gets for each topic of a
recorded trial, the columns of a time range, and hostile payloads refused as LogError."""

from __future__ import annotations

import base64
import copy
import itertools
import json
import math

import cv2
import numpy as np
import pytest

from paperviz.errors import InvalidParameter
from paperviz.log import decode as D
from paperviz.log.decode import decode, state_at
from paperviz.log.errors import LogError
from paperviz.log.payload import MessageError
from paperviz.log.reader import LogMessage, LogReader
from paperviz.log.schema import TOPICS, time_of
from paperviz.log.series import series
from paperviz.log.writer import LogWriter
from paperviz.sim.config import TrialConfig
from paperviz.recording import record_trial
from paperviz.sim.trial import Trial


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One recorded one-handed A4 vision trial: (path, trial, result)."""
    path = tmp_path_factory.mktemp("decode") / "one-handed.mcap"
    trial = Trial(TrialConfig("one-handed", "vision", "A4"))
    result = record_trial(trial, path)
    return path, trial, result


def msg(topic: str, payload, time_ns: int = 1_234_000_000, path: str = "") -> LogMessage:
    raw = payload if isinstance(payload, bytes) else json.dumps(payload).encode()
    return LogMessage(topic, TOPICS[topic].schema_name if topic in TOPICS else "", time_ns, raw, path=path)


# --------------------------------------------------------------------------- a recorded trial


def test_every_message_of_a_recorded_trial_decodes(recorded):
    path, _, _ = recorded
    kinds = {}
    for m in LogReader(path).messages():
        d = decode(m)
        assert d.time_ns == m.time_ns
        kinds[m.topic] = type(d).__name__
    assert kinds == {"/sheet/state": "SheetState", "/camera/image": "CameraImage",
                     "/camera/annotations": "ImageAnnotations", "/tf": "FrameTransforms",
                     "/hand/joints": "JointStates", "/vision/curvature": "EdgeCurvature",
                     "/trial/phase": "PhaseShape", "/trial/trigger": "Trigger", "/trial/outcome": "Outcome",
                     "/events": "LogEntry"}


def test_the_sheet_decodes_to_the_simulated_positions(recorded):
    path, trial, _ = recorded
    model = trial.setup.model
    last = D.sheet_state(list(LogReader(path).messages("/sheet/state"))[-1])
    assert last.grid == (model.nx, model.ny)
    assert last.positions.shape == (model.particle_count, 3) and last.positions.dtype == np.float32
    np.testing.assert_allclose(last.positions, trial.state.particle_q, atol=2e-3)  # ≤ 10 ms before the end
    assert last.grid_positions.shape == (model.ny, model.nx, 3)
    np.testing.assert_array_equal(last.grid_positions[1, 2], last.positions[model.nx + 2])


def test_images_and_annotations_decode_with_the_dots_where_the_circles_are(recorded):
    path, _, _ = recorded
    reader = LogReader(path)
    state = state_at(reader, 1.2, ["/camera/image", "/camera/annotations"])
    image, notes = state["/camera/image"], state["/camera/annotations"]
    assert image.time_ns == notes.time_ns and image.format == "jpeg" and image.stamp_ns == image.time_ns
    assert image.pixels.shape == (300, 400) and image.pixels.dtype == np.uint8 and image.size_px == (400, 300)
    assert image.data.startswith(b"\xff\xd8")  # the stored jpeg, to serve as it is
    assert notes.centres.shape == (4, 2) and notes.found.dtype == bool and notes.found.all()
    assert len(notes.polylines) == 1 and notes.polylines[0].shape == (24, 2)
    for u, v in np.round(notes.centres).astype(int):
        sheet = np.percentile(image.pixels[v - 8:v + 9, u - 8:u + 9], 90)
        assert image.pixels[v - 1:v + 2, u - 1:u + 2].mean() < sheet - 40  # a dark dot under each circle


def test_poses_decode_to_the_camera_and_the_pads(recorded):
    path, trial, _ = recorded
    tf = D.frame_transforms(next(iter(LogReader(path).messages("/tf", start_s=1.0))))
    assert set(tf.transforms) == {"camera", "pad/first", "pad/middle", "pad/third"}
    cam = tf.transforms["camera"]
    pose = trial.setup.camera.pose
    assert cam.parent == "world" and cam.rotation.shape == (3, 3) and cam.quaternion.shape == (4,)
    np.testing.assert_allclose(cam.rotation, np.asarray(pose.rotation).T, atol=1e-9)  # columns: its axes
    np.testing.assert_allclose(cam.translation, pose.position, atol=1e-12)
    np.testing.assert_allclose(cam.matrix()[:3, 3], pose.position)
    for t in tf.transforms.values():
        np.testing.assert_allclose(t.rotation @ t.rotation.T, np.eye(3), atol=1e-9)


def test_joints_decode_in_the_rigs_order(recorded):
    path, trial, _ = recorded
    states = [D.joint_states(m) for m in LogReader(path).messages("/hand/joints")]
    assert states[0].names == tuple(trial.setup.joint_names)
    assert all(s.position.shape == s.velocity.shape == s.effort.shape == (len(s.names),) for s in states)
    assert not any(np.isnan(s.position).any() for s in states)
    arm = np.array([s.of("arm")[0] for s in states])
    assert arm.max() == pytest.approx(0.4, abs=0.05) and arm.min() < -0.3  # swing up, then down


def test_curvature_decodes_to_the_bend_the_trigger_watched_and_the_truth(recorded):
    path, _, result = recorded
    t = result.trigger_times["swing-down"]
    reader = LogReader(path)
    before = D.edge_curvature(reader.at(t - 0.01, ["/vision/curvature"])["/vision/curvature"])
    after = D.edge_curvature(reader.at(t + 0.01, ["/vision/curvature"])["/vision/curvature"])
    assert set(before.edges) == {"beta"} and before.edges["beta"].all_found
    assert before.edges["beta"].found.shape == (4,) and before.edges["beta"].markers_uv.shape == (4, 2)
    assert before.bend_3d("beta") > 0.2 and after.bend_3d("beta") < -0.2  # straightened, then bent the other way
    assert (before.edges["beta"].sign, after.edges["beta"].sign) == (1, -1)
    assert math.isnan(before.bend_3d("alpha"))  # not tracked one-handed
    # the truth flips ~10 ms ahead of what the camera sees (the free end flips in a few ms): 30 ms
    # before the trigger it still bends the first way, while the dots are out of the tracker's
    # windows in the fastest part of the swing (the truth is in every message all the same)
    earlier = D.edge_curvature(reader.at(t - 0.03, ["/vision/curvature"])["/vision/curvature"])
    assert set(before.true_bend) == {"alpha", "beta"} and earlier.true_bend["beta"] > 0 > after.true_bend["beta"]


def test_the_trial_messages_decode_to_its_result(recorded):
    path, _, result = recorded
    reader = LogReader(path)
    (outcome,) = [D.outcome(m) for m in reader.messages("/trial/outcome")]
    assert (outcome.success, outcome.failure) == (True, None)
    assert list(outcome.shape_sequence) == result.shape_sequence
    assert outcome.trigger_times == pytest.approx(result.trigger_times, abs=1e-3)
    (trigger,) = [D.trigger(m) for m in reader.messages("/trial/trigger")]
    assert (trigger.phase, trigger.edge, trigger.reason, trigger.name) == ("swing-down", "beta", "trigger", "t")
    assert trigger.trigger_time_s == pytest.approx(result.trigger_times["swing-down"])
    events = [D.log_entry(m) for m in reader.messages("/events")]
    assert events[-1].name == "outcome" and events[-1].message == "success" and events[-1].level_name == "info"
    phases = [D.phase_shape(m) for m in reader.messages("/trial/phase")]
    assert phases[-1].phase in ("hold", "done") and phases[-1].true_shape == "A"
    assert {p.phase for p in phases} >= {"swing-up", "swing-down", "push"}


# --------------------------------------------------------------------------- exact round trips


def test_decoders_invert_the_messages_exactly(tmp_path):
    """Arrays written in the format's encoding come back bit for bit (or to the float64 the
    JSON carries), missing values as NaN."""
    rng = np.random.default_rng(0)
    q = rng.normal(size=(5 * 3, 3)).astype(np.float32)
    grey = rng.integers(0, 256, (30, 40), dtype=np.uint8)
    colour = rng.integers(0, 256, (30, 40, 3), dtype=np.uint8)
    angle = 0.7
    rot = np.array([[math.cos(angle), -math.sin(angle), 0.0], [math.sin(angle), math.cos(angle), 0.0], [0, 0, 1]])
    path = tmp_path / "exact.mcap"
    with LogWriter(path, {"seed": 0}) as w:
        w.write("/sheet/state", 10, {"grid": [5, 3], "encoding": "float32-le-base64",
                                     "positions": base64.b64encode(q.astype("<f4").tobytes()).decode()})
        for k, pixels in enumerate((grey, colour)):
            w.write("/camera/image", 20 + k, {"timestamp": time_of(7), "frame_id": "cam", "format": "png",
                                              "data": base64.b64encode(cv2.imencode(".png", pixels)[1]).decode()})
        w.write("/tf", 30, {"transforms": [{"timestamp": time_of(30), "parent_frame_id": "world",
                                            "child_frame_id": "tool", "translation": {"x": 1.0, "y": 2.0, "z": 3.0},
                                            "rotation": {"x": 0.0, "y": 0.0, "z": math.sin(angle / 2),
                                                         "w": math.cos(angle / 2)}}]})
        w.write("/hand/joints", 40, {"timestamp": time_of(40), "joints": [
            {"name": "a", "position": 0.5, "velocity": -1.0, "effort": 2.0}, {"name": "b", "position": 0.25}]})
        w.write("/vision/curvature", 50, {"edges": [
            {"edge": "alpha", "markers_found": [True, False, True, True],
             "markers_uv": [[1, 2], [3, 4], [5, 6], [7, 8]], "bend": None, "bend_3d": None, "curvature_px": None,
             "sign": 0}]})
    r = LogReader(path)
    (sheet,) = [D.sheet_state(m) for m in r.messages("/sheet/state")]
    np.testing.assert_array_equal(sheet.positions, q)
    g, c = [D.camera_image(m) for m in r.messages("/camera/image")]
    np.testing.assert_array_equal(g.pixels, grey)
    np.testing.assert_array_equal(c.pixels, colour)
    assert (g.format, g.frame_id, g.stamp_ns) == ("png", "cam", 7)
    (tf,) = [D.frame_transforms(m) for m in r.messages("/tf")]
    np.testing.assert_allclose(tf.transforms["tool"].rotation, rot, atol=1e-15)
    np.testing.assert_array_equal(tf.transforms["tool"].translation, [1.0, 2.0, 3.0])
    (joints,) = [D.joint_states(m) for m in r.messages("/hand/joints")]
    assert joints.names == ("a", "b")
    np.testing.assert_array_equal(joints.position, [0.5, 0.25])
    assert joints.velocity[0] == -1.0 and math.isnan(joints.velocity[1]) and math.isnan(joints.effort[1])
    (curv,) = [D.edge_curvature(m) for m in r.messages("/vision/curvature")]
    alpha = curv.edges["alpha"]
    assert math.isnan(alpha.bend_3d) and math.isnan(alpha.bend) and np.isnan(alpha.curvature_px).all()
    assert alpha.found.tolist() == [True, False, True, True] and not alpha.all_found
    np.testing.assert_array_equal(alpha.markers_uv, [[1, 2], [3, 4], [5, 6], [7, 8]])
    assert curv.true_bend == {} and alpha.sign == 0


# --------------------------------------------------------------------------- series


def test_series_are_columns_of_the_decoded_messages_and_json_without_nan(recorded):
    path, trial, result = recorded
    reader = LogReader(path)
    for topic in TOPICS:
        json.dumps(series(reader, topic), allow_nan=False)  # every value JSON can carry
    curv = series(reader, "/vision/curvature", 1.0, 1.5)
    messages = list(reader.messages("/vision/curvature", 1.0, 1.5))
    assert curv["time_s"] == [m.time_s for m in messages] and curv["edges"] == ["beta"]
    assert 1.0 <= curv["time_s"][0] and curv["time_s"][-1] < 1.5
    decoded = [D.edge_curvature(m) for m in messages]
    assert curv["beta"]["bend_3d"] == [d.bend_3d("beta") if math.isfinite(d.bend_3d("beta")) else None for d in decoded]
    assert curv["beta"]["found"] == [d.edges["beta"].all_found for d in decoded]
    assert set(curv["alpha"]["bend_3d"]) == {None}  # one-handed: α is not tracked
    assert curv["true_bend"]["alpha"] == [d.true_bend["alpha"] for d in decoded]
    joints = series(reader, "/hand/joints")
    assert joints["names"] == list(trial.setup.joint_names)
    assert len(joints["position"]) == len(joints["time_s"]) == reader.summary().topic("/hand/joints").messages
    assert all(len(row) == len(joints["names"]) for row in joints["position"])
    phase = series(reader, "/trial/phase", end_s=0.1)
    assert set(phase) == {"time_s", "phase", "shape", "true_shape", "shape_is_held"}
    assert phase["phase"][0] == "grasp" and len(phase["time_s"]) == 49  # frames every 2 ms from 2 ms, before 0.1 s
    events = series(reader, "/events")
    assert isinstance(events, list) and events[-1] == {"time_s": pytest.approx(result.sim_s), "level": 2,
                                                       "level_name": "info", "name": "outcome", "message": "success"}
    assert series(reader, "/trial/outcome")[0]["success"] is True
    assert series(reader, "/trial/trigger")[0]["reason"] == "trigger"
    sheet = series(reader, "/sheet/state", 2.0, 2.05)
    model = trial.setup.model
    assert sheet["grid"] == [model.nx, model.ny]
    assert np.asarray(sheet["positions"]).shape == (5, model.particle_count, 3)
    tf = series(reader, "/tf", 1.0, 1.1)
    assert np.asarray(tf["frames"]["camera"]["translation"]).shape == (len(tf["time_s"]), 3)
    images = series(reader, "/camera/image", 1.0, 1.1)
    assert images["format"] == ["jpeg"] * 5 and all(n > 1000 for n in images["bytes"])


def test_series_of_a_topic_the_log_lacks_is_empty_and_of_an_unknown_topic_refused(tmp_path):
    path = tmp_path / "joints.mcap"
    with LogWriter(path, {"bag": "x.mcap"}, source="hardware") as w:
        w.write("/hand/joints", 0, {"joints": [{"name": "a", "position": 1.0}]})
        w.write("/hand/joints", 10, {"joints": [{"name": "b", "effort": 2.0}, {"name": "a", "position": 3.0}]})
        w.write("/vision/curvature", 10, {"edges": [{"edge": "alpha", "markers_found": [True] * 4,
                                                     "markers_uv": [[0, 0]] * 4, "bend": 0.1, "bend_3d": 0.2,
                                                     "curvature_px": [0.0, 0.0], "sign": 1}]})
    reader = LogReader(path)
    joints = series(reader, "/hand/joints")
    assert joints == {"time_s": [0.0, 1e-8], "names": ["a", "b"], "position": [[1.0, None], [3.0, None]],
                      "velocity": [[None, None], [None, None]], "effort": [[None, None], [None, 2.0]]}
    curv = series(reader, "/vision/curvature")
    assert curv["alpha"]["bend_3d"] == [0.2] and curv["true_bend"] == {"alpha": [None], "beta": [None]}
    assert series(reader, "/sheet/state") == {"time_s": [], "grid": None, "positions": []}
    assert series(reader, "/events") == []
    with pytest.raises(InvalidParameter, match="topic"):
        series(reader, "/joint_states")


# --------------------------------------------------------------------------- hostile payloads

B64 = base64.b64encode
PNG = cv2.imencode(".png", np.zeros((4, 4), np.uint8))[1].tobytes()
JPEG = cv2.imencode(".jpg", np.zeros((8, 8), np.uint8))[1].tobytes()
SHEET = {"grid": [2, 2], "encoding": "float32-le-base64", "positions": B64(bytes(48)).decode()}


def huge_png(width: int, height: int) -> bytes:
    """A png whose header declares width × height (the rest is the 4×4 image's)."""
    import struct
    import zlib

    ihdr = b"IHDR" + struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return PNG[:8] + struct.pack(">I", 13) + ihdr + struct.pack(">I", zlib.crc32(ihdr)) + PNG[33:]


HOSTILE = [
    ("/sheet/state", b"not json", "not valid JSON"),
    ("/sheet/state", b"[1, 2]", "not an object"),
    ("/sheet/state", {"grid": [2, 2], "encoding": "float32-le-base64"}, "no field 'positions'"),
    ("/sheet/state", {**SHEET, "positions": "@@@@"}, "not valid base64"),
    ("/sheet/state", {**SHEET, "positions": B64(bytes(47)).decode()}, "47 bytes, not the 48"),
    ("/sheet/state", {**SHEET, "grid": [2]}, "grid has 1 items"),
    ("/sheet/state", {**SHEET, "grid": [2, -2]}, "outside"),
    ("/sheet/state", {**SHEET, "grid": [1 << 30, 1 << 30]}, "outside"),
    ("/sheet/state", {**SHEET, "grid": [2.0, 2]}, "not an integer"),
    ("/sheet/state", {**SHEET, "encoding": "float64"}, "encoding"),
    ("/camera/image", {"format": "jpeg", "data": "!!"}, "not valid base64"),
    ("/camera/image", {"format": "jpeg", "data": B64(b"hello world").decode()}, "not a jpeg or png"),
    ("/camera/image", {"format": "jpeg", "data": B64(PNG).decode()}, "format says jpeg but the data is a png"),
    ("/camera/image", {"format": "gif", "data": B64(PNG).decode()}, "not one of jpeg, png"),
    ("/camera/image", {"format": "png", "data": B64(PNG[:40]).decode()}, "do not decode"),
    ("/camera/image", {"format": "png", "data": B64(huge_png(100_000, 100_000)).decode()}, "refused"),
    ("/camera/image", {"format": "png", "data": B64(huge_png(0, 4)).decode()}, "refused"),
    ("/camera/image", {"format": "jpeg", "data": B64(JPEG[:2] + b"\xff\xda" + bytes(20)).decode()}, "no readable"),
    ("/camera/image", {"data": B64(PNG).decode()}, "no field 'format'"),
    ("/camera/annotations", {"circles": [{"position": {"x": 1}, "outline_color": {"r": 1, "g": 0}}]}, "no field 'y'"),
    ("/camera/annotations", {"circles": "x"}, "not a list"),
    ("/camera/annotations", {"points": [{"points": [{"x": 1, "y": "2"}]}]}, "not a number"),
    ("/tf", {"transforms": [{"parent_frame_id": "w", "child_frame_id": "c", "translation": {"x": 0, "y": 0, "z": 0},
                             "rotation": {"x": 0, "y": 0, "z": 0, "w": 0}}]}, "not a rotation"),
    ("/tf", {"transforms": [{"parent_frame_id": "w", "child_frame_id": "c", "translation": {"x": 0, "y": 0, "z": 1e400},
                             "rotation": {"x": 0, "y": 0, "z": 0, "w": 1}}]}, "not a rotation"),
    ("/tf", {"transforms": [{"child_frame_id": "c"}]}, "no field 'parent_frame_id'"),
    ("/hand/joints", {"joints": [{"position": 1.0}]}, "no field 'name'"),
    ("/hand/joints", {"joints": [{"name": "a", "position": "1.0"}]}, "not a number"),
    ("/hand/joints", {"joints": [{"name": "a", "position": True}]}, "not a number"),
    ("/hand/joints", {"joints": [{"name": "a", "position": 10 ** 400}]}, "too large"),
    ("/hand/joints", {"joints": {"name": "a"}}, "not a list"),
    ("/vision/curvature", {"edges": [{"edge": "gamma", "markers_found": []}]}, "not one of alpha, beta"),
    ("/vision/curvature", {"edges": [{"edge": "alpha", "markers_found": [True], "markers_uv": [[1, 2], [3, 4]]}]},
     "2 marker positions for 1 markers"),
    ("/vision/curvature", {"edges": [{"edge": "alpha", "markers_found": [1]}]}, "not true or false"),
    ("/vision/curvature", {"edges": [{"edge": "alpha", "markers_found": [], "sign": 3}]}, "outside"),
    ("/vision/curvature", {"edges": [{"edge": "beta", "markers_found": []}] * 2}, "listed twice"),
    ("/vision/curvature", {"edges": [], "true_bend": {"alpha": "x"}}, "not a number"),
    ("/vision/curvature", {}, "no field 'edges'"),
    ("/trial/phase", {"phase": "push", "shape": "Z"}, "not one of A, B, C, D, E"),
    ("/trial/phase", {"shape": "A"}, "no field 'phase'"),
    ("/trial/trigger", {"phase": "p", "reason": "trigger", "edge": "alpha", "time_s": None}, "not a number"),
    ("/trial/outcome", {"success": "yes", "failure": None, "shape_sequence": []}, "not true or false"),
    ("/trial/outcome", {"success": True, "failure": None}, "no field 'shape_sequence'"),
    ("/events", {"level": 9, "message": "m"}, "outside"),
    ("/events", {"level": 2}, "no field 'message'"),
]


@pytest.mark.parametrize("topic, payload, words", HOSTILE, ids=[f"{t}-{i}" for i, (t, _, _) in enumerate(HOSTILE)])
def test_a_hostile_payload_is_a_log_error_naming_the_topic_and_the_time(topic, payload, words):
    with pytest.raises(MessageError) as e:
        decode(msg(topic, payload, path="trial.mcap"))
    assert isinstance(e.value, LogError)
    text = str(e.value)
    assert text.startswith("trial.mcap: ") and f"the {topic} message at 1.234000 s" in text and words in text, text
    assert (e.value.topic, e.value.time_ns) == (topic, 1_234_000_000)
    with pytest.raises(MessageError, match=f"^{topic}: the message at 1.234000 s"):  # without a file: the topic first
        decode(msg(topic, payload))


def test_a_message_on_no_paperviz_topic_or_not_json_is_a_log_error():
    with pytest.raises(LogError, match="not one of the paperviz topics"):
        decode(LogMessage("/chatter", "std_msgs/msg/String", 0, b"\x00"))
    with pytest.raises(MessageError, match="'cdr', not JSON"):
        decode(LogMessage("/hand/joints", "sensor_msgs/msg/JointState", 0, b"\x00", "cdr"))


def _paths(obj, prefix=()):
    """Every (path, value) in a JSON tree, the root's children first."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield prefix + (k,), v
            yield from _paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:3]):  # the first items stand for the rest
            yield prefix + (i,), v
            yield from _paths(v, prefix + (i,))


def _set(obj, path, value):
    for key in path[:-1]:
        obj = obj[key]
    if value is KeyError:
        del obj[path[-1]]
    else:
        obj[path[-1]] = value


def test_any_field_of_any_real_message_replaced_by_junk_decodes_or_is_a_log_error(recorded):
    """Every field of one real message per topic, in turn deleted or replaced by a value of
    another kind: the decoder gives a result or a LogError, never another exception."""
    path, _, result = recorded
    reader = LogReader(path)
    samples = {}
    for m in reader.messages(start_s=result.trigger_times["swing-down"] - 0.005):  # every topic has spoken by then
        samples.setdefault(m.topic, m)
    assert set(samples) == set(TOPICS)
    junk = [KeyError, None, True, -1, 2 ** 70, 1e308, "", "x" * 3, [], [1, 2], {}, {"x": 1}]
    refused = tried = 0
    for topic, m in samples.items():
        data = m.data
        for where, _ in itertools.islice(_paths(data), 400):
            for value in junk:
                broken = copy.deepcopy(data)
                _set(broken, where, value)
                tried += 1
                try:
                    decode(LogMessage(topic, m.schema, m.time_ns, json.dumps(broken).encode()))
                except LogError as e:
                    assert topic in str(e)
                    refused += 1
    assert tried > 2000 and refused > tried // 3


def test_a_bad_message_in_a_log_stops_its_series_with_the_file_topic_and_time(tmp_path):
    path = tmp_path / "bad.mcap"
    with LogWriter(path, {"seed": 0}) as w:
        w.write("/sheet/state", 1_000_000, SHEET)
        w.write_raw("/sheet/state", 2_500_000, json.dumps({**SHEET, "positions": B64(bytes(40)).decode()}).encode())
    with pytest.raises(MessageError, match=r"bad\.mcap: the /sheet/state message at 0\.002500 s: positions hold 40"):
        series(LogReader(path), "/sheet/state")
    assert len(series(LogReader(path), "/sheet/state", end_s=0.002)["time_s"]) == 1


def test_a_converted_robot_bag_decodes_and_gives_its_series(write_bag, tmp_path):
    from paperviz.log.ros2.convert import import_bag

    t0, ms = 1_700_000_000_000_000_000, 1_000_000
    picture = np.random.default_rng(3).integers(0, 256, (24, 32, 3), dtype=np.uint8)
    header = {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": "camera"}
    records = []
    for i in range(5):
        records.append(("/joint_states", "sensor_msgs/msg/JointState",
                        {"header": header, "name": ["wrist", "index"], "position": [0.1 * i, -0.1 * i],
                         "velocity": [], "effort": [1.0]}, t0 + i * 10 * ms))
        records.append(("/camera/image/compressed", "sensor_msgs/msg/CompressedImage",
                        {"header": header, "format": "png", "data": cv2.imencode(".png", picture)[1].tobytes()},
                        t0 + i * 10 * ms + 5 * ms))
    out = tmp_path / "robot-log.mcap"
    import_bag(write_bag("robot.mcap", records), out)
    reader = LogReader(out)
    state = state_at(reader, 0.05)
    assert set(state) == {"/hand/joints", "/camera/image"}
    np.testing.assert_array_equal(state["/camera/image"].pixels, picture)
    assert state["/camera/image"].stamp_ns == t0 + 45 * ms  # a zero header stamp: the bag's log time
    joints = series(reader, "/hand/joints")
    assert joints["names"] == ["wrist", "index"] and joints["time_s"] == [0.0, 0.01, 0.02, 0.03, 0.04]
    assert joints["position"][2] == [pytest.approx(0.2), pytest.approx(-0.2)]
    assert joints["velocity"][0] == [None, None] and joints["effort"][0] == [1.0, None]
    assert series(reader, "/camera/image")["format"] == ["png"] * 5
    assert series(reader, "/vision/curvature")["time_s"] == [] and series(reader, "/trial/outcome") == []
    json.dumps([series(reader, t) for t in TOPICS], allow_nan=False)
