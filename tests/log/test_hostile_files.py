"""Files made to hurt: a record or a chunk claiming gigabytes, zstd and lz4 bombs, a chunk of
hundreds of thousands of tiny messages, JSON nested or sized to exhaust the parser, images
declaring absurd dimensions. Each is refused with an error naming the file, what it claimed
and the limit (paperviz.log.limits, docs/log-format.md "Hostile files"), before anything of
the claimed size is allocated: peak Python memory stays far below it."""

from __future__ import annotations

import struct
import tracemalloc
from types import SimpleNamespace

import lz4.frame
import pytest

from paperviz.log.decode import camera_image, phase_shape
from paperviz.log.errors import LogError
from paperviz.log.limits import (MAX_CHUNK_INDEXES, MAX_CHUNK_RECORDS, MAX_JSON_BYTES, MAX_JSON_ITEMS,
                                 MAX_MERGE_MESSAGES, MAX_MESSAGES, LimitExceeded)
from paperviz.log.payload import MessageError
from paperviz.log.reader import LogReader
from paperviz.log.ros2.messages import decode_image, raw_image
from tests.log.hostile import (MiB, big_record_file, chunk, deep_json, huge_json, image_payload, many_values_json,
                               mcap, message_records, one_message_file, png_header, tiny_message_records,
                               millions_of_tiny_messages,
                               with_channel, zstd_stream)

BUDGET = 16 * MiB  # peak Python allocation while refusing any of these files


def write(tmp_path, data: bytes, name="hostile.mcap"):
    p = tmp_path / name
    p.write_bytes(data)
    return p


def read_whole(path):
    """(summary, messages) a user reading the whole file gets, and the peak bytes allocated;
    the error instead of the summary when the file is refused."""
    tracemalloc.start()
    try:
        try:
            r = LogReader(path)
            s = r.summary()
            got = [m for m in r.messages()]
        except LogError as e:
            s, got = e, []
        return s, got, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def lz4_stream(zero_bytes: int) -> bytes:
    c = lz4.frame.LZ4FrameCompressor()
    block = bytes(MiB)
    return c.begin() + b"".join(c.compress(block) for _ in range(zero_bytes // MiB)) + c.flush()


def one():
    return with_channel(message_records([b'{"phase": "grip"}']))


def test_a_well_formed_small_file_reads(tmp_path):
    s, got, _ = read_whole(write(tmp_path, one_message_file(b'{"phase": "grip"}')))
    assert s.indexed and not s.recovered and [phase_shape(m).phase for m in got] == ["grip"]


def test_a_record_claiming_more_than_a_record_may_hold_is_refused_before_it_is_read(tmp_path):
    claimed = 65 * MiB  # in the file (it is that long), but past MAX_RECORD_BYTES
    s, got, peak = read_whole(write(tmp_path, big_record_file(claimed)))
    assert s.recovered and got == []
    assert f"the metadata record at byte 32 claims {claimed} bytes" in s.note and "MAX_RECORD_BYTES" in s.note
    assert peak < BUDGET


@pytest.mark.parametrize("make, claimed, limit", [
    (lambda: chunk(one(), declared=4 << 30), "4294967296 bytes (4.0 GiB) uncompressed", "1000× its compressed size"),
    (lambda: chunk(bytes(60 * MiB)), "62914560 bytes (60.0 MiB) uncompressed", "1000× its compressed size"),
    (lambda: chunk(one(), "lz4", declared=200 * MiB, data=lz4_stream(200 * MiB)), "209715200 bytes (200.0 MiB)",
     "MAX_CHUNK_BYTES"),
], ids=["claims-4GiB", "zstd-bomb-60MiB", "lz4-bomb-200MiB"])
def test_a_chunk_claiming_too_much_uncompressed_is_refused_without_decompressing(tmp_path, make, claimed, limit):
    s, got, peak = read_whole(write(tmp_path, mcap([make()])))
    assert isinstance(s, LimitExceeded), s
    assert "the chunk at byte 32" in str(s) and claimed in str(s) and limit in str(s) and str(tmp_path) in str(s)
    assert peak < BUDGET


@pytest.mark.parametrize("compression, data", [
    ("zstd", lambda: zstd_stream(256 * MiB)),  # a frame that does not say its size
    ("lz4", lambda: lz4_stream(256 * MiB)),
], ids=["zstd", "lz4"])
def test_a_chunk_that_decompresses_past_what_it_declares_stops_at_its_declared_size(tmp_path, compression, data):
    s, got, peak = read_whole(write(tmp_path, mcap([chunk(one(), compression, declared=MiB, data=data())])))
    assert isinstance(s, LogError) and got == []
    assert "decompresses to more than the 1048576 bytes it declares" in str(s)
    assert peak < BUDGET


def test_a_chunk_of_hundreds_of_thousands_of_tiny_messages_is_refused_before_they_are_parsed(tmp_path):
    n = MAX_CHUNK_RECORDS + 100_000
    s, got, peak = read_whole(write(tmp_path, mcap([chunk(with_channel(tiny_message_records(n)))], message_count=n)))
    assert isinstance(s, LimitExceeded) and got == []
    assert f"claims more than {MAX_CHUNK_RECORDS} records" in str(s) and "MAX_CHUNK_RECORDS" in str(s)
    assert peak < BUDGET  # 300,000 parsed messages would hold ~60 MB


def test_statistics_claiming_a_billion_messages_are_refused_at_the_summary(tmp_path):
    s, got, _ = read_whole(write(tmp_path, mcap([chunk(one())], message_count=10 ** 9)))
    assert isinstance(s, LimitExceeded)
    assert "its statistics record claims 1000000000 messages" in str(s) and f"{MAX_MESSAGES} messages" in str(s)


@pytest.fixture(scope="module")
def past_the_message_limit() -> bytes:
    """1,050,000 messages in 7 chunks of 150,000 (each within MAX_CHUNK_RECORDS), in an indexed
    file whose statistics say 10."""
    return mcap(millions_of_tiny_messages(150_000, 7), message_count=10)


def test_chunks_holding_more_messages_than_a_file_may_are_refused_when_the_statistics_understate_them(
        tmp_path, past_the_message_limit):
    # Reading the whole file is refused at the chunk that passes MAX_MESSAGES, before its
    # messages are handed out: a reader gets the first 900,000 and then the error.
    path = write(tmp_path, past_the_message_limit)
    reader = LogReader(path)
    assert reader.summary().indexed
    got = 0
    with pytest.raises(LimitExceeded) as e:
        for _ in reader.messages():
            got += 1
    assert got == 900_000
    assert f"message 1050000 of the file, beyond the limit of {MAX_MESSAGES} messages (MAX_MESSAGES)" in str(e.value)


def test_a_scan_of_more_messages_than_a_file_may_hold_stops_at_the_limit_and_says_so(tmp_path, past_the_message_limit):
    # The same messages with no summary (the file cut before its summary): the scan stops at the
    # chunk that passes MAX_MESSAGES; the summary is recovered and its note names the limit.
    whole = past_the_message_limit
    summary_start, = struct.unpack_from("<Q", whole, len(whole) - 8 - 29 + 9)  # the footer's first field
    cut = whole[:summary_start - 13]  # the data section without its data end record, summary and footer
    s = LogReader(write(tmp_path, cut)).summary()
    assert s.recovered and not s.indexed and s.messages == 900_000
    assert "MAX_MESSAGES" in s.note and "message 1050000" in s.note


def test_a_summary_indexing_too_many_chunks_is_refused(tmp_path):
    many = mcap([chunk(one())], repeat_index=MAX_CHUNK_INDEXES + 1)  # one chunk, indexed 100,001 times
    s, got, peak = read_whole(write(tmp_path, many))
    assert isinstance(s, LimitExceeded) and got == []
    assert f"its summary section claims more than {MAX_CHUNK_INDEXES} chunks" in str(s)
    assert peak < BUDGET


# --------------------------------------------------------------------------- JSON payloads


def first_message(tmp_path, payload: bytes, topic: str = "/trial/phase"):
    r = LogReader(write(tmp_path, one_message_file(payload, topic, compression="")))
    return next(iter(r.messages()))


@pytest.mark.parametrize("payload, words", [
    (deep_json(40), "nests deeper than the limit of 32 levels (MAX_JSON_DEPTH)"),
    (deep_json(200_000), "nests deeper than the limit of 32 levels (MAX_JSON_DEPTH)"),
    (many_values_json(MAX_JSON_ITEMS + 10), f"beyond the limit of {MAX_JSON_ITEMS} (MAX_JSON_ITEMS)"),
    (huge_json(MAX_JSON_BYTES + 1), "beyond the limit of 33554432 bytes (32.0 MiB) (MAX_JSON_BYTES)"),
], ids=["nested-40", "nested-200k", "a-million-values", "33-MiB"])
def test_json_nested_or_sized_to_hurt_is_refused_naming_the_limit(tmp_path, payload, words):
    m = first_message(tmp_path, payload)
    tracemalloc.start()
    try:
        with pytest.raises(MessageError, match="the /trial/phase message at 0.000000 s") as e:
            phase_shape(m)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert words in str(e.value)
    assert peak < BUDGET  # refused before the parser built anything of its size


# --------------------------------------------------------------------------- images


@pytest.mark.parametrize("header, words", [
    (png_header(100_000, 100_000), "declares a 100000×100000 image"),
    (png_header(8192, 8192, depth=16, colour=6), "declares a 8192×8192 image (536870912 bytes (512.0 MiB) decoded)"),
], ids=["10-gigapixels", "512-MiB-of-16-bit-rgba"])
def test_an_image_declaring_absurd_dimensions_is_refused_from_its_header(tmp_path, header, words):
    m = first_message(tmp_path, image_payload(header), topic="/camera/image")
    with pytest.raises(MessageError, match="the /camera/image message") as e:
        camera_image(m)
    assert words in str(e.value) and "MAX_IMAGE_PIXELS" in str(e.value) and "MAX_IMAGE_BYTES" in str(e.value)


def test_a_bag_image_declaring_absurd_dimensions_is_refused_before_its_pixels_are_made():
    with pytest.raises(ValueError, match=r"declares a 100000×100000 image .*MAX_IMAGE_PIXELS"):
        decode_image(png_header(100_000, 100_000))  # a CompressedImage
    raw = SimpleNamespace(encoding="rgb8", height=100_000, width=100_000, step=300_000, is_bigendian=0,
                          data=b"\x00" * 300_000)
    with pytest.raises(ValueError, match=r"declares a 100000×100000 rgb8 image .*MAX_IMAGE_BYTES"):
        raw_image(raw)  # a raw sensor_msgs/Image


def test_chunks_overlapping_in_time_are_not_merged_past_the_merge_limit(tmp_path):
    # Three chunks of 199,990 messages all at t = 0: putting them in time order would hold all
    # 600,000 at once (~240 MB); refused at the third, before its messages join the merge.
    c = chunk(with_channel(tiny_message_records(199_990)))
    reader = LogReader(write(tmp_path, mcap([c, c, c], message_count=1)))
    with pytest.raises(LimitExceeded) as e:  # not read_whole: tracemalloc would make this minutes
        next(iter(reader.messages()))
    assert "599970 messages to merge at once" in str(e.value)
    assert f"{MAX_MERGE_MESSAGES} messages (MAX_MERGE_MESSAGES)" in str(e.value)


# --------------------------------------------------------------------------- ROS 2 bags


def _header():
    return {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": "camera"}


@pytest.mark.parametrize("ros_type, message, words", [
    ("sensor_msgs/msg/Image", {"header": _header(), "height": 100_000, "width": 100_000, "encoding": "rgb8",
                               "is_bigendian": 0, "step": 300_000, "data": b"\x00" * 300_000},
     "declares a 100000×100000 rgb8 image"),
    ("sensor_msgs/msg/CompressedImage", {"header": _header(), "format": "png",
                                         "data": png_header(100_000, 100_000)}, "declares a 100000×100000 image"),
], ids=["raw", "compressed"])
def test_a_bag_image_declaring_absurd_dimensions_stops_the_import_naming_the_topic(write_bag, tmp_path, ros_type,
                                                                                   message, words):
    from paperviz.log.errors import BagImportError
    from paperviz.log.ros2.convert import import_bag
    from paperviz.log.writer import partial_path

    bag = write_bag("absurd.mcap", [("/cam", ros_type, message, 1_000_000_000)])
    out = tmp_path / "absurd-log.mcap"
    with pytest.raises(BagImportError) as e:
        import_bag(bag, out)
    assert e.value.topic == "/cam" and words in str(e.value) and "MAX_IMAGE_PIXELS" in str(e.value)
    assert not out.exists() and not partial_path(out).exists()


def test_a_bag_whose_chunk_claims_gigabytes_is_refused_before_the_mcap_reader_decompresses_it(tmp_path):
    from paperviz.log.ros2.bag import bag_topics

    bag = write(tmp_path, mcap([chunk(one(), declared=4 << 30)], profile="ros2"))
    with pytest.raises(LimitExceeded, match=r"the chunk at byte 36 claims 4294967296 bytes \(4.0 GiB\) uncompressed"):
        bag_topics(bag)
