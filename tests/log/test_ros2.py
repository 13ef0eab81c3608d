"""Importing ROS 2 bags: what a user converting a robot's recording would find in the log.

Bags are written here with the ROS 2 encoder (mcap_ros2), converted, and the paperviz log
read back; the real rosbag2 test bags in the shared data are inspected and converted.
"""

from __future__ import annotations

import base64
import json
import math

import cv2
import jsonschema
import numpy as np
import pytest
from typer.testing import CliRunner

from paperviz.cli import app
from paperviz.errors import InvalidParameter
from paperviz.log.errors import BagImportError, LogError
from paperviz.log.reader import LogReader
from paperviz.log.ros2.bag import bag_topics, check_bag
from paperviz.log.ros2.convert import import_bag
from paperviz.log.ros2.messages import compressed_format
from paperviz.log.ros2.options import ImportOptions, VisionSetup
from paperviz.log.writer import LogWriter, partial_path
from paperviz.sim.setup import calibration_for

JOINT_STATE = "sensor_msgs/msg/JointState"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
IMAGE = "sensor_msgs/msg/Image"
T0 = 1_700_000_000_000_000_000  # a ROS wall-clock log time (ns)
MS = 1_000_000

runner = CliRunner()


# --------------------------------------------------------------------------- helpers


def header(stamp_ns: int = 0, frame_id: str = "") -> dict:
    return {"stamp": {"sec": stamp_ns // 1_000_000_000, "nanosec": stamp_ns % 1_000_000_000}, "frame_id": frame_id}


def joint_state(names, position=(), velocity=(), effort=(), stamp_ns: int = 0) -> dict:
    return {"header": header(stamp_ns), "name": list(names), "position": list(position),
            "velocity": list(velocity), "effort": list(effort)}


def raw_image(pixels: np.ndarray, encoding: str, pad: int = 0, bigendian: bool = False, stamp_ns: int = 0) -> dict:
    """A sensor_msgs/Image of pixels (H, W[, C]), rows padded by pad bytes."""
    h, w = pixels.shape[:2]
    data = pixels.astype(pixels.dtype.newbyteorder(">" if bigendian else "<")).reshape(h, -1).view(np.uint8)
    data = np.hstack([data, np.zeros((h, pad), np.uint8)]) if pad else data
    return {"header": header(stamp_ns, "camera"), "height": h, "width": w, "encoding": encoding,
            "is_bigendian": int(bigendian), "step": data.shape[1], "data": data.tobytes()}


def compressed_image(data: bytes, fmt: str, stamp_ns: int = 0) -> dict:
    return {"header": header(stamp_ns, "camera"), "format": fmt, "data": data}


def messages(path) -> dict[str, list]:
    """{topic: [(time_ns, data dict), …]} of a paperviz log."""
    out: dict[str, list] = {}
    for m in LogReader(path).messages():
        out.setdefault(m.topic, []).append((m.time_ns, m.data))
    return out


def decoded(image_message: dict) -> np.ndarray:
    return cv2.imdecode(np.frombuffer(base64.b64decode(image_message["data"]), np.uint8), cv2.IMREAD_UNCHANGED)


def foxglove_validator(shared_data, name: str) -> jsonschema.Draft202012Validator:
    schema = json.loads((shared_data / "foxglove-schemas" / f"{name}.json").read_text())
    return jsonschema.Draft202012Validator(schema)


def pattern(h: int = 48, w: int = 64, channels: int = 0, dtype=np.uint8) -> np.ndarray:
    """A reproducible test picture with distinct values per pixel and channel."""
    rng = np.random.default_rng(7)
    shape = (h, w, channels) if channels else (h, w)
    high = 65535 if dtype == np.uint16 else 255
    return rng.integers(0, high, size=shape, endpoint=True).astype(dtype)


def bent_sheet_frames(bend_rad: float, frames: int = 25) -> list[np.ndarray]:
    """Frames of the two-handed A4 trial's camera watching the sheet roll from flat until its
    α edge turns by bend_rad (> 0: convex toward the top side), rendered by FrameRenderer."""
    from paperviz.sim.config import TrialConfig
    from paperviz.sim.setup import describe
    from paperviz.vision.render import FrameRenderer

    setup = describe(TrialConfig(scenario="two-handed", paper="A4"))
    model = setup.model
    renderer = FrameRenderer(model, setup.camera, setup.layouts)
    out = []
    for i in range(frames):
        bend = bend_rad * i / (frames - 1)
        q = model.particle_q_rest.copy()
        if bend != 0.0:
            radius = model.spec.size_x_m / bend
            s = q[:, 0].copy()
            q[:, 0] = radius * np.sin(s / radius)
            q[:, 2] = radius * np.cos(s / radius) - radius
        out.append(renderer.render(q).copy())
    return out


def png(pixels: np.ndarray) -> bytes:
    return cv2.imencode(".png", pixels)[1].tobytes()


# --------------------------------------------------------------------------- joint states


def test_joint_states_round_trip_with_times_from_the_first_message(write_bag, tmp_path, shared_data):
    names = ["wrist", "index_mcp", "index_pip"]
    bag = write_bag("joints.mcap", [
        ("/joint_states", JOINT_STATE, joint_state(names, [0.1, -0.2, 0.3], [1.0, 2.0, 3.0], [0.5, 0.6, 0.7],
                                                  stamp_ns=T0 - 3 * MS), T0),
        ("/joint_states", JOINT_STATE, joint_state(names, [0.2, -0.1, 0.4]), T0 + 10 * MS),  # no velocity, effort
        ("/joint_states", JOINT_STATE, joint_state(names, [0.3], [], [math.nan, 1.0, 2.0]), T0 + 20 * MS),
    ])
    out = tmp_path / "joints-log.mcap"
    calls = []
    report = import_bag(bag, out, progress=lambda done, total: calls.append((done, total)))
    assert calls == [(1, 3), (2, 3), (3, 3)]

    joints = messages(out)["/hand/joints"]
    assert [t for t, _ in joints] == [0, 10 * MS, 20 * MS]
    first, second, third = (m for _, m in joints)
    assert first["joints"] == [
        {"name": "wrist", "position": 0.1, "velocity": 1.0, "effort": 0.5},
        {"name": "index_mcp", "position": -0.2, "velocity": 2.0, "effort": 0.6},
        {"name": "index_pip", "position": 0.3, "velocity": 3.0, "effort": 0.7},
    ]
    assert second["joints"][1] == {"name": "index_mcp", "position": -0.1}
    # a shorter array covers the first joints only; NaN (ROS's "unknown") is left out
    assert third["joints"] == [{"name": "wrist", "position": 0.3}, {"name": "index_mcp", "effort": 1.0},
                               {"name": "index_pip", "effort": 2.0}]
    # the header stamp is kept; a zero stamp falls back to the bag's log time
    assert first["timestamp"] == {"sec": (T0 - 3 * MS) // 10**9, "nsec": (T0 - 3 * MS) % 10**9}
    assert second["timestamp"] == {"sec": (T0 + 10 * MS) // 10**9, "nsec": (T0 + 10 * MS) % 10**9}
    validator = foxglove_validator(shared_data, "JointStates")
    for _, m in joints:
        validator.validate(m)
    assert report.mapping == {"/hand/joints": "/joint_states"}
    assert report.counts["/hand/joints"] == 3 and report.duration_ns == 20 * MS
    assert report.curvature == "no-frames"
    summary = LogReader(out).summary()
    assert summary.metadata["source"] == "hardware"
    assert summary.metadata["bag"] == "joints.mcap"
    assert json.loads(summary.metadata["topic_map"]) == {"/hand/joints": "/joint_states"}
    assert json.loads(summary.metadata["counts"])["/hand/joints"] == 3
    assert not partial_path(out).exists()


def test_the_first_message_of_any_topic_is_time_zero(write_bag, tmp_path):
    bag = write_bag("late-joints.mcap", [
        ("/chatter", "std_msgs/msg/String", {"data": "hello"}, T0),
        ("/joint_states", JOINT_STATE, joint_state(["a"], [1.0]), T0 + 5 * MS),
    ])
    out = tmp_path / "late.mcap"
    report = import_bag(bag, out)
    assert [t for t, _ in messages(out)["/hand/joints"]] == [5 * MS]
    assert report.skipped == ("/chatter",)


# --------------------------------------------------------------------------- camera frames


@pytest.mark.parametrize("encoding, pixels, pad, bigendian, expected", [
    ("mono8", pattern(), 0, False, lambda p: p),
    ("mono8", pattern(), 5, False, lambda p: p),  # rows padded past width: the step is honoured
    ("bgr8", pattern(channels=3), 0, False, lambda p: p),
    ("rgb8", pattern(channels=3), 3, False, lambda p: p[:, :, ::-1]),  # stored BGR, as OpenCV reads colour
    ("mono16", pattern(dtype=np.uint16), 0, False, lambda p: p),
    ("mono16", pattern(dtype=np.uint16), 2, True, lambda p: p),
])
def test_raw_images_become_png_frames_with_the_same_pixels(write_bag, tmp_path, shared_data, encoding, pixels, pad,
                                                           bigendian, expected):
    bag = write_bag("raw.mcap", [("/camera/image_raw", IMAGE, raw_image(pixels, encoding, pad, bigendian, T0), T0)])
    out = tmp_path / "raw-log.mcap"
    import_bag(bag, out)
    (t, frame), = messages(out)["/camera/image"]
    assert t == 0 and frame["format"] == "png" and frame["frame_id"] == "camera"
    np.testing.assert_array_equal(decoded(frame), expected(pixels))
    foxglove_validator(shared_data, "CompressedImage").validate(frame)


def test_compressed_jpeg_and_png_pass_through_and_other_codecs_become_png(write_bag, tmp_path):
    picture = pattern(channels=3)
    jpeg = cv2.imencode(".jpg", picture)[1].tobytes()
    bmp = cv2.imencode(".bmp", picture)[1].tobytes()
    bag = write_bag("compressed.mcap", [
        ("/cam/compressed", COMPRESSED, compressed_image(jpeg, "rgb8; jpeg compressed bgr8"), T0),
        ("/cam/compressed", COMPRESSED, compressed_image(png(picture), "png"), T0 + MS),
        ("/cam/compressed", COMPRESSED, compressed_image(bmp, "bmp"), T0 + 2 * MS),
    ])
    out = tmp_path / "compressed-log.mcap"
    import_bag(bag, out)
    frames = [m for _, m in messages(out)["/camera/image"]]
    assert [f["format"] for f in frames] == ["jpeg", "png", "png"]
    assert base64.b64decode(frames[0]["data"]) == jpeg  # jpeg is kept as recorded, not re-compressed
    np.testing.assert_array_equal(decoded(frames[1]), picture)
    np.testing.assert_array_equal(decoded(frames[2]), picture)  # bmp re-encoded losslessly


@pytest.mark.parametrize("ros_format, expected", [
    ("jpeg", "jpeg"), ("jpg", "jpeg"), ("png", "png"), ("rgb8; jpeg compressed bgr8", "jpeg"),
    ("bgr8; png compressed bgr8", "png"), ("16UC1; compressedDepth png", None), ("tiff", None), ("", None),
])
def test_compressed_format_names_the_codec(ros_format, expected):
    assert compressed_format(ros_format) == expected


def test_an_image_that_is_not_decodable_names_its_topic_and_leaves_no_file(write_bag, tmp_path):
    bag = write_bag("bad-image.mcap", [
        ("/cam", COMPRESSED, compressed_image(png(pattern()), "png"), T0),
        ("/cam", COMPRESSED, compressed_image(b"not a picture", "bmp"), T0 + MS),
    ])
    out = tmp_path / "bad-image-log.mcap"
    with pytest.raises(BagImportError) as err:
        import_bag(bag, out)
    assert err.value.topic == "/cam" and "message 1" in str(err.value)
    assert not out.exists() and not partial_path(out).exists()


def test_an_unknown_raw_encoding_is_named(write_bag, tmp_path):
    message = raw_image(pattern(), "mono8")
    message["encoding"] = "bayer_rggb8"
    bag = write_bag("bayer.mcap", [("/cam", IMAGE, message, T0)])
    with pytest.raises(BagImportError, match="bayer_rggb8"):
        import_bag(bag, tmp_path / "bayer-log.mcap")


# --------------------------------------------------------------------------- curvature from frames


@pytest.mark.parametrize("bend_rad, sign", [(0.8, 1), (-0.8, -1)])
def test_vision_adds_curvature_with_the_sign_of_the_bend(write_bag, tmp_path, shared_data, bend_rad, sign):
    frames = bent_sheet_frames(bend_rad)
    bag = write_bag("bent.mcap", [("/camera/image/compressed", COMPRESSED, compressed_image(png(f), "png"),
                                   T0 + i * 2 * MS) for i, f in enumerate(frames)])
    out = tmp_path / "bent-log.mcap"
    report = import_bag(bag, out, ImportOptions(vision=VisionSetup("two-handed", "A4"), calibrate=calibration_for))

    log = messages(out)
    curvature = log["/vision/curvature"]
    assert len(curvature) == len(frames) == len(log["/camera/image"])
    assert [t for t, _ in curvature] == [t for t, _ in log["/camera/image"]]  # one per frame, at its time
    last = {e["edge"]: e for e in curvature[-1][1]["edges"]}
    assert all(last["alpha"]["markers_found"]) and all(last["beta"]["markers_found"])
    assert last["alpha"]["sign"] == sign
    assert last["alpha"]["bend_3d"] == pytest.approx(bend_rad, rel=0.15)
    assert abs(last["beta"]["bend_3d"]) < 0.05  # the other edge stays straight
    assert all("true_bend" not in m for _, m in curvature)  # hardware: no ground truth
    assert report.curvature == "added" and report.frames_tracked == len(frames)
    assert report.counts["/vision/curvature"] == len(frames)
    assert json.loads(LogReader(out).summary().metadata["vision"]) == {"scenario": "two-handed", "paper": "A4"}


def test_frames_without_a_calibration_get_no_curvature_and_the_report_says_why(write_bag, tmp_path):
    bag = write_bag("frames.mcap", [("/cam", IMAGE, raw_image(pattern(), "mono8"), T0)])
    out = tmp_path / "frames-log.mcap"
    report = import_bag(bag, out)
    assert "/vision/curvature" not in messages(out)
    assert report.curvature == "no-calibration" and "calibration" in report.curvature_note


def test_frames_of_another_size_than_the_calibrated_camera_are_an_error(write_bag, tmp_path):
    bag = write_bag("small.mcap", [("/cam", IMAGE, raw_image(pattern(), "mono8"), T0)])
    out = tmp_path / "small-log.mcap"
    with pytest.raises(BagImportError, match=r"64×48 frame.*800×600") as err:
        import_bag(bag, out, ImportOptions(vision=VisionSetup("two-handed", "A4"), calibrate=calibration_for))
    assert err.value.topic == "/cam"
    assert not out.exists() and not partial_path(out).exists()


def test_an_unknown_scenario_or_paper_for_the_calibration_is_refused():
    with pytest.raises(InvalidParameter, match="scenario"):
        VisionSetup("three-handed", "A4")
    with pytest.raises(InvalidParameter, match="paper"):
        VisionSetup("one-handed", "A3")


# --------------------------------------------------------------------------- topic mapping


@pytest.fixture
def two_arms_bag(write_bag):
    return write_bag("two-arms.mcap", [
        ("/left/joint_states", JOINT_STATE, joint_state(["left_wrist"], [0.1]), T0),
        ("/right/joint_states", JOINT_STATE, joint_state(["right_wrist"], [0.2]), T0 + MS),
        ("/cam", IMAGE, raw_image(pattern(), "mono8"), T0 + 2 * MS),
    ])


def test_two_topics_of_one_type_need_a_choice(two_arms_bag, tmp_path):
    with pytest.raises(LogError, match=r"2 joint-state topics: /left/joint_states, /right/joint_states.*joints-topic"):
        import_bag(two_arms_bag, tmp_path / "out.mcap")


def test_the_mapped_topics_are_the_ones_imported(two_arms_bag, tmp_path):
    out = tmp_path / "right.mcap"
    report = import_bag(two_arms_bag, out, ImportOptions(joints_topic="/right/joint_states", image_topic="/cam"))
    (t, m), = messages(out)["/hand/joints"]
    assert m["joints"] == [{"name": "right_wrist", "position": 0.2}] and t == MS
    assert report.mapping == {"/hand/joints": "/right/joint_states", "/camera/image": "/cam"}
    assert report.skipped == ("/left/joint_states",)


def test_a_missing_mapped_topic_is_named(two_arms_bag, tmp_path):
    with pytest.raises(BagImportError) as err:
        import_bag(two_arms_bag, tmp_path / "out.mcap", ImportOptions(joints_topic="/joints", image_topic="/cam"))
    assert err.value.topic == "/joints" and "not in the bag" in str(err.value)
    assert "/left/joint_states" in str(err.value)  # the topics there are


def test_a_mapped_topic_of_the_wrong_type_is_named(two_arms_bag, tmp_path):
    with pytest.raises(BagImportError, match=r"'/cam'.*carries sensor_msgs/msg/Image, not sensor_msgs/msg/JointState"):
        import_bag(two_arms_bag, tmp_path / "out.mcap", ImportOptions(joints_topic="/cam"))


def test_an_undecodable_topic_stops_the_import_unless_it_is_skipped(write_bag, tmp_path, msg_definitions):
    from mcap.reader import make_reader
    from mcap.writer import Writer

    source = write_bag("joints.mcap", [("/joint_states", JOINT_STATE, joint_state(["wrist"], [0.5]), T0)])
    with open(source, "rb") as f:
        (_, _, cdr), = make_reader(f).iter_messages()
    path = tmp_path / "mixed.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2", library="test")
        joints = writer.register_channel("/joint_states", "cdr", writer.register_schema(
            JOINT_STATE, "ros2msg", msg_definitions[JOINT_STATE].encode()))
        chatter = writer.register_channel("/chatter", "wrong_format", writer.register_schema(
            "std_msgs/msg/String", "ros2msg", b"string data\n"))
        writer.add_message(joints, log_time=T0, publish_time=T0, data=cdr.data)
        writer.add_message(chatter, log_time=T0 + MS, publish_time=T0 + MS, data=b"hello")
        writer.finish()
    out = tmp_path / "mixed-log.mcap"
    with pytest.raises(BagImportError) as err:
        import_bag(path, out)
    assert err.value.topic == "/chatter" and "wrong_format" in err.value.cause and "--skip-undecodable" in err.value.cause
    result = runner.invoke(app, ["convert", str(path), str(out), "--skip-undecodable"])
    assert result.exit_code == 0, result.output
    assert messages(out)["/hand/joints"][0][1]["joints"] == [{"name": "wrist", "position": 0.5}]


# --------------------------------------------------------------------------- the real rosbag2 bags


@pytest.mark.parametrize("name, expected", [
    ("talker.mcap", [("/rosout", "rcl_interfaces/msg/Log", 10), ("/parameter_events", "rcl_interfaces/msg/ParameterEvent", 0),
                     ("/topic", "std_msgs/msg/String", 10)]),
    ("cdr_test_0.mcap", [("/test_topic", "test_msgs/msg/BasicTypes", 3), ("/array_topic", "test_msgs/msg/Arrays", 4)]),
    ("rewriter_b_0.mcap", [("c_strings", "test_msgs/msg/Strings", 50), ("a_empty", "test_msgs/msg/Empty", 25)]),
])
def test_the_decodable_real_bags_list_their_topics_and_every_message_decodes(shared_data, name, expected):
    path = shared_data / "rosbag2" / name
    listed = bag_topics(path)
    assert [(t.name, t.ros_type, t.message_count) for t in listed] == expected
    assert all(t.decodable and t.serialization == "cdr" for t in listed)
    assert [(t.name, t.message_count) for t in check_bag(path)] == [(n, c) for n, _, c in expected]


@pytest.mark.parametrize("name, topic, cause", [
    ("only_services.mcap", "/add_two_ints/_service_event", "service or action definition"),
    ("wrong_rmw_test_0.mcap", "/test_topic", "serialized as 'wrong_format'"),
])
def test_the_undecodable_real_bags_name_the_topic_and_the_cause(shared_data, capsys, name, topic, cause):
    path = shared_data / "rosbag2" / name
    assert not next(t for t in bag_topics(path) if t.name == topic).decodable
    with pytest.raises(BagImportError) as err:
        check_bag(path)
    assert err.value.topic == topic and cause in err.value.cause
    assert topic in str(err.value) and cause in str(err.value)
    assert capsys.readouterr() == ("", "")  # the library prints nothing (the ROS parser's complaints included)


@pytest.mark.parametrize("name, topic, cause", [
    ("only_services.mcap", "/add_two_ints/_service_event", "service or action definition"),
    ("wrong_rmw_test_0.mcap", "/test_topic", "wrong_format"),
])
def test_convert_on_an_undecodable_real_bag_fails_with_one_line(shared_data, tmp_path, name, topic, cause):
    out = tmp_path / "out.mcap"
    result = runner.invoke(app, ["convert", str(shared_data / "rosbag2" / name), str(out)])
    assert result.exit_code == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert topic in lines[0] and cause in lines[0]
    assert "Traceback" not in result.output and not out.exists()


@pytest.mark.parametrize("name", ["talker.mcap", "cdr_test_0.mcap", "rewriter_b_0.mcap"])
def test_convert_on_a_real_bag_without_robot_data_says_there_is_nothing_to_import(shared_data, tmp_path, name):
    out = tmp_path / "out.mcap"
    result = runner.invoke(app, ["convert", str(shared_data / "rosbag2" / name), str(out)])
    assert result.exit_code == 1
    (line,) = result.stderr.strip().splitlines()
    assert "nothing to import" in line and "JointState" in line
    assert bag_topics(shared_data / "rosbag2" / name)[0].name in line  # what the bag does hold
    assert not out.exists()


# --------------------------------------------------------------------------- the command


def test_convert_writes_the_log_and_prints_one_line(two_arms_bag, tmp_path):
    out = tmp_path / "converted.mcap"
    result = runner.invoke(app, ["convert", str(two_arms_bag), str(out), "--joints-topic", "/left/joint_states"])
    assert result.exit_code == 0, result.output
    (line,) = result.stdout.strip().splitlines()
    assert "/hand/joints 1" in line and "/camera/image 1" in line and "--scenario" in line
    assert messages(out)["/hand/joints"][0][1]["joints"][0]["name"] == "left_wrist"


def test_convert_with_a_scenario_adds_curvature(write_bag, tmp_path):
    frames = bent_sheet_frames(0.8, frames=10)
    bag = write_bag("bent.mcap", [("/cam", IMAGE, raw_image(f, "mono8"), T0 + i * 2 * MS) for i, f in enumerate(frames)])
    out = tmp_path / "bent-log.mcap"
    result = runner.invoke(app, ["convert", str(bag), str(out), "--scenario", "two-handed", "--paper", "A4"])
    assert result.exit_code == 0, result.output
    assert "/vision/curvature 10" in result.stdout and "curvature added" in result.stdout


@pytest.mark.parametrize("args, words, code", [
    (["--joints-topic", "/nowhere"], ["/nowhere", "not in the bag"], 1),  # the bag lacks it: exit 1
    (["--scenario", "sideways"], ["scenario", "two-handed"], 2),  # a bad value whatever the bag: exit 2
])
def test_convert_with_bad_options_fails_with_one_line(two_arms_bag, tmp_path, args, words, code):
    result = runner.invoke(app, ["convert", str(two_arms_bag), str(tmp_path / "out.mcap"), *args])
    assert result.exit_code == code
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("error: ") and all(w in line for w in words)


# --------------------------------------------------------------------------- damaged input


def test_a_file_that_is_not_an_mcap_is_a_log_error(tmp_path):
    path = tmp_path / "notes.mcap"
    path.write_text("sqlite format 3 — a .db3 bag, say\n")
    with pytest.raises(LogError, match="not an MCAP file"):
        bag_topics(path)
    result = runner.invoke(app, ["convert", str(path), str(tmp_path / "out.mcap")])
    assert result.exit_code == 1 and "not an MCAP file" in result.stderr and "Traceback" not in result.output


def test_an_empty_or_missing_file_is_a_log_error(tmp_path):
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(LogError, match="is empty"):
        check_bag(empty)
    with pytest.raises(LogError, match="does not exist"):
        import_bag(tmp_path / "missing.mcap", tmp_path / "out.mcap")


@pytest.mark.parametrize("keep", [0.3, 0.6, 0.97])
def test_a_truncated_bag_is_a_log_error_and_writes_nothing(shared_data, tmp_path, keep):
    data = (shared_data / "rosbag2" / "talker.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(LogError, match="truncated or damaged") as err:
        check_bag(cut)
    assert "mcap recover" in str(err.value)
    with pytest.raises(LogError, match="truncated or damaged"):
        import_bag(cut, tmp_path / "out.mcap")
    assert not (tmp_path / "out.mcap").exists()


def test_message_data_that_does_not_fit_its_schema_names_the_topic(tmp_path, msg_definitions):
    from mcap.writer import Writer

    path = tmp_path / "corrupt.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema(JOINT_STATE, "ros2msg", msg_definitions[JOINT_STATE].encode())
        channel = writer.register_channel("/joint_states", "cdr", schema)
        # a CDR header, then a header stamp cut short
        writer.add_message(channel, log_time=T0, publish_time=T0, data=b"\x00\x01\x00\x00\x07")
        writer.finish()
    with pytest.raises(BagImportError) as err:
        check_bag(path)
    assert err.value.topic == "/joint_states" and "message 0" in err.value.cause and JOINT_STATE in err.value.cause
    out = tmp_path / "out.mcap"
    out.write_bytes(b"the previous log")
    with pytest.raises(BagImportError):
        import_bag(path, out)
    assert out.read_bytes() == b"the previous log"  # a failed import leaves the old file as it was
    assert not partial_path(out).exists()


def test_a_paperviz_log_is_not_taken_for_a_bag(tmp_path):
    log = tmp_path / "trial.mcap"
    with LogWriter(log, {"seed": 0}) as w:
        w.write("/events", 0, {"timestamp": {"sec": 0, "nsec": 0}, "level": 2, "message": "start", "name": "trial",
                               "file": "", "line": 0})
    with pytest.raises(LogError, match="profile ''.*not a rosbag2"):
        bag_topics(log)


def test_an_output_the_writer_cannot_take_is_refused_before_reading(two_arms_bag, tmp_path):
    with pytest.raises(InvalidParameter, match="other than the bag"):
        import_bag(two_arms_bag, two_arms_bag)
    with pytest.raises(InvalidParameter, match=r"\.mcap"):
        import_bag(tmp_path / "missing.mcap", tmp_path / "out.json")
    with pytest.raises(LogError, match="does not exist"):
        import_bag(two_arms_bag, tmp_path / "no" / "such" / "out.mcap")


@pytest.mark.parametrize("name, topic", [("only_services.mcap", "/add_two_ints/_service_event"),
                                         ("wrong_rmw_test_0.mcap", "/test_topic")])
def test_inspect_on_a_real_bag_that_cannot_be_decoded_ends_with_one_error_naming_the_topic(shared_data, name, topic):
    from typer.testing import CliRunner

    from paperviz.cli import app

    out = CliRunner().invoke(app, ["inspect", str(shared_data / "rosbag2" / name)])
    assert out.exit_code == 1 and out.stdout == ""
    (line,) = out.stderr.strip().splitlines()
    assert line.startswith("error: ") and repr(topic) in line and "Traceback" not in out.output


@pytest.mark.parametrize("name, topics", [("talker.mcap", {"/topic": 10, "/rosout": 10}),
                                          ("cdr_test_0.mcap", {"/test_topic": 3, "/array_topic": 4}),
                                          ("rewriter_b_0.mcap", {"c_strings": 50, "a_empty": 25})])
def test_inspect_on_a_decodable_real_bag_lists_its_topics_and_messages(shared_data, name, topics):
    import json

    from typer.testing import CliRunner

    from paperviz.cli import app

    out = CliRunner().invoke(app, ["inspect", str(shared_data / "rosbag2" / name), "--json"])
    assert out.exit_code == 0, out.output
    counts = {t["name"]: t["messages"] for t in json.loads(out.stdout)["topics"]}
    assert topics.items() <= counts.items()
