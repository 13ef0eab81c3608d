"""Listing recordings: summarize() says what a file is from its summary section and metadata
alone, falls back to the outcome message in older logs, and never crashes on a bad file."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

import paperviz.log.records as records_module
from paperviz.log.errors import LogError
from paperviz.log.reader import LogReader
from paperviz.log.ros2.convert import import_bag
from paperviz.log.sessions import SessionSummary, summarize
from paperviz.log.writer import LogWriter, partial_path

SESSIONS = Path(__file__).resolve().parents[2] / "sessions"
SAMPLE = SESSIONS / "one-handed-A4-vision.mcap"
T0 = 1_700_000_000_000_000_000
MS = 1_000_000


@pytest.fixture
def no_chunk(monkeypatch):
    def never(*args, **kwargs):
        raise AssertionError("a chunk was decompressed")

    monkeypatch.setattr(records_module, "decompress_chunk", never)


def without_outcome_record(src: Path, dst: Path) -> None:
    """The same log as written before the outcome record existed: every record but that one."""
    with open(src, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        metadata = [m for m in reader.iter_metadata() if m.name != "paperviz.outcome"]
        messages = [(c, m) for _, c, m in reader.iter_messages(log_time_order=False)]
    with open(dst, "wb") as out:
        w = Writer(out, compression=CompressionType.ZSTD)
        w.start()
        for md in metadata:
            w.add_metadata(md.name, md.metadata)
        ids = {}
        for cid, c in sorted(summary.channels.items()):
            s = summary.schemas[c.schema_id]
            ids[cid] = w.register_channel(c.topic, c.message_encoding, w.register_schema(s.name, s.encoding, s.data))
        for c, m in messages:
            w.add_message(ids[c.id], m.log_time, m.data, m.publish_time, m.sequence)
        w.finish()


def test_a_summary_reads_no_chunk_and_says_what_the_trial_was(no_chunk):
    s = summarize(SAMPLE)
    assert isinstance(s, SessionSummary)
    assert (s.operation, s.paper, s.trigger, s.seed, s.program) == ("one-handed", "A4", "vision", 0, "one-handed")
    assert (s.success, s.failure, s.shape_sequence) == (True, None, ("D", "E", "C", "A"))
    assert s.outcome_from == "metadata" and s.source == "simulator" and not s.synthetic
    assert s.indexed and not s.recovered and s.note is None
    assert s.duration_s == pytest.approx(2.557) and s.end_s == pytest.approx(2.559)
    assert s.has("/camera/image") and s.topics["/trial/outcome"] == 1 and not s.has("/no/such")
    assert s.name == "one-handed-A4-vision" and s.size_bytes == SAMPLE.stat().st_size
    assert s.label == "one-handed A4 vision · success, D→E→C→A · 2.56 s"
    d = json.loads(json.dumps(s.to_dict(), allow_nan=False))
    assert d["outcome"] == {"success": True, "failure": None, "shape_sequence": ["D", "E", "C", "A"]}
    assert d["topics"] == s.topics and d["label"] == s.label and d["recovered"] is False


def test_an_older_log_without_the_outcome_record_reads_its_outcome_message_one_chunk(tmp_path):
    old = tmp_path / "old.mcap"
    without_outcome_record(SAMPLE, old)
    assert not any(k.startswith("paperviz.outcome") for k in LogReader(old).summary().metadata)
    reader = LogReader(old)
    s = summarize(old, reader)
    assert s.outcome_from == "message" and reader.chunks_read == 1
    new = summarize(SAMPLE)
    same = ("operation", "paper", "trigger", "success", "failure", "shape_sequence", "duration_s", "topics", "label")
    assert {k: getattr(s, k) for k in same} == {k: getattr(new, k) for k in same}


def test_a_truncated_or_unfinished_log_is_summarised_as_recovered(tmp_path):
    data = SAMPLE.read_bytes()
    for fraction in (0.5, 0.9):
        cut = tmp_path / f"cut-{fraction}.mcap"
        cut.write_bytes(data[: int(len(data) * fraction)])
        s = summarize(cut)
        assert s.recovered and not s.indexed and "recovered" in s.note
        assert s.operation == "one-handed" and s.duration_s < 2.55
        assert "damaged or unfinished" in s.label
    partial = partial_path(tmp_path / "killed.mcap")
    partial.write_bytes(data[: len(data) // 2])
    s = summarize(partial)
    assert s.recovered and s.name == "killed" and s.success is None and s.outcome_from is None


def test_a_damaged_outcome_record_falls_back_to_the_message_and_says_so(tmp_path):
    path = tmp_path / "odd.mcap"
    with LogWriter(path, {"scenario": "two-handed", "paper": "A5", "trigger": "vision"}) as w:
        w.write("/trial/outcome", 5 * MS, {"success": False, "failure": "slip", "shape_sequence": ["D", "B"],
                                           "trigger_times": {}, "crease": False, "slip": True})
        w.add_metadata("paperviz.outcome", {"success": "maybe", "failure": "null", "shape_sequence": "[]"})
    s = summarize(path)
    assert (s.success, s.failure, s.shape_sequence, s.outcome_from) == (False, "slip", ("D", "B"), "message")
    assert s.recovered and "paperviz.outcome record" in s.note and "success" in s.note
    assert s.label == ("two-handed A5 vision · failure: slip, D→B · 0.00 s · "
                       "damaged or unfinished: partly recovered")


def test_a_damaged_outcome_message_leaves_the_outcome_unknown(tmp_path):
    path = tmp_path / "bad-outcome.mcap"
    with LogWriter(path, {"scenario": "one-handed"}) as w:
        w.write_raw("/trial/outcome", 0, b'{"success": 1}')
    s = summarize(path)
    assert s.success is None and s.recovered and "outcome could not be read" in s.note


@pytest.mark.parametrize("data", [b"", b"not an mcap at all", b"\x89MCAP0\r\n" + b"\x00" * 40])
def test_a_file_that_cannot_be_read_is_a_log_error(tmp_path, data):
    path = tmp_path / "junk.mcap"
    path.write_bytes(data)
    with pytest.raises(LogError):
        summarize(path)
    with pytest.raises(LogError, match="no such file"):
        summarize(tmp_path / "missing.mcap")


def test_a_flipped_byte_anywhere_gives_a_summary_or_a_log_error(tmp_path):
    data = SAMPLE.read_bytes()
    rng = np.random.default_rng(1)
    path = tmp_path / "flipped.mcap"
    offsets = list(rng.integers(0, len(data), 40)) + list(range(len(data) - 3000, len(data), 97))
    for at in offsets:
        damaged = bytearray(data)
        damaged[at] ^= 0x5A
        path.write_bytes(bytes(damaged))
        try:
            s = summarize(path)
        except LogError:
            continue
        json.dumps(s.to_dict(), allow_nan=False)


def test_a_converted_robot_bag_is_a_hardware_session_without_an_outcome(write_bag, tmp_path, no_chunk):
    names = ["wrist", "index"]
    picture = cv2.imencode(".png", np.random.default_rng(0).integers(0, 255, (24, 32), dtype=np.uint8))[1].tobytes()
    header = {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": "camera"}
    records = []
    for i in range(10):
        records.append(("/joint_states", "sensor_msgs/msg/JointState",
                        {"header": header, "name": names, "position": [0.1 * i, 0.2], "velocity": [], "effort": []},
                        T0 + i * 10 * MS))
        records.append(("/camera/image/compressed", "sensor_msgs/msg/CompressedImage",
                        {"header": header, "format": "png", "data": picture}, T0 + i * 10 * MS + 5 * MS))
    bag = write_bag("robot.mcap", records)
    out = tmp_path / "robot-log.mcap"
    import_bag(bag, out)
    s = summarize(out)
    assert s.source == "hardware" and not s.synthetic
    assert s.topics == {"/hand/joints": 10, "/camera/image": 10}
    assert (s.success, s.failure, s.shape_sequence, s.outcome_from) == (None, None, (), None)
    assert (s.operation, s.trigger) == (None, None)
    assert s.duration_s == pytest.approx(0.095) and s.indexed and not s.recovered
    assert s.label == "robot log · 0.10 s · images, joints"
    bag_summary = summarize(bag)  # the raw bag itself: a hardware recording, not yet a paperviz log
    assert bag_summary.profile == "ros2" and bag_summary.source == "hardware"


def test_a_hardware_log_made_from_a_simulation_says_it_is_synthetic(tmp_path):
    for value, synthetic in ((True, True), ("true", True), (False, False), ("no", False)):
        path = tmp_path / f"synthetic-{value}.mcap"
        with LogWriter(path, {"bag": "sim.mcap", "synthetic": value,
                              "vision": {"scenario": "two-handed", "paper": "A4"}}, source="hardware") as w:
            w.write("/hand/joints", 0, {"joints": [{"name": "a", "position": 0.0}]})
        s = summarize(path)
        assert s.synthetic is synthetic and s.source == "hardware"
        assert (s.operation, s.paper) == ("two-handed", "A4")  # the scenario its vision was calibrated for
        assert s.label.startswith("synthetic robot log (two-handed A4)" if synthetic else "robot log (two-handed A4)")


def test_a_plain_mcap_file_is_summarised_as_what_it_is(tmp_path):
    path = tmp_path / "plain.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        w.add_message(w.register_channel("/chatter", "json", w.register_schema("S", "jsonschema", b"{}")), 0, b"{}", 0)
        w.finish()
    s = summarize(path)
    assert s.source is None and s.topics == {"/chatter": 1} and s.label == "MCAP file · 0.00 s"


def test_many_copies_list_from_their_summaries_alone(tmp_path, no_chunk):
    for i in range(30):
        shutil.copy(SAMPLE, tmp_path / f"{i:03d}.mcap")
    summaries = [summarize(p) for p in sorted(tmp_path.glob("*.mcap"))]
    assert [s.name for s in summaries] == [f"{i:03d}" for i in range(30)]
    assert {s.label for s in summaries} == {summarize(SAMPLE).label}


SIM_CONFIG = json.dumps({"scenario": "one-handed", "trigger": "vision", "paper": "A4", "seed": 3})
LABEL = {"synthetic": "true", "made_by": "tools/make_robot_bag.py", "scenario": "one-handed", "paper": "A4",
         "from": SIM_CONFIG}


def test_a_converted_synthetic_bag_tells_the_trial_it_was_made_from(tmp_path):
    path = tmp_path / "converted.mcap"
    metadata = {"bag": "robot.mcap", "synthetic": "true", "bag_label": {"name": "paperviz.synthetic", **LABEL}}
    with LogWriter(path, metadata, source="hardware") as w:
        w.write("/hand/joints", 0, {"joints": [{"name": "arm", "position": 0.0}]})
    s = summarize(path)
    assert (s.source, s.synthetic, s.operation, s.paper, s.trigger, s.seed) == \
        ("hardware", True, "one-handed", "A4", "vision", 3)
    assert s.label == "synthetic robot log (one-handed A4) · 0.00 s · joints"


def test_a_raw_synthetic_bag_says_so_from_its_own_metadata_record(tmp_path, msg_definitions):
    from mcap_ros2.writer import Writer as Ros2Writer

    path = tmp_path / "raw.mcap"
    with open(path, "wb") as f:
        w = Ros2Writer(f)
        schema = w.register_msgdef("std_msgs/msg/String", msg_definitions["std_msgs/msg/String"])
        w.write_message("/chatter", schema, {"data": "hi"}, log_time=T0)
        w.add_metadata("paperviz.synthetic", LABEL)
        w.finish()
    s = summarize(path)
    assert (s.profile, s.source, s.synthetic, s.operation, s.seed) == ("ros2", "hardware", True, "one-handed", 3)
