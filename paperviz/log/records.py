"""The MCAP file structure, read defensively: records, chunks, the summary section, a scan.

Every length the file declares is checked against what is left of the file (or chunk)
before it is read, every chunk against its declared size and CRC, so damaged input raises
Damage (which the reader turns into LogError or a recovered read), never another exception,
a hang or a huge allocation. Used by paperviz.log.reader; see its docstring for what
happens where damage is found.
"""

from __future__ import annotations

import io
import struct
import zlib
from dataclasses import dataclass, field
from typing import BinaryIO, Iterable, Iterator

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message, Metadata, MetadataIndex,
                          Schema, Statistics)

from paperviz.log.limits import (MAX_CHUNK_BYTES, MAX_CHUNK_INDEXES, MAX_CHUNK_RATIO, MAX_CHUNK_RECORDS, MAX_MESSAGES,
                                 MAX_RECORD_BYTES, MAX_SUMMARY_BYTES, RATIO_FLOOR_BYTES, size_text)
from paperviz.log.schema import METADATA_NAME

MAGIC = b"\x89MCAP0\r\n"
HEAD = struct.Struct("<BQ")  # every record starts with its opcode and its body length (bytes)
FOOTER_BYTES = HEAD.size + 20  # the footer record: summary start, summary-offset start, CRC


class Damage(Exception):
    """Damaged input, found inside this module; becomes a LogError or a recovered summary."""


class Exceeded(Damage):
    """A record declaring (or holding) more than a limit of paperviz.log.limits: the reader
    refuses the file with LimitExceeded (or, in a scan, stops there and says why)."""

    def __init__(self, record: str, claimed: str, limit: str, why: str = "") -> None:
        self.record, self.claimed, self.limit = record, claimed, limit
        super().__init__(f"{record} claims {claimed}{why}, beyond the limit of {limit}")


class Body(io.BytesIO):
    """A record's bytes. mcap's parsers take a short read as data: here it is damage."""

    def read(self, n: int | None = -1) -> bytes:
        if n is None or n < 0:
            raise Damage("a field declares a negative length")
        data = super().read(n)
        if len(data) < n:
            raise Damage(f"a field declares {n} bytes where the record has {len(data)} left")
        return data


_PARSERS = {Opcode.HEADER: Header.read, Opcode.FOOTER: Footer.read, Opcode.SCHEMA: Schema.read,
            Opcode.CHANNEL: Channel.read, Opcode.CHUNK: Chunk.read, Opcode.CHUNK_INDEX: ChunkIndex.read,
            Opcode.STATISTICS: Statistics.read, Opcode.METADATA: Metadata.read,
            Opcode.METADATA_INDEX: MetadataIndex.read, Opcode.DATA_END: DataEnd.read}
_SCANNED = {Opcode.HEADER, Opcode.FOOTER, Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE, Opcode.CHUNK,
            Opcode.METADATA, Opcode.DATA_END}
_SUMMARY = {Opcode.SCHEMA, Opcode.CHANNEL, Opcode.STATISTICS, Opcode.CHUNK_INDEX, Opcode.METADATA_INDEX}


def describe(e: BaseException) -> str:
    return (str(e).strip() or type(e).__name__)[:200]


def record_kind(opcode: int) -> str:
    try:
        return Opcode(opcode).name.lower().replace("_", " ")
    except ValueError:
        return f"unknown (opcode {opcode:#04x})"


def parse_record(opcode: int, body: bytes, offset: int):
    """The record of this opcode from its body bytes (offset: where it starts, for messages)."""
    stream = ReadDataStream(Body(body))
    try:
        if opcode == Opcode.MESSAGE:
            return Message.read(stream, len(body))
        return _PARSERS[opcode](stream)
    except (Damage, McapError, struct.error, ValueError, OverflowError) as e:
        raise Damage(f"the {record_kind(opcode)} record at byte {offset} is garbled ({describe(e)})") from None


def read_record(f: BinaryIO, offset: int, end: int) -> tuple[int, bytes]:
    """(opcode, body) of the record at byte offset, which must end by byte end."""
    if not 0 <= offset <= end - HEAD.size:
        raise Damage(f"the file ends inside a record header at byte {offset}" if offset <= end
                      else f"a record is expected at byte {offset}, past the end of its section (byte {end})")
    try:
        f.seek(offset)
        head = f.read(HEAD.size)
        if len(head) < HEAD.size:
            raise Damage(f"the file ends inside a record header at byte {offset}")
        opcode, length = HEAD.unpack(head)
        room = end - offset - HEAD.size
        if length > room:
            raise Damage(f"a {record_kind(opcode)} record at byte {offset} declares {length} bytes but only "
                          f"{max(room, 0)} remain (the file is cut short there, or the length is damaged)")
        if length > MAX_RECORD_BYTES:  # within the file, but more than one record may cost
            raise Exceeded(f"the {record_kind(opcode)} record at byte {offset}", size_text(length),
                           f"{size_text(MAX_RECORD_BYTES)} (MAX_RECORD_BYTES)")
        body = f.read(length)
    except OSError as e:
        raise Damage(f"reading at byte {offset} failed: {e.strerror or e}") from None
    if len(body) < length:
        raise Damage(f"the file ends inside a {record_kind(opcode)} record at byte {offset}")
    return opcode, body


def records_in(data: bytes, offset: int, kinds: set[int], what: str) -> Iterator:
    """The records of the given kinds in a block of records (a chunk's content, a summary
    section) that starts at byte offset of the file."""
    pos = 0
    while pos < len(data):
        if len(data) - pos < HEAD.size:
            raise Damage(f"{what} at byte {offset} ends inside a record header")
        opcode, length = HEAD.unpack_from(data, pos)
        if length > len(data) - pos - HEAD.size:
            raise Damage(f"a {record_kind(opcode)} record in {what} at byte {offset} declares {length} bytes, "
                          f"more than {what} holds")
        if opcode in kinds:
            yield parse_record(opcode, data[pos + HEAD.size: pos + HEAD.size + length], offset + pos)
        pos += HEAD.size + length


def decompress_chunk(chunk: Chunk, offset: int) -> bytes:
    """A chunk's records, decompressed within the size it declares and checked against its CRC."""
    where = f"the chunk at byte {offset}"
    size, packed = chunk.uncompressed_size, len(chunk.data)
    limit = min(MAX_CHUNK_BYTES, max(RATIO_FLOOR_BYTES, MAX_CHUNK_RATIO * packed))
    if size > limit:  # refused before anything of that size is allocated
        raise Exceeded(where, f"{size_text(size)} uncompressed from {packed} compressed", size_text(limit) +
                       (" (MAX_CHUNK_BYTES)" if limit == MAX_CHUNK_BYTES else f" ({MAX_CHUNK_RATIO}× its compressed size)"),
                       ", which cannot be right")
    if size == 0:
        data = b""
    elif chunk.compression == "":
        data = chunk.data
    elif chunk.compression == "zstd":
        try:
            declared = zstandard.frame_content_size(chunk.data)
            if declared not in (-1, size):  # decompress_chunk() would allocate what the frame declares
                raise Damage(f"{where} declares {size} bytes, its zstd frame {declared}")
            if declared == size:
                data = zstandard.decompress(chunk.data, max_output_size=size)
            else:  # a frame that does not say its size: read at most one byte past what the chunk declares
                with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(chunk.data)) as z:
                    data = z.read(size + 1)
                if len(data) > size:
                    raise Damage(f"{where} decompresses to more than the {size} bytes it declares (a decompression "
                                 f"bomb, or damage): refused after {size + 1} bytes")
        except zstandard.ZstdError as e:
            raise Damage(f"{where} does not decompress ({describe(e)})") from None
    elif chunk.compression == "lz4":
        try:
            import lz4.frame

            decompressor = lz4.frame.LZ4FrameDecompressor()
            data = decompressor.decompress(chunk.data, max_length=size)
            if not decompressor.eof:
                raise Damage(f"{where} decompresses to more than the {size} bytes it declares (a decompression "
                             f"bomb, or damage): refused after {size} bytes")
        except ImportError:
            raise Damage(f"{where} is lz4-compressed and the lz4 package is not installed") from None
        except (RuntimeError, ValueError) as e:
            raise Damage(f"{where} does not decompress ({describe(e)})") from None
    else:
        raise Damage(f"{where} is compressed with {chunk.compression!r}, which this reader does not know")
    if len(data) != size:
        raise Damage(f"{where} holds {len(data)} bytes uncompressed, not the {size} it declares")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise Damage(f"{where} fails its checksum (CRC): its bytes are damaged")
    return data


def chunk_records(chunk: Chunk, offset: int) -> list:
    """The schemas, channels and messages in a chunk, in order; Exceeded, before any is
    parsed, for a chunk of more than MAX_CHUNK_RECORDS records."""
    data = decompress_chunk(chunk, offset)
    count_records(data, offset, MAX_CHUNK_RECORDS, "the chunk")
    return list(records_in(data, offset, {Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE}, "the chunk"))


def count_records(data: bytes, offset: int, limit: int | None, what: str, opcode: int | None = None) -> int:
    """How many records (of this opcode, or all) a block holds, from their headers alone;
    Exceeded past limit (a header running past the block ends the count: records_in says
    what is wrong there)."""
    pos = n = 0
    end = len(data) - HEAD.size
    unpack = HEAD.unpack_from
    while pos <= end:
        kind, length = unpack(data, pos)
        if opcode is None or kind == opcode:
            n += 1
            if limit is not None and n > limit:
                raise Exceeded(f"{what} at byte {offset}", f"more than {limit} records",
                               f"{limit} records (MAX_CHUNK_RECORDS)")
        pos += HEAD.size + length
    return n


def metadata_dict(records: Iterable[Metadata]) -> dict[str, str]:
    """The paperviz trial record's entries; other records' entries prefixed by their name."""
    out: dict[str, str] = {}
    for m in records:
        for k, v in m.metadata.items():
            out[k if m.name == METADATA_NAME else f"{m.name}.{k}"] = v
    return out


# --------------------------------------------------------------------------- the summary section


@dataclass
class Index:
    """The summary section, checked: where the data section ends and what indexes it."""

    data_end: int
    statistics: Statistics
    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    chunks: list[ChunkIndex]
    metadata: list[MetadataIndex]

    def schema_name(self, channel: Channel) -> str:
        schema = self.schemas.get(channel.schema_id)
        return schema.name if schema is not None else ""


def read_index(f: BinaryIO, size: int) -> Index | None:
    """The file's summary section; None when it has none that indexes its messages, Damage
    when its footer or summary section is missing or damaged."""
    footer_at = size - len(MAGIC) - FOOTER_BYTES
    if footer_at < 2 * len(MAGIC):
        raise Damage("it is too short to hold a footer")
    f.seek(size - len(MAGIC))
    if f.read(len(MAGIC)) != MAGIC:
        raise Damage("it does not end with the MCAP magic bytes, so it has no footer (the writer did not finish, "
                      "or the end is cut off or damaged)")
    opcode, body = read_record(f, footer_at, size - len(MAGIC))
    if opcode != Opcode.FOOTER:
        raise Damage("its footer is damaged")
    footer: Footer = parse_record(opcode, body, footer_at)
    if footer.summary_start == 0:
        return None
    if not len(MAGIC) < footer.summary_start <= footer_at:
        raise Damage(f"its footer puts the summary at byte {footer.summary_start}, outside the file")
    if footer_at - footer.summary_start > MAX_SUMMARY_BYTES:
        raise Exceeded("its summary section", size_text(footer_at - footer.summary_start),
                       f"{size_text(MAX_SUMMARY_BYTES)} (MAX_SUMMARY_BYTES)")
    f.seek(footer.summary_start)
    covered = f.read(footer_at + HEAD.size + 16 - footer.summary_start)  # the summary and the footer up to its CRC
    if footer.summary_crc and zlib.crc32(covered) != footer.summary_crc:
        raise Damage("its summary section fails its checksum (CRC)")
    section = covered[: footer_at - footer.summary_start]
    if count_records(section, footer.summary_start, None, "the summary section", Opcode.CHUNK_INDEX) > MAX_CHUNK_INDEXES:
        raise Exceeded("its summary section", f"more than {MAX_CHUNK_INDEXES} chunks",
                       f"{MAX_CHUNK_INDEXES} chunks (MAX_CHUNK_INDEXES)")
    stats, schemas, channels, chunks, metadata = None, {}, {}, [], []
    for r in records_in(section, footer.summary_start, _SUMMARY, "the summary section"):
        if isinstance(r, Statistics):
            stats = r
        elif isinstance(r, Schema):
            schemas[r.id] = r
        elif isinstance(r, Channel):
            channels[r.id] = r
        elif isinstance(r, ChunkIndex):
            chunks.append(r)
        elif isinstance(r, MetadataIndex):
            metadata.append(r)
    if stats is None or (stats.message_count and not chunks) or not set(stats.channel_message_counts) <= set(channels):
        return None  # a summary, but not one that says where the messages are
    if stats.message_count > MAX_MESSAGES:
        raise Exceeded("its statistics record", f"{stats.message_count} messages",
                       f"{MAX_MESSAGES} messages (MAX_MESSAGES)")
    for c in chunks:
        if not (len(MAGIC) < c.chunk_start_offset and c.chunk_start_offset + c.chunk_length <= footer.summary_start
                and set(c.message_index_offsets) <= set(channels)):
            raise Damage(f"its summary indexes a chunk at byte {c.chunk_start_offset} that cannot be there")
    return Index(footer.summary_start, stats, schemas, channels, chunks, metadata)


# --------------------------------------------------------------------------- scanning


@dataclass
class Scan:
    """What a scan from the start found: definitions, and where and why it stopped."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    profile: str | None = None  # None: not even the header could be read
    damage: str | None = None
    finished: bool = False  # reached the end of the data section
    good_bytes: int = len(MAGIC)  # where the last record read whole ends
    chunks: int = 0  # chunks decompressed


def scan_records(f: BinaryIO, size: int, scan: Scan) -> Iterator[tuple[Channel, Message]]:
    """Every message in file order, up to the end of the data section or the first damage
    (recorded in scan). A chunk's messages come all or none."""
    offset, crc = len(MAGIC), zlib.crc32(MAGIC)
    messages = 0
    try:
        while True:
            if offset >= size:
                scan.damage = f"the file ends at byte {size} without a footer (the writer did not finish)"
                return
            opcode, body = read_record(f, offset, size)
            record = parse_record(opcode, body, offset) if opcode in _SCANNED else None
            if scan.profile is None and not isinstance(record, Header):
                raise Damage(f"the first record (at byte {offset}) is not a header")
            if isinstance(record, DataEnd):
                if record.data_section_crc and record.data_section_crc != crc:
                    raise Damage("the data section fails its checksum (CRC): a record outside the chunks is damaged")
                scan.finished = True
                return
            if isinstance(record, Footer):
                scan.finished = True
                return
            crc = zlib.crc32(body, zlib.crc32(HEAD.pack(opcode, len(body)), crc))
            found: list[tuple[Channel, Message]] = []
            if isinstance(record, Chunk):
                scan.chunks += 1
            for r in chunk_records(record, offset) if isinstance(record, Chunk) else [record]:
                if isinstance(r, Header):
                    scan.profile = r.profile
                elif isinstance(r, Schema):
                    scan.schemas[r.id] = r
                elif isinstance(r, Channel):
                    scan.channels[r.id] = r
                elif isinstance(r, Metadata):
                    scan.metadata.append(r)
                elif isinstance(r, Message):
                    channel = scan.channels.get(r.channel_id)
                    if channel is None:
                        raise Damage(f"a message at byte {offset} names channel {r.channel_id}, which is not defined")
                    found.append((channel, r))
            messages += len(found)
            if messages > MAX_MESSAGES:
                raise Exceeded(f"the {record_kind(opcode)} record at byte {offset}", f"message {messages}",
                               f"{MAX_MESSAGES} messages in a file (MAX_MESSAGES)")
            offset += HEAD.size + len(body)
            scan.good_bytes = offset
            yield from found
    except Damage as e:
        scan.damage = str(e)


# --------------------------------------------------------------------------- the reader
