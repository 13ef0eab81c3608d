"""Files made to hurt, built record by record: each a small file that claims (or holds, once
decompressed) far more than paperviz may spend on it. Shared by the reader's tests and the
upload tests."""

from __future__ import annotations

import base64
import dataclasses
import json
import struct
import zlib

import lz4.frame
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message, Metadata, Schema,
                          Statistics)

MAGIC = b"\x89MCAP0\r\n"
MiB = 1 << 20
TOPIC = "/trial/phase"


def _bytes(*records) -> bytes:
    b = RecordBuilder()
    for r in records:
        r.write(b)
    return b.end()


def message_records(payloads: list[bytes], channel_id: int = 1) -> bytes:
    b = RecordBuilder()
    for i, data in enumerate(payloads):
        Message(channel_id=channel_id, sequence=i, log_time=i * 1000, publish_time=i * 1000, data=data).write(b)
    return b.end()


def tiny_message_records(n: int, first: int | None = None) -> bytes:
    """n empty messages on channel 1 (31 bytes each), built fast: all logged at 0, or at
    first, first + 1, … ns."""
    head = struct.Struct("<BQHIQQ")
    if first is None:
        return b"".join(head.pack(0x05, 22, 1, i, 0, 0) for i in range(n))
    return b"".join(head.pack(0x05, 22, 1, i, first + i, first + i) for i in range(n))


def millions_of_tiny_messages(per_chunk: int, chunks: int) -> list[Chunk]:
    """Chunks one after another in time, each of per_chunk empty messages (within the
    per-chunk limit when per_chunk is): what they add up to is the point."""
    out = []
    for k in range(chunks):
        first = k * per_chunk
        c = chunk(with_channel(tiny_message_records(per_chunk, first)))
        out.append(dataclasses.replace(c, message_start_time=first, message_end_time=first + per_chunk - 1))
    return out


def mcap(chunks: list[Chunk | bytes], *, profile: str = "", message_count: int | None = None,
         metadata: dict[str, str] | None = None, repeat_index: int = 1, topic: str = TOPIC) -> bytes:
    """An indexed MCAP file: header, a schema and a channel (topic, json), the chunks given
    (a Chunk, or raw record bytes to store outside chunks), data end, a summary section
    (schema, channel, statistics, each chunk's index repeat_index times) and the footer."""
    schema = Schema(id=1, name="paperviz.PhaseShape", encoding="jsonschema", data=b"{}")
    channel = Channel(id=1, topic=topic, message_encoding="json", schema_id=1, metadata={})
    out = bytearray(MAGIC + _bytes(Header(profile=profile, library="hostile")))
    indexes = []
    for c in chunks:
        at = len(out)
        if isinstance(c, bytes):
            out += c
            continue
        out += _bytes(c)
        indexes.append(ChunkIndex(message_start_time=c.message_start_time, message_end_time=c.message_end_time,
                                  chunk_start_offset=at, chunk_length=len(out) - at, message_index_offsets={},
                                  message_index_length=0, compression=c.compression, compressed_size=len(c.data),
                                  uncompressed_size=c.uncompressed_size))
    if metadata is not None:
        out += _bytes(Metadata(name="paperviz", metadata=metadata))
    out += _bytes(DataEnd(data_section_crc=0))
    summary_start = len(out)
    count = message_count if message_count is not None else 1
    stats = Statistics(message_count=count, schema_count=1, channel_count=1, attachment_count=0, metadata_count=0,
                       chunk_count=len(indexes), message_start_time=0, message_end_time=1000,
                       channel_message_counts={1: count})
    out += _bytes(schema, channel, stats) + b"".join(_bytes(i) * repeat_index for i in indexes)
    out += _bytes(Footer(summary_start=summary_start, summary_offset_start=0, summary_crc=0))
    return bytes(out + MAGIC)


def chunk(records: bytes, compression: str = "zstd", declared: int | None = None, data: bytes | None = None) -> Chunk:
    """A chunk of these records, compressed; declared: the uncompressed size it claims (its
    true size by default); data: compressed bytes to store instead."""
    if data is None:
        data = {"zstd": lambda r: zstandard.ZstdCompressor(level=3).compress(r), "lz4": lz4.frame.compress,
                "": lambda r: r}[compression](records)
    return Chunk(message_start_time=0, message_end_time=1000, compression=compression,
                 uncompressed_size=len(records) if declared is None else declared,
                 uncompressed_crc=zlib.crc32(records), data=data)


def with_channel(records: bytes, topic: str = TOPIC) -> bytes:
    """Records preceded by the schema and channel, as paperviz chunks hold them."""
    return _bytes(Schema(id=1, name="paperviz.PhaseShape", encoding="jsonschema", data=b"{}"),
                  Channel(id=1, topic=topic, message_encoding="json", schema_id=1, metadata={})) + records


def one_message_file(payload: bytes, topic: str = TOPIC, compression: str = "zstd") -> bytes:
    """An indexed file holding one JSON message with this payload."""
    return mcap([chunk(with_channel(message_records([payload]), topic), compression)], topic=topic)


def zstd_stream(zero_bytes: int) -> bytes:
    """A zstd frame of that many zero bytes that does not say its size in its header."""
    c = zstandard.ZstdCompressor(level=1, write_content_size=False).compressobj()
    block = bytes(MiB)
    parts = [c.compress(block) for _ in range(zero_bytes // MiB)]
    return b"".join(parts) + c.flush()


def png_header(width: int, height: int, depth: int = 8, colour: int = 6) -> bytes:
    """The first bytes of a PNG claiming this size (signature and IHDR; no pixel data)."""
    ihdr = struct.pack(">IIBBBBB", width, height, depth, colour, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + b"IHDR" + ihdr
            + struct.pack(">I", zlib.crc32(b"IHDR" + ihdr)) + bytes(64))


def image_payload(image: bytes) -> bytes:
    return json.dumps({"format": "png", "data": base64.b64encode(image).decode(), "frame_id": "camera"}).encode()


def deep_json(depth: int) -> bytes:
    return b'{"phase": "grip", "shape": null, "x": ' + b"[" * depth + b"]" * depth + b"}"


def many_values_json(n: int) -> bytes:
    return b'{"phase": "grip", "x": [' + b"0," * (n - 1) + b"0]}"


def huge_json(n_bytes: int) -> bytes:
    return b'{"phase": "' + b"a" * n_bytes + b'"}'


def big_record_file(record_bytes: int) -> bytes:
    """A file whose first record after the header is a metadata record of that many bytes
    (zeros), unfinished: no summary, so a reader scans into it."""
    return MAGIC + _bytes(Header(profile="", library="hostile")) + struct.pack("<BQ", 0x0C, record_bytes) \
        + bytes(record_bytes)
