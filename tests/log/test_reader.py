"""Reading a recorded trial: the summary without the messages, time ranges, seeking, and
what a killed recording leaves — checked against a brute-force read by the mcap library."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import IndexType, Writer
from typer.testing import CliRunner

import paperviz
import paperviz.log.records as records_module
from paperviz.cli import app
from paperviz.log.reader import LogReader
from paperviz.log.schema import TOPICS
from paperviz.log.writer import partial_path
from paperviz.sim.config import TrialConfig
from paperviz.recording import record_trial
from paperviz.sim.run import make_trial

REPO = Path(__file__).resolve().parents[2]
CONFIG = TrialConfig("one-handed", "open-loop", "A4")


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """One short real trial (≈2.6 s of sim time), recorded: (path, result)."""
    path = tmp_path_factory.mktemp("reader") / "trial.mcap"
    result = record_trial(make_trial(CONFIG), path)
    return path, result


def file_order(path) -> list[tuple[str, int, bytes]]:
    """Every message as (topic, log time ns, bytes) in file order, read by the mcap library itself."""
    with open(path, "rb") as f:
        return [(c.topic, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages(log_time_order=False)]


def time_order(path) -> list[tuple[str, int, bytes]]:
    return sorted(file_order(path), key=lambda m: m[1])  # stable: ties stay in file order


def as_tuples(messages) -> list[tuple[str, int, bytes]]:
    return [(m.topic, m.time_ns, m.raw) for m in messages]


def rewrite(src, dst, order=lambda messages: messages) -> None:
    """The same messages and metadata in a file without any summary or index (messages in the
    order `order` gives them)."""
    with open(src, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        metadata = list(reader.iter_metadata())
        messages = [(c, m) for _, c, m in reader.iter_messages(log_time_order=False)]
    with open(dst, "wb") as out:
        w = Writer(out, index_types=IndexType.NONE, use_statistics=False, use_summary_offsets=False,
                   repeat_channels=False, repeat_schemas=False)
        w.start()
        for md in metadata:
            w.add_metadata(md.name, md.metadata)
        ids = {}
        for cid, c in sorted(summary.channels.items()):
            s = summary.schemas[c.schema_id]
            ids[cid] = w.register_channel(c.topic, c.message_encoding, w.register_schema(s.name, s.encoding, s.data))
        for c, m in order(messages):
            w.add_message(ids[c.id], m.log_time, m.data, m.publish_time, m.sequence)
        w.finish()


# --------------------------------------------------------------------------- the summary


def test_the_summary_counts_each_topic_as_a_full_read_does(recording):
    path, _ = recording
    s = LogReader(path).summary()
    everything = file_order(path)
    assert s.indexed and not s.recovered and s.note is None
    open_loop = set(TOPICS) - {"/camera/annotations"}  # no vision, no annotations
    assert {t.name for t in s.topics} == {m[0] for m in everything} == open_loop
    for t in s.topics:
        assert t.messages == sum(1 for m in everything if m[0] == t.name), t.name
        assert t.schema == TOPICS[t.name].schema_name
    assert s.messages == len(everything) == sum(t.messages for t in s.topics)


def test_the_summary_gives_the_trials_duration_and_where_it_came_from(recording):
    path, result = recording
    s = LogReader(path).summary()
    assert s.duration_s == pytest.approx(result.sim_s, abs=0.005)
    assert s.end_ns == round(result.sim_s * 1e9)
    assert s.metadata["seed"] == "0" and s.metadata["source"] == "simulator"
    assert s.metadata["software_version"] == paperviz.__version__
    assert json.loads(s.metadata["config"])["scenario"] == "one-handed"
    d = s.to_dict()
    assert d["messages"] == s.messages and d["duration_s"] == pytest.approx(s.duration_s)
    assert d["topics"][0].keys() == {"name", "schema", "messages"}


def test_the_summary_reads_no_message(recording, monkeypatch):
    path, _ = recording

    def never(*args, **kwargs):
        raise AssertionError("the summary decompressed a chunk")

    monkeypatch.setattr(records_module, "decompress_chunk", never)
    s = LogReader(path).summary()
    assert s.messages > 3000 and s.indexed
    with pytest.raises(AssertionError):
        next(LogReader(path).messages())  # the patch is in the way of any message read


# --------------------------------------------------------------------------- ranges and seeking


def test_a_time_range_yields_exactly_its_messages_in_time_order(recording):
    path, result = recording
    everything = time_order(path)
    reader = LogReader(path)
    assert as_tuples(reader.messages()) == everything
    rng = np.random.default_rng(7)
    ranges = [(0.5, 1.25, None), (1.0, 1.0, None), (2.0, None, None), (None, 0.1, None),
              (None, None, ["/trial/outcome"]), (0.3, 0.9, "/camera/image")]
    for _ in range(8):
        a, b = sorted(rng.uniform(-0.1, result.sim_s + 0.1, 2))
        topics = list(rng.choice(sorted(TOPICS), size=3, replace=False)) if rng.random() < 0.5 else None
        ranges.append((float(a), float(b), topics))
    for start_s, end_s, topics in ranges:
        names = {topics} if isinstance(topics, str) else set(topics or TOPICS)
        want = [m for m in everything if m[0] in names and (start_s is None or m[1] >= round(start_s * 1e9))
                and (end_s is None or m[1] < round(end_s * 1e9))]
        got = as_tuples(reader.messages(topics, start_s=start_s, end_s=end_s))
        assert got == want, (start_s, end_s, topics)


def test_at_gives_each_topics_latest_message_at_or_before_the_time(recording):
    path, result = recording
    everything = file_order(path)
    reader = LogReader(path)
    rng = np.random.default_rng(3)
    times = [0.0, 0.002, 1.0, result.sim_s, result.sim_s + 1.0] + list(rng.uniform(0.0, result.sim_s, 15))
    for t in times:
        t_ns = round(t * 1e9)
        want = {}
        for topic, time_ns, data in everything:  # the last in the file among the latest ≤ t
            if time_ns <= t_ns and (topic not in want or time_ns >= want[topic][1]):
                want[topic] = (topic, time_ns, data)
        got = reader.at(float(t))
        assert {k: (m.topic, m.time_ns, m.raw) for k, m in got.items()} == want, t
    assert reader.at(0.0) == {}  # nothing is recorded before the first frame at 2 ms
    only = reader.at(1.0, ["/sheet/state", "/no/such/topic"])
    assert list(only) == ["/sheet/state"] and only["/sheet/state"].time_ns == 1_000_000_000


def test_reading_from_the_index_touches_only_the_chunks_it_needs(recording, monkeypatch):
    path, result = recording
    chunks = LogReader(path)
    decompressed = []
    real = records_module.decompress_chunk
    monkeypatch.setattr(records_module, "decompress_chunk", lambda c, at: decompressed.append(at) or real(c, at))
    first = next(chunks.messages())
    assert first.time_ns == 2_000_000 and len(decompressed) == 1  # streamed: one chunk for the first message
    decompressed.clear()
    late = next(chunks.messages(start_s=result.sim_s - 0.05))
    assert late.time_s >= result.sim_s - 0.05 and len(decompressed) == 1  # a seek, not a scan
    decompressed.clear()
    chunks.at(result.sim_s / 2)
    assert 1 <= len(decompressed) <= 2


def test_the_decoded_message_is_its_json(recording):
    path, _ = recording
    (outcome,) = LogReader(path).messages("/trial/outcome")
    assert outcome.data["success"] in (True, False) and outcome.schema == "paperviz.Outcome"


# --------------------------------------------------------------------------- files without an index


def test_a_file_without_an_index_is_scanned_and_reads_the_same(recording, tmp_path):
    path, result = recording
    plain = tmp_path / "plain.mcap"
    rewrite(path, plain)
    indexed, scanned = LogReader(path), LogReader(plain)
    s = scanned.summary()
    assert not s.indexed and not s.recovered
    assert s.note == f"no index: read all {s.messages} messages by scanning the file"
    assert [(t.name, t.schema, t.messages) for t in s.topics] == [(t.name, t.schema, t.messages)
                                                                  for t in indexed.summary().topics]
    assert s.metadata == indexed.summary().metadata and s.duration_s == indexed.summary().duration_s
    assert as_tuples(scanned.messages()) == as_tuples(indexed.messages())
    assert as_tuples(scanned.messages("/tf", 1.0, 2.0)) == as_tuples(indexed.messages("/tf", 1.0, 2.0))
    for t in (0.7, 1.9, result.sim_s):
        assert scanned.at(t) == indexed.at(t)


def test_a_file_in_no_time_order_still_reads_in_time_order(recording, tmp_path):
    path, _ = recording
    backwards = tmp_path / "backwards.mcap"
    rewrite(path, backwards, order=lambda messages: messages[::-1])
    reader = LogReader(backwards)
    times = [m.time_ns for m in reader.messages()]
    assert times == sorted(times) and len(times) == reader.summary().messages
    assert reader.at(1.5) == LogReader(path).at(1.5)


# --------------------------------------------------------------------------- killed mid-trial

CHILD = """
import os, signal, sys
from paperviz.sim.config import TrialConfig
from paperviz.recording import record_trial
from paperviz.sim.trial import Trial

trial = Trial(TrialConfig("one-handed", "open-loop", "A4"))
frames = trial.frames

def killed_at(*args, **kwargs):
    for i, frame in enumerate(frames(*args, **kwargs)):
        if i == int(sys.argv[2]):
            os.kill(os.getpid(), signal.SIGKILL)  # no cleanup, no summary: as `kill -9` mid-trial
        yield frame

trial.frames = killed_at
record_trial(trial, sys.argv[1])
"""


def test_a_process_killed_mid_trial_leaves_a_file_read_up_to_its_last_complete_chunk(recording, tmp_path):
    path, _ = recording
    target = tmp_path / "killed.mcap"
    run = subprocess.run([sys.executable, "-c", CHILD, str(target), "1000"], cwd=REPO, capture_output=True,
                         timeout=300, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert run.returncode == -signal.SIGKILL, run.stderr.decode()[-2000:]
    partial = partial_path(target)
    assert partial.exists() and not target.exists()
    s = LogReader(partial).summary()
    full = time_order(path)
    assert s.recovered and not s.indexed
    assert 0 < s.messages < len(full) and s.end_ns <= 2_000_000_000  # killed at frame 1000, 2.0 s in
    assert f"recovered {s.messages} messages up to the last complete chunk" in s.note
    finished = LogReader(path).summary().metadata
    trial = {k: v for k, v in finished.items() if not k.startswith("paperviz.outcome.")}
    assert s.metadata == trial  # what the trial was is known (its outcome, written at the end, is not)
    recovered = as_tuples(LogReader(partial).messages())
    assert len(recovered) == s.messages
    assert recovered == full[: len(recovered)]  # byte for byte what the finished recording holds


def test_a_recording_cut_before_its_summary_keeps_every_message(recording, tmp_path):
    path, _ = recording
    with open(path, "rb") as f:
        last = make_reader(f).get_summary().chunk_indexes[-1]
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    end = last.chunk_start_offset + last.chunk_length  # the last chunk ends here, its message indexes follow
    for at, whole in ((end, True), (end - 1, False)):
        cut.write_bytes(data[:at])
        s = LogReader(cut).summary()
        assert s.recovered and "recovered" in s.note
        got = as_tuples(LogReader(cut).messages())
        full = time_order(path)
        assert got == full[: len(got)] and (len(got) == len(full)) is whole


# --------------------------------------------------------------------------- paperviz inspect

runner = CliRunner()


def test_inspect_prints_the_topics_counts_duration_and_metadata(recording):
    path, result = recording
    out = runner.invoke(app, ["inspect", str(path)])
    assert out.exit_code == 0, out.output
    s = LogReader(path).summary()
    for t in s.topics:
        assert t.name in out.output and t.schema in out.output
    assert f"{s.messages} messages" in out.output and f"{result.sim_s:.3f} s" in out.output
    assert "source: simulator" in out.output and '"scenario":"one-handed"' in out.output  # config, compact


def test_inspect_json_is_one_object_with_the_summary(recording):
    path, _ = recording
    out = runner.invoke(app, ["inspect", str(path), "--json"])
    assert out.exit_code == 0, out.output
    d = json.loads(out.stdout)
    assert {"topics", "messages", "duration_s", "metadata"} <= d.keys()
    counts = {t.name: t.messages for t in LogReader(path).summary().topics}
    assert {t["name"]: t["messages"] for t in d["topics"]} == counts
    assert all(t.keys() >= {"name", "schema", "messages"} for t in d["topics"])


def test_inspect_reads_a_ros2_bag(shared_data):
    bag = shared_data / "rosbag2" / "talker.mcap"
    assert bag.exists(), f"the ROS 2 sample bags are expected in {bag.parent}"
    out = runner.invoke(app, ["inspect", str(bag), "--json"])
    assert out.exit_code == 0, out.output
    d = json.loads(out.stdout)
    assert d["profile"] == "ros2" and d["messages"] == sum(t["messages"] for t in d["topics"]) > 0
    table = runner.invoke(app, ["inspect", str(bag)])
    assert table.exit_code == 0 and "profile ros2" in table.output
