"""The synthetic robot bag (sessions/robot-one-handed-A4-synthetic.mcap, made by
tools/make_robot_bag.py) and converting a raw upload for replay (convert_for_replay).

What a presenter uploading a robot's bag relies on: a rosbag2 any ROS 2 tool decodes, the
robot's rates and the camera's imperfections, a label saying it is synthetic, and a
converted log whose curvature shows the edge going straight when the trial's trigger fired.

Cost: the module runs the tool twice into a tmp folder (a whole simulated trial with its
camera, ~5 s each) — once for the trial's trigger time, twice for the same bytes; the rest
reads the committed file (~1 s to convert).
"""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from paperviz.log.errors import BagImportError
from paperviz.log.reader import LogReader
from paperviz.log.ros2.convert import import_bag
from paperviz.log.ros2.options import NothingToImport, VisionSetup
from paperviz.log.ros2.upload import convert_for_replay
from paperviz.log.writer import partial_path
from paperviz.sim.config import TrialConfig
from paperviz.sim.setup import calibration_for
from paperviz.sim.trial import Trial

REPO = Path(__file__).resolve().parents[2]
BAG = REPO / "sessions" / "robot-one-handed-A4-synthetic.mcap"
TOOL = REPO / "tools" / "make_robot_bag.py"
MAX_BYTES = 3_000_000
MS = 1_000_000
JOINT_STATE = "sensor_msgs/msg/JointState"
COMPRESSED = "sensor_msgs/msg/CompressedImage"


def _tool():
    spec = importlib.util.spec_from_file_location("make_robot_bag", TOOL)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up while being made
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def tool():
    return _tool()


@pytest.fixture(scope="module")
def made(tool, tmp_path_factory):
    """The tool run afresh: the bag and the simulated trial's result."""
    return tool.make(tmp_path_factory.mktemp("robot") / "robot.mcap")


@pytest.fixture(scope="module")
def bag():
    """The committed bag read with the mcap reader and the ROS 2 decoder: header, summary,
    metadata, and per topic [(log ns, publish ns, stamp ns, decoded message)]."""
    assert BAG.is_file(), f"{BAG} is missing: run tools/make_robot_bag.py"
    with open(BAG, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header, summary = reader.get_header(), reader.get_summary()
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        topics: dict[str, list] = {}
        for _schema, channel, message, ros in reader.iter_decoded_messages():
            stamp = ros.header.stamp.sec * 1_000_000_000 + ros.header.stamp.nanosec
            topics.setdefault(channel.topic, []).append((message.log_time, message.publish_time, stamp, ros))
    return {"header": header, "summary": summary, "metadata": metadata, "topics": topics}


@pytest.fixture(scope="module")
def label(bag):
    return bag["metadata"]["paperviz.synthetic"]


@pytest.fixture(scope="module")
def converted(tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "robot-replay.mcap"
    return convert_for_replay(BAG, out, calibrate=calibration_for), out


def stamps_s(bag, label, topic: str) -> np.ndarray:
    """A topic's header stamps in s of trial time (the label's trial start is t = 0)."""
    start = int(label["trial_start_ns"])
    return np.array([(stamp - start) / 1e9 for _, _, stamp, _ in bag["topics"][topic]])


# --------------------------------------------------------------------------- the bag


def test_the_bag_is_a_rosbag2_of_cdr_messages_that_ros2_decodes(bag):
    assert bag["header"].profile == "ros2"
    summary = bag["summary"]
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    types = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
    assert types == {"/joint_states": JOINT_STATE, "/camera/image/compressed": COMPRESSED,
                     "/camera/camera_info": "sensor_msgs/msg/CameraInfo"}
    decoded = {topic: len(v) for topic, v in bag["topics"].items()}
    assert decoded == {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}


def test_the_file_is_a_small_sample(bag):
    assert BAG.stat().st_size < MAX_BYTES, f"{BAG.name} is {BAG.stat().st_size / 1e6:.2f} MB, over 3 MB"


def test_the_label_says_synthetic_and_what_it_was_made_from(label):
    assert label["synthetic"] == "true"
    assert label["made_by"] == "tools/make_robot_bag.py"
    config = json.loads(label["from"])
    assert TrialConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in config.items()}) == \
        TrialConfig("one-handed", "vision", "A4", seed=0)
    assert (label["scenario"], label["paper"]) == ("one-handed", "A4")
    assert int(label["trial_start_ns"]) > 1_500_000_000 * 10**9  # ROS time: a date after 2017


def test_joint_states_at_1khz_over_the_whole_trial_under_the_drivers_names(bag, label, made):
    t = stamps_s(bag, label, "/joint_states")
    period = np.diff(t)
    assert np.median(period) == pytest.approx(1e-3, abs=1e-6)
    assert np.all(np.abs(period - 1e-3) < 20e-6)  # a real-time servo loop: µs of jitter, no gaps
    assert t[0] < 0.005 and t[-1] > made.result.sim_s - 0.002  # the whole trial
    ros = bag["topics"]["/joint_states"][0][3]
    joint_map = json.loads(label["joint_map"])
    assert list(ros.name) == list(joint_map)  # the driver's names, mapped in the label
    assert set(joint_map.values()) == set(Trial(TrialConfig("one-handed", "vision", "A4")).setup.joint_names)
    # an encoder's counts: every position is a whole number of 2π/2^17 steps
    lsb = 2 * math.pi / 2**17
    positions = np.array([m.position for *_, m in bag["topics"]["/joint_states"]])
    assert np.abs(positions / lsb - np.rint(positions / lsb)).max() < 1e-6
    assert np.ptp(positions, axis=0).max() > 1.0  # the arm swings (rad)


def test_camera_at_500fps_with_jitter_and_a_few_dropped_frames(bag, label):
    t = stamps_s(bag, label, "/camera/image/compressed")
    period = np.diff(t)
    near = period[np.abs(period - 2e-3) < 0.5e-3]
    assert len(near) > 0.95 * len(period) and np.median(near) == pytest.approx(2e-3, abs=5e-6)
    jitter = np.abs(near - 2e-3)
    assert jitter.max() > 10e-6 and jitter.max() < 200e-6  # tens of µs, not exactly 2 ms
    gaps = period[period > 3e-3]
    dropped = json.loads(label["camera"])["dropped_at_s"]
    assert 1 <= len(gaps) <= 10 and len(gaps) == len(dropped)
    assert np.allclose(gaps, 4e-3, atol=0.2e-3)  # one frame missing each time
    assert 1.05 < t[0] < 1.2 and 1.7 < t[-1] < 1.85 and 1.356 - t[0] > 0.1  # the swing, the trigger inside


def test_frames_are_800x600_jpeg_with_noise(bag):
    frames = bag["topics"]["/camera/image/compressed"]
    ros = frames[len(frames) // 2][3]
    assert "jpeg" in ros.format and ros.header.frame_id
    pixels = cv2.imdecode(np.frombuffer(bytes(ros.data), np.uint8), cv2.IMREAD_UNCHANGED)
    assert pixels.shape == (600, 800) and pixels.dtype == np.uint8  # the size the calibration expects
    background = pixels[20:120, 20:120].astype(float)  # a corner of the table, away from the sheet
    assert 0.2 < background.std() < 5.0  # sensor noise through JPEG, not a flat render


def test_log_times_come_after_the_stamps_by_a_transport_latency(bag):
    for topic, messages in bag["topics"].items():
        latency = np.array([log - stamp for log, _, stamp, _ in messages])
        assert latency.min() > 0 and latency.max() < 5 * MS, topic
        assert all(stamp <= publish <= log for log, publish, stamp, _ in messages), topic
        logs = [log for log, *_ in messages]
        assert logs == sorted(logs), topic


def test_a_rerun_of_the_tool_gives_the_same_bytes(made, tool, tmp_path):
    again = tool.make(tmp_path / "robot.mcap")
    assert again.path.read_bytes() == made.path.read_bytes()
    assert made.size_bytes < MAX_BYTES


# --------------------------------------------------------------------------- converted for replay


@pytest.fixture(scope="module")
def simulated_tracking():
    """(time s, all four dots found) at every frame of the simulated camera on the trial the
    bag was made from (one-handed, vision, A4, seed 0)."""
    trial = Trial(TrialConfig("one-handed", "vision", "A4", seed=0))
    return [(f.time_s, f.vision.markers_found) for f in trial.frames() if f.vision is not None]


def test_convert_for_replay_gives_a_hardware_log_labelled_synthetic(converted, bag, label, simulated_tracking):
    report, out = converted
    summary = LogReader(out).summary()
    assert summary.indexed and not partial_path(out).exists()
    counts = {t.name: t.messages for t in summary.topics}
    n_images = len(bag["topics"]["/camera/image/compressed"])
    assert counts == {"/hand/joints": len(bag["topics"]["/joint_states"]), "/camera/image": n_images,
                      "/vision/curvature": n_images}
    meta = summary.metadata
    assert meta["source"] == "hardware" and meta["synthetic"] == "true"
    assert json.loads(meta["bag_label"])["made_by"] == "tools/make_robot_bag.py"
    assert json.loads(meta["vision"]) == {"scenario": "one-handed", "paper": "A4"}
    assert report.synthetic and report.curvature == "added" and report.clock == "stamp"
    assert report.acquired_frames[:1] == (0,)  # the camera starts mid-trial: the dots are searched for
    # As many frames tracked as the simulated camera tracked over the same stretch, give or take
    # the few the bag drops or its JPEG smears: the simulated camera itself loses the dots for
    # about a third of them (the fastest part of the swing and the whip after the arm stops).
    t = stamps_s(bag, label, "/camera/image/compressed")
    first, last = t[0], t[-1]
    simulated = sum(found for at, found in simulated_tracking if first - 1e-6 <= at <= last + 1e-6)
    assert report.frames_tracked >= simulated - 0.05 * n_images, (report.frames_tracked, simulated, n_images)
    assert any("synthetic" in n for n in report.notes)
    # joints under paperviz's names, in trial time (the first sample at the trial's 2 ms)
    first = next(iter(LogReader(out).messages("/hand/joints")))
    assert first.time_s == pytest.approx(0.002, abs=10e-6)
    assert {j["name"] for j in first.data["joints"]} == set(json.loads(meta["joint_names_from_bag"]).values())


def test_the_beta_edge_goes_straight_when_the_simulated_trigger_fired(converted, made):
    _, out = converted
    trace = []
    for m in LogReader(out).messages("/vision/curvature", 1.30, 1.50):
        (beta,) = [e for e in m.data["edges"] if e["edge"] == "beta"]
        if all(beta["markers_found"]) and beta["bend_3d"] is not None:
            trace.append((m.time_s, beta["bend_3d"]))
    crossings = [(t0 + (t1 - t0) * b0 / (b0 - b1), b0, b1)
                 for (t0, b0), (t1, b1) in zip(trace, trace[1:]) if b0 * b1 < 0]
    assert len(crossings) == 1, crossings
    (t_straight, before, after), = crossings
    assert before > 0 > after  # convex toward the printed side, then the other way: through straight
    trigger_s = made.result.trigger_times["swing-down"]
    assert abs(t_straight - trigger_s) < 0.005, (t_straight, trigger_s)


def test_import_bag_on_the_robot_bag_keeps_its_contract(tmp_path, bag):
    out = tmp_path / "plain.mcap"
    report = import_bag(BAG, out)
    assert report.curvature == "no-calibration" and report.clock == "log" and not report.synthetic
    first_log = min(messages[0][0] for messages in bag["topics"].values())
    assert report.start_ns == first_log  # t = 0 at the bag's first message, times are log times
    joints = list(LogReader(out).messages("/hand/joints", 0.0, 0.0015))
    assert joints[0].time_ns == bag["topics"]["/joint_states"][0][0] - first_log
    assert joints[0].data["joints"][0]["name"] == "arm_pitch_joint"  # the bag's names, unmapped
    assert "synthetic" not in LogReader(out).summary().metadata


def test_a_given_calibration_wins_over_the_label(tmp_path):
    report = convert_for_replay(BAG, tmp_path / "two.mcap", vision=VisionSetup("two-handed", "A4"),
                                calibrate=calibration_for)
    assert report.vision == VisionSetup("two-handed", "A4")
    assert json.loads(LogReader(tmp_path / "two.mcap").summary().metadata["vision"])["scenario"] == "two-handed"


# --------------------------------------------------------------------------- uploads that are not this bag


def test_a_real_bag_without_robot_topics_is_refused_with_how_to_convert_by_hand(shared_data, tmp_path):
    out = tmp_path / "talker.mcap"
    with pytest.raises(BagImportError) as err:
        convert_for_replay(shared_data / "rosbag2" / "talker.mcap", out, calibrate=calibration_for)
    assert isinstance(err.value, NothingToImport)
    text = str(err.value)
    assert "nothing to replay" in text and "/rosout" in text  # what it holds
    assert "paperviz convert talker.mcap" in text and "--scenario" in text and "--paper" in text
    assert not out.exists() and not partial_path(out).exists()


def _header(stamp_ns: int, frame_id: str = "") -> dict:
    return {"stamp": {"sec": stamp_ns // 10**9, "nanosec": stamp_ns % 10**9}, "frame_id": frame_id}


T0 = 1_700_000_000 * 10**9


def test_frames_without_a_label_come_without_curvature_and_a_note_says_how_to_add_it(write_bag, tmp_path):
    jpeg = cv2.imencode(".jpg", np.full((48, 64), 90, np.uint8))[1].tobytes()
    path = write_bag("unlabelled.mcap", [
        ("/joint_states", JOINT_STATE, {"header": _header(T0 - 100_000), "name": ["wrist"], "position": [0.1],
                                        "velocity": [], "effort": []}, T0),
        ("/cam/compressed", COMPRESSED, {"header": _header(T0 + MS, "cam"), "format": "jpeg", "data": jpeg},
         T0 + 2 * MS),
    ])
    out = tmp_path / "unlabelled-replay.mcap"
    report = convert_for_replay(path, out, calibrate=calibration_for)
    assert report.curvature == "no-calibration" and not report.synthetic
    assert any("--scenario" in n and "paperviz convert" in n for n in report.notes)
    # stamps on the log's clock: the log keeps them, from the earliest
    assert report.clock == "stamp" and report.start_ns == T0 - 100_000
    times = {m.topic: m.time_ns for m in LogReader(out).messages()}
    assert times == {"/hand/joints": 0, "/camera/image": MS + 100_000}
    meta = LogReader(out).summary().metadata
    assert meta["source"] == "hardware" and "synthetic" not in meta


def test_stamps_on_another_clock_fall_back_to_log_times(write_bag, tmp_path):
    path = write_bag("device-clock.mcap", [  # a driver stamping with the device's time since boot
        ("/joint_states", JOINT_STATE, {"header": _header(42 * 10**9 + k * MS), "name": ["wrist"],
                                        "position": [0.1 * k], "velocity": [], "effort": []}, T0 + k * MS)
        for k in range(3)])
    report = convert_for_replay(path, tmp_path / "device-clock-replay.mcap", calibrate=calibration_for)
    assert report.clock == "log" and report.start_ns == T0
    assert any("another clock" in n for n in report.notes)
    assert [m.time_ns for m in LogReader(tmp_path / "device-clock-replay.mcap").messages()] == [0, MS, 2 * MS]


def test_two_joint_topics_are_refused_with_how_to_choose(write_bag, tmp_path):
    path = write_bag("two-arms.mcap", [
        (topic, JOINT_STATE, {"header": _header(T0), "name": ["wrist"], "position": [0.1], "velocity": [],
                              "effort": []}, T0)
        for topic in ("/left/joint_states", "/right/joint_states")])
    with pytest.raises(BagImportError, match=r"2 joint-state topics.*paperviz convert two-arms\.mcap.*--joints-topic"):
        convert_for_replay(path, tmp_path / "out.mcap", calibrate=calibration_for)
