"""Files that are not what they should be: not MCAP, empty, cut short anywhere, bytes flipped
anywhere, a length that claims the moon. Each is a LogError a person can act on, or a
recovered read that says so; never another exception, a hang or a huge allocation."""

from __future__ import annotations

import io
import json
import struct
import time
import tracemalloc
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import Writer
from typer.testing import CliRunner

from paperviz.cli import app
from paperviz.log.errors import LogError
from paperviz.log.reader import LogReader
from paperviz.sim.config import TrialConfig
from paperviz.recording import record_trial
from paperviz.sim.run import make_trial

HUGE = 1 << 62


@dataclass(frozen=True)
class Recording:
    """A real recording and where its parts are (byte offsets)."""

    path: Path
    data: bytes
    messages: list  # (topic, time ns, bytes) in file order, which is time order
    chunks: list  # (offset, length, first message time ns) of each chunk record
    per_chunk: list  # messages in each chunk
    summary_start: int

    @property
    def footer(self) -> int:
        return len(self.data) - 8 - 29


@pytest.fixture(scope="module")
def rec(tmp_path_factory) -> Recording:
    path = tmp_path_factory.mktemp("bad") / "trial.mcap"
    record_trial(make_trial(TrialConfig("one-handed", "open-loop", "A4")), path)
    data = path.read_bytes()
    with open(path, "rb") as f:
        reader = make_reader(f)
        chunks = [(c.chunk_start_offset, c.chunk_length, c.message_start_time)
                  for c in reader.get_summary().chunk_indexes]
        messages = [(c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages(log_time_order=False)]
    with open(path, "rb") as f:
        per_chunk = [sum(isinstance(r, Message) for r in breakup_chunk(c))
                     for c in StreamReader(f, emit_chunks=True).records if isinstance(c, Chunk)]
    summary_start = struct.unpack_from("<Q", data, len(data) - 8 - 29 + 9)[0]
    assert len(chunks) == len(per_chunk) >= 3 and summary_start > chunks[-1][0]
    assert [m[1] for m in messages] == sorted(m[1] for m in messages)  # the file is in time order: a cut keeps a prefix
    return Recording(path, data, messages, chunks, per_chunk, summary_start)


def write(tmp_path, data: bytes, name="bad.mcap") -> Path:
    p = tmp_path / name
    p.write_bytes(data)
    return p


def patched(data: bytes, offset: int, fmt: str, value: int) -> bytes:
    b = bytearray(data)
    struct.pack_into(fmt, b, offset, value)
    return bytes(b)


def flipped(data: bytes, offset: int) -> bytes:
    b = bytearray(data)
    b[offset] ^= 0x5A
    return bytes(b)


def read_all(path) -> tuple:
    """(summary, messages as tuples): what a user reading the whole file gets."""
    r = LogReader(path)
    s = r.summary()
    return s, [(m.topic, m.time_ns, m.raw) for m in r.messages()]


# --------------------------------------------------------------------------- not a log at all


@pytest.mark.parametrize("content, problem", [
    (np.random.default_rng(0).bytes(4096), "not an MCAP file"),
    (b"\x89PNG\r\n\x1a\n" + bytes(64), "not an MCAP file"),
    (b"seed,trigger\n0,vision\n", "not an MCAP file"),
    (b"", "is empty"),
    (b"\x89MCA", "cut short"),
    (b"\x89MCAP0\r\n", "not readable"),
    (b"\x89MCAP0\r\n" + bytes(100), "not readable"),
], ids=["random", "png", "text", "empty", "half-magic", "magic-only", "magic-then-zeros"])
def test_a_file_that_is_no_log_is_a_log_error_saying_what_it_is(tmp_path, content, problem):
    p = write(tmp_path, content)
    with pytest.raises(LogError, match=problem) as e:
        LogReader(p).summary()
    assert str(p) in str(e.value)


def test_a_folder_or_a_missing_file_is_a_log_error(tmp_path):
    with pytest.raises(LogError, match="folder"):
        LogReader(tmp_path)
    with pytest.raises(LogError, match="no such file"):
        LogReader(tmp_path / "nothing.mcap")


# --------------------------------------------------------------------------- cut short


def test_a_file_cut_anywhere_gives_the_messages_before_the_cut_and_says_so(rec, tmp_path):
    first, second = rec.chunks[0], rec.chunks[1]
    before_second = rec.per_chunk[0]
    cuts = {  # offset: messages that must come back (None: a LogError)
        12: None,  # inside the header
        first[0]: 0,  # after the header and metadata
        first[0] + 5: 0,  # inside the first chunk's record header
        first[0] + first[1] // 2: 0,  # inside the first chunk
        second[0]: before_second,  # between chunks
        rec.summary_start + 50: len(rec.messages),  # inside the summary: every chunk is there
        rec.footer + 10: len(rec.messages),  # inside the footer
        len(rec.data) - 3: len(rec.messages),  # inside the closing magic
    }
    for at, expected in cuts.items():
        p = write(tmp_path, rec.data[:at])
        if expected is None:
            with pytest.raises(LogError):
                LogReader(p).summary()
            continue
        s, got = read_all(p)
        assert s.recovered and not s.indexed, at
        assert len(got) == s.messages == expected, at
        assert got == rec.messages[:expected], at
        if expected < len(rec.messages):
            assert f"recovered {expected} messages up to the last complete chunk" in s.note, s.note
        else:
            assert f"read all {expected} messages by scanning" in s.note, s.note
        assert s.metadata["source"] == "simulator"  # the metadata comes before the first chunk


# --------------------------------------------------------------------------- flipped bytes


def test_a_flipped_byte_in_an_indexed_chunk_is_a_log_error_naming_the_chunk(rec, tmp_path):
    offset, length, start_ns = rec.chunks[2]
    p = write(tmp_path, flipped(rec.data, offset + length // 2))
    reader = LogReader(p)
    s = reader.summary()  # the summary section is intact
    assert s.indexed and not s.recovered and s.messages == len(rec.messages)
    with pytest.raises(LogError, match=f"chunk at byte {offset}") as e:
        list(reader.messages())
    assert "intact" in str(e.value)  # and what can still be done
    before = [(m.topic, m.time_ns, m.raw) for m in reader.messages(end_s=start_ns / 1e9)]
    assert before == [m for m in rec.messages if m[1] < start_ns]
    with pytest.raises(LogError, match="damaged"):
        reader.at(start_ns / 1e9 + 0.1)


def test_a_flipped_byte_in_the_summary_falls_back_to_a_scan_that_reads_everything(rec, tmp_path):
    for at in (rec.summary_start + 20, rec.footer + 12, len(rec.data) - 2):
        s, got = read_all(write(tmp_path, flipped(rec.data, at)))
        assert s.recovered and not s.indexed and got == rec.messages, at
        assert "by scanning, because" in s.note


def test_a_flipped_byte_in_a_chunk_of_an_unfinished_file_stops_the_scan_there(rec, tmp_path):
    offset, length, _ = rec.chunks[1]
    data = flipped(rec.data[:rec.summary_start], offset + length // 2)
    s, got = read_all(write(tmp_path, data))
    assert s.recovered and got == rec.messages[:rec.per_chunk[0]]
    assert f"chunk at byte {offset}" in s.note


def test_a_flipped_byte_outside_the_chunks_is_caught_by_a_scan_when_the_writer_kept_a_data_checksum(tmp_path):
    out = io.BytesIO()
    w = Writer(out, enable_data_crcs=True)
    w.start()
    w.add_metadata("paperviz.trial", {"seed": "0", "source": "simulator"})
    channel = w.register_channel("/events", "json", w.register_schema("foxglove.Log", "jsonschema", b"{}"))
    for i in range(10):
        w.add_message(channel, i * 1_000_000, b'{"i": %d}' % i, i * 1_000_000)
    w.finish()
    data = out.getvalue()
    damaged = flipped(data, data.index(b"simulator"))[:-3]  # and no footer: the file is scanned
    s, got = read_all(write(tmp_path, damaged))
    assert s.recovered and len(got) == 10 and "data section fails its checksum" in s.note
    assert not read_all(write(tmp_path, data[:-3]))[0].note.startswith("recovered")  # the intact data passes


# --------------------------------------------------------------------------- lengths that lie


def test_a_record_length_of_two_to_the_62_is_refused_before_it_is_read(rec, tmp_path):
    offset = rec.chunks[0][0]
    complete = patched(rec.data, offset + 1, "<Q", HUGE)
    with pytest.raises(LogError, match=f"declares {HUGE} bytes"):
        list(LogReader(write(tmp_path, complete)).messages())
    s, got = read_all(write(tmp_path, complete[:rec.summary_start]))  # unfinished: a scan meets it
    assert s.recovered and got == [] and f"declares {HUGE} bytes" in s.note
    header = patched(rec.data, 8 + 1, "<Q", HUGE)
    s = LogReader(write(tmp_path, header)).summary()  # the summary section still tells the topics
    assert s.recovered and "header is unreadable" in s.note and s.messages == len(rec.messages)
    with pytest.raises(LogError, match="not readable"):
        LogReader(write(tmp_path, header[:rec.summary_start])).summary()


def test_a_chunk_declaring_an_absurd_uncompressed_size_is_refused_without_allocating_it(rec, tmp_path):
    offset = rec.chunks[0][0]
    uncompressed_size_at = offset + 9 + 16  # after the opcode, the length and the start and end times
    for size in (1 << 40, 1 << 29):  # beyond 1 GiB; 512 MiB from about 200 kB compressed
        data = patched(rec.data, uncompressed_size_at, "<Q", size)[:rec.summary_start]
        p = write(tmp_path, data)
        tracemalloc.start()
        try:
            s, got = read_all(p)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        assert s.recovered and got == [] and "cannot be right" in s.note
        assert peak < 32 << 20  # bytes: nothing near the declared size was allocated
    with pytest.raises(LogError, match="does not match its index"):  # the same chunk in an indexed file
        list(LogReader(write(tmp_path, patched(rec.data, uncompressed_size_at, "<Q", 1 << 40))).messages())


def test_a_chunk_whose_zstd_frame_disagrees_with_its_size_is_refused(rec, tmp_path):
    offset = rec.chunks[0][0]
    frame = offset + 9 + 8 + 8 + 8 + 4 + 4 + len(b"zstd") + 8  # the compressed data starts here
    assert rec.data[frame:frame + 4] == b"\x28\xb5\x2f\xfd"  # zstd's magic number
    descriptor = rec.data[frame + 4]
    assert descriptor >> 6 == 2 and descriptor & 0x03 == 0  # a 4-byte content size, no dictionary id
    size_at = frame + 5 + (0 if descriptor & 0x20 else 1)  # after the window byte, unless single-segment
    data = patched(rec.data, size_at, "<I", 0x7FFF_FFFF)[:rec.summary_start]
    s, got = read_all(write(tmp_path, data))
    assert s.recovered and got == [] and "zstd frame" in s.note


# --------------------------------------------------------------------------- any damage at all


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz") / "damaged.mcap"


@settings(max_examples=200, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data())
def test_truncated_or_flipped_recordings_read_or_fail_with_a_log_error(rec, scratch, data):
    size = len(rec.data)
    cut = data.draw(st.one_of(st.none(), st.integers(0, size - 1)), label="cut")
    where = st.one_of(st.integers(0, size - 1), st.integers(0, 1023), st.integers(rec.summary_start - 64, size - 1))
    flips = data.draw(st.lists(st.tuples(where, st.integers(1, 255)), max_size=6), label="flips")
    b = bytearray(rec.data)
    for at, mask in flips:
        b[at] ^= mask
    if cut is not None:
        del b[cut:]
    scratch.write_bytes(bytes(b))
    t0 = time.monotonic()
    try:
        reader = LogReader(scratch)
        s = reader.summary()
        got = list(reader.messages())
        for m in got[:2] + got[-2:]:
            m.data
        reader.at(s.start_ns / 1e9 + s.duration_s / 2)
    except LogError as e:
        event("LogError")
        assert str(e).startswith(str(scratch)) and "\n" not in str(e)
    else:
        event("recovered" if s.recovered else "indexed" if s.indexed else "scanned")
        assert len(got) == s.messages
        assert [(m.topic, m.time_ns, m.raw) for m in got] == rec.messages[: len(got)]  # never garbage
        if len(got) < len(rec.messages):
            assert s.recovered and s.note  # a loss is always said
    assert time.monotonic() - t0 < 10.0  # s: a hang guard, not a benchmark


# --------------------------------------------------------------------------- paperviz inspect on them

runner = CliRunner()


@pytest.mark.parametrize("kind", ["random", "empty", "missing", "folder", "magic-only"])
def test_inspect_on_a_bad_file_exits_non_zero_with_one_line(tmp_path, kind):
    target = {"random": write(tmp_path, np.random.default_rng(1).bytes(300)), "empty": write(tmp_path, b""),
              "missing": tmp_path / "gone.mcap", "folder": tmp_path,
              "magic-only": write(tmp_path, b"\x89MCAP0\r\n")}[kind]
    out = runner.invoke(app, ["inspect", str(target)])
    assert out.exit_code == 1
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and str(target) in lines[0], out.stderr
    assert "Traceback" not in out.output and not isinstance(out.exception, Exception)  # only the exit itself


def test_inspect_on_a_cut_recording_prints_what_was_recovered_and_exits_3(rec, tmp_path):
    p = write(tmp_path, rec.data[:rec.chunks[2][0]])
    out = runner.invoke(app, ["inspect", str(p)])
    assert out.exit_code == 3, out.output  # non-zero: the file is damaged, though partly readable
    assert "damaged or unfinished: recovered" in out.output and "/trial/phase" in out.output
    as_json = runner.invoke(app, ["inspect", str(p), "--json"])
    assert as_json.exit_code == 3
    d = json.loads(as_json.stdout)
    assert d["recovered"] is True and d["indexed"] is False and "recovered" in d["note"]
