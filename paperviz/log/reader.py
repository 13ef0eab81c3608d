"""Read a paperviz log (or any MCAP file): summary, time ranges and seeking, from the indexes.

`LogReader(path).summary()` reads only the file's footer, summary section, header and
metadata records — never a chunk of messages; `messages()` streams a time range and `at()`
gives the latest message on each topic at a time, both through the chunk indexes. A file
without a usable summary (a `.partial` file left by a killed process, a truncated or
corrupted one, or one written without indexes) is scanned from the start instead, up to its
last complete chunk, and the summary says so (`indexed`, `recovered`, `note`).

Nothing the file declares is believed before it is checked, so damaged input gives a
LogError or a recovered read, never another exception, a hang or a huge allocation:
- a record's length must fit in what is left of the file (or of its chunk, or of what its
  index says), so a damaged length is refused before anything is read or allocated;
- a chunk must declare a plausible uncompressed size (≤ MAX_CHUNK_BYTES, 64 MiB, and
  ≤ 1000× its compressed size above 16 MiB), which its zstd frame must agree with, and
  decompress to exactly that (never past it: decompression stops one byte beyond) and to
  its CRC; the summary section must match the footer's CRC;
- a field inside a record may not run past the record's end;
- a scan only moves forward, by at least one record header per step, so it ends;
- what a file may cost is bounded by paperviz.log.limits (a record's size, a chunk's
  uncompressed size and record count, the summary's size and chunk count, the messages in
  a file): an indexed file past one is refused with LimitExceeded, naming the record, what
  it claimed and the limit, before anything of that size is allocated; a scan stops there
  (recovered, the note says which limit).

Where damage is found: summary() on a file whose footer or summary section is missing or
damaged falls back to the scan (recovered=True, the note says why and how many messages
were read). messages() and at() on a scanned file stop quietly where the scan stopped (the
summary has said so). On an indexed file a chunk is only read when asked for, so a damaged
chunk there makes messages()/at() raise LogError naming the chunk's byte offset and time
range (messages before it have already been yielded); the summary stays as the intact
summary section says. Text inside the metadata record has no checksum in MCAP: a flipped
byte there is only caught when it breaks the record's structure or its UTF-8.

Scrubbing: a reader keeps the chunks it has decompressed and checked (their messages,
parsed), least recently used first out, up to `cache_bytes` of uncompressed chunk data
(DEFAULT_CACHE_BYTES, 64 MiB; 0 keeps none), so successive seeks near one another reuse
them instead of reading and decompressing again; every check above is made when a chunk is
first read. A scanned file's messages are kept the same way when they fit. `chunks_read`
counts the chunks read from the file (decompressed and checked, or refused as damaged),
`cache_hits` the chunk reads the cache answered.
"""

from __future__ import annotations

import heapq
import math
import numbers
import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO, Iterable, Iterator

from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, ChunkIndex, Message, Schema

from paperviz.errors import InvalidParameter
from paperviz.log.errors import LogError
from paperviz.log.limits import (MAX_MERGE_MESSAGES, MAX_MESSAGES, MESSAGE_OVERHEAD_BYTES, LimitExceeded,
                                 loads_bounded)
from paperviz.log.records import (HEAD, MAGIC, Damage, Exceeded, Index, Scan, chunk_records, describe,
                                  metadata_dict, parse_record, read_index, read_record, scan_records)

DEFAULT_CACHE_BYTES = 64 << 20  # uncompressed chunk bytes a reader keeps decompressed
_SCANNED = -1  # the cache's key for a scanned file's messages (chunks are keyed by their offset)
_RECORD_BYTES = MESSAGE_OVERHEAD_BYTES  # what a kept message costs besides its data (its parsed objects)


@dataclass(frozen=True)
class TopicSummary:
    name: str
    schema: str
    messages: int


@dataclass(frozen=True)
class LogSummary:
    """What a file holds; start_ns and end_ns are log times (integer ns) of its first and last
    message. indexed: it has a summary with chunk indexes (seeks are fast); recovered: it was
    damaged or unfinished and this is what could be read (the note says what and why)."""

    path: str
    profile: str
    topics: tuple[TopicSummary, ...]
    messages: int
    start_ns: int
    end_ns: int
    metadata: dict[str, str]
    indexed: bool
    recovered: bool = False
    note: str | None = None

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9 if self.messages else 0.0

    def topic(self, name: str) -> TopicSummary | None:
        return next((t for t in self.topics if t.name == name), None)

    def to_dict(self) -> dict:
        return {
            "path": self.path,
            "profile": self.profile,
            "topics": [{"name": t.name, "schema": t.schema, "messages": t.messages} for t in self.topics],
            "messages": self.messages,
            "duration_s": round(self.duration_s, 6),
            "start_ns": self.start_ns,
            "end_ns": self.end_ns,
            "metadata": self.metadata,
            "indexed": self.indexed,
            "recovered": self.recovered,
            "note": self.note,
        }


@dataclass(frozen=True)
class LogMessage:
    """One message: its topic, schema name, log time (integer ns) and encoded bytes; path:
    the file it came from (for error messages; not part of equality)."""

    topic: str
    schema: str
    time_ns: int
    raw: bytes = field(repr=False)
    encoding: str = "json"
    path: str = field(default="", repr=False, compare=False)

    @property
    def time_s(self) -> float:
        return self.time_ns / 1e9

    @property
    def data(self) -> dict:
        """The message decoded from JSON (LogError for a message that is not JSON)."""
        if self.encoding != "json":
            raise LogError(self.topic, f"messages are {self.encoding!r}, not JSON", "convert the bag first")
        try:
            return loads_bounded(self.raw)
        except (ValueError, RecursionError) as e:
            raise LogError(self.topic, f"the message at {self.time_s:.6f} s is not valid JSON ({describe(e)})") from None


# --------------------------------------------------------------------------- records, checked


class LogReader:
    """One log file. Cheap to create: nothing but its first bytes is read until asked.
    Times given to it are seconds of log time (trial time for paperviz logs).

    cache_bytes: how many bytes of decompressed chunks to keep for later reads (LRU,
    counted as the chunks' uncompressed sizes; 0: none), settable later. chunks_read: chunks
    read from the file so far (a damaged one too); cache_hits: chunk reads the cache
    answered. Safe to share between threads."""

    def __init__(self, path: str | Path, cache_bytes: int = DEFAULT_CACHE_BYTES) -> None:
        self._lock = threading.Lock()
        self._cache: OrderedDict[int, tuple[int, object]] = OrderedDict()  # key → (bytes, value)
        self._cache_used = 0
        self.cache_bytes = cache_bytes
        self.chunks_read = 0
        self.cache_hits = 0
        self.path = Path(path)
        try:
            self.size = self.path.stat().st_size
        except FileNotFoundError:
            raise LogError(self.path, "no such file") from None
        except OSError as e:
            raise LogError(self.path, f"cannot be read: {e.strerror or e}") from None
        if self.path.is_dir():
            raise LogError(self.path, "is a folder, not a log file")
        if self.size == 0:
            raise LogError(self.path, "is empty (0 bytes)", "a recording that never started")
        with self._open() as f:
            head = f.read(len(MAGIC))
        if head != MAGIC[: len(head)]:
            raise LogError(self.path, "is not an MCAP file (it does not start with the MCAP magic bytes)")
        if len(head) < len(MAGIC):
            raise LogError(self.path, f"is cut short: {self.size} bytes, inside the MCAP magic at its start")
        self._summary: LogSummary | None = None
        self._index: Index | None = None
        self._ordered = True  # a scanned file's messages are already in time order

    def _open(self) -> BinaryIO:
        try:
            return open(self.path, "rb")
        except OSError as e:
            raise LogError(self.path, f"cannot be read: {e.strerror or e}") from None

    # -- the chunk cache

    @property
    def cache_bytes(self) -> int:
        """The most uncompressed chunk bytes kept decompressed (0: none)."""
        return self._cache_bytes

    @cache_bytes.setter
    def cache_bytes(self, value: int) -> None:
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 0:
            raise InvalidParameter("cache_bytes", value, "a whole number of bytes ≥ 0 (0: keep no chunk)")
        with self._lock:
            self._cache_bytes = int(value)
            self._trim()

    @property
    def cached_bytes(self) -> int:
        """The uncompressed bytes of the chunks kept now."""
        return self._cache_used

    def clear_cache(self) -> None:
        with self._lock:
            self._cache.clear()
            self._cache_used = 0

    def _trim(self) -> None:
        while self._cache_used > self._cache_bytes:
            _, (size, _) = self._cache.popitem(last=False)
            self._cache_used -= size

    def _cached(self, key: int):
        with self._lock:
            hit = self._cache.get(key)
            if hit is None:
                return None
            self._cache.move_to_end(key)
            self.cache_hits += 1
            return hit[1]

    def _keep(self, key: int, size: int, value) -> None:
        with self._lock:
            if size > self._cache_bytes:
                return
            old = self._cache.pop(key, None)
            if old is not None:
                self._cache_used -= old[0]
            self._cache[key] = (size, value)
            self._cache_used += size
            self._trim()

    def _count(self, chunks: int) -> None:
        with self._lock:
            self.chunks_read += chunks

    # -- the summary

    def summary(self) -> LogSummary:
        """Topics, counts, duration and metadata: from the summary section when there is one
        (no message is read), else by scanning."""
        if self._summary is None:
            problem = None
            with self._open() as f:
                try:
                    self._index = read_index(f, self.size)
                except Exceeded as e:
                    raise self._refused(e) from None
                except Damage as e:
                    problem = str(e)
                if self._index is not None:
                    self._summary = self._indexed_summary(f, self._index)
            if self._summary is None:
                self._summary = self._scanned_summary(problem)
        return self._summary

    def _refused(self, e: Exceeded) -> LimitExceeded:
        return LimitExceeded(self.path, e.record, e.claimed, e.limit)

    def _indexed_summary(self, f: BinaryIO, index: Index) -> LogSummary:
        problems, profile, records = [], "", []
        try:
            opcode, body = read_record(f, len(MAGIC), index.data_end)
            if opcode != Opcode.HEADER:
                raise Damage(f"the record at byte {len(MAGIC)} is not a header")
            profile = parse_record(opcode, body, len(MAGIC)).profile
        except Damage as e:
            problems.append(f"its header is unreadable: {e}")
        for m in index.metadata:
            try:
                opcode, body = read_record(f, m.offset, min(m.offset + m.length, index.data_end))
                if opcode != Opcode.METADATA or HEAD.size + len(body) != m.length:
                    raise Damage(f"the summary indexes a metadata record at byte {m.offset} that is not there")
                records.append(parse_record(opcode, body, m.offset))
            except Damage as e:
                problems.append(f"its metadata record {m.name!r} is unreadable: {e}")
        stats = index.statistics
        topics = tuple(TopicSummary(ch.topic, index.schema_name(ch), int(stats.channel_message_counts.get(cid, 0)))
                       for cid, ch in sorted(index.channels.items()))
        note = "; ".join(problems) + " (the rest is from the intact summary section)" if problems else None
        return LogSummary(str(self.path), profile, topics, int(stats.message_count), int(stats.message_start_time),
                          int(stats.message_end_time), metadata_dict(records), indexed=True, recovered=bool(problems),
                          note=note)

    def _scanned_summary(self, index_problem: str | None) -> LogSummary:
        scan = Scan()
        counts: dict[int, int] = {}
        start, end, n, last, ordered = math.inf, -math.inf, 0, -math.inf, True
        kept: list | None = []  # the messages, for later reads, while they fit in the cache
        size = 0
        with self._open() as f:
            for channel, m in scan_records(f, self.size, scan):
                counts[channel.id] = counts.get(channel.id, 0) + 1
                ordered = ordered and m.log_time >= last
                last = m.log_time
                start, end, n = min(start, m.log_time), max(end, m.log_time), n + 1
                if kept is not None:
                    size += len(m.data) + _RECORD_BYTES
                    kept = kept if size <= self._cache_bytes else None
                    if kept is not None:
                        kept.append((channel, m))
        self._count(scan.chunks)
        if kept is not None and scan.profile is not None:
            self._keep(_SCANNED, size, (dict(scan.schemas), kept))
        if scan.profile is None:
            raise LogError(self.path, f"is not readable: {scan.damage}",
                           "nothing after the MCAP magic bytes can be read")
        self._ordered = ordered
        topics = tuple(TopicSummary(ch.topic, scan.schemas[ch.schema_id].name if ch.schema_id in scan.schemas else "",
                                    counts.get(cid, 0)) for cid, ch in sorted(scan.channels.items()))
        if not scan.finished:
            note = (f"recovered {n} messages up to the last complete chunk (the first {scan.good_bytes} of "
                    f"{self.size} bytes); then {scan.damage}")
        elif index_problem is not None:
            note = f"read all {n} messages by scanning, because {index_problem}"
        else:
            note = f"no index: read all {n} messages by scanning the file"
        return LogSummary(str(self.path), scan.profile, topics, n, int(start) if n else 0, int(end) if n else 0,
                          metadata_dict(scan.metadata), indexed=False,
                          recovered=not scan.finished or index_problem is not None, note=note)

    # -- messages

    def messages(self, topics: Iterable[str] | str | None = None, start_s: float | None = None,
                 end_s: float | None = None) -> Iterator[LogMessage]:
        """Messages with start_s ≤ t < end_s (seconds of log time) on the given topics, in time
        order (ties in file order). Streams chunk by chunk from the indexes; a scanned file
        streams too when its messages are in time order, else it is sorted in memory. A damaged
        chunk of an indexed file raises LogError when the iteration reaches it."""
        names = {topics} if isinstance(topics, str) else (set(topics) if topics is not None else None)
        start, end = _ns(start_s, "start_s"), _ns(end_s, "end_s")
        self.summary()
        if self._index is not None:
            return self._indexed_messages(names, start, end)
        found = self._scanned_messages(names, start, end)
        return found if self._ordered else iter(sorted(found, key=lambda m: m.time_ns))

    def _scanned_messages(self, names: set[str] | None, start: int | None, end: int | None) -> Iterator[LogMessage]:
        path = str(self.path)
        cached = self._cached(_SCANNED)
        if cached is not None:
            schemas, kept = cached
            for channel, m in kept:
                if _wanted(channel, m, names, start, end):
                    yield _message(channel, schemas, m, path)
            return
        scan = Scan()
        try:
            with self._open() as f:
                for channel, m in scan_records(f, self.size, scan):
                    if _wanted(channel, m, names, start, end):
                        yield _message(channel, scan.schemas, m, path)
        finally:
            self._count(scan.chunks)

    def _indexed_messages(self, names: set[str] | None, start: int | None, end: int | None) -> Iterator[LogMessage]:
        index = self._index
        ids = None if names is None else {cid for cid, ch in index.channels.items() if ch.topic in names}
        chunks = sorted((c for c in index.chunks if _may_hold(c, ids, start, end)),
                        key=lambda c: (c.message_start_time, c.chunk_start_offset))
        pending: list[tuple[int, int, int, LogMessage]] = []  # (time, chunk offset, position) orders the merge
        i = read = 0
        path = str(self.path)
        with _LazyFile(self) as f:
            while i < len(chunks) or pending:
                # A chunk not yet read holds nothing earlier than its start: read chunks until
                # the next one starts after the earliest message waiting.
                while i < len(chunks) and (not pending or chunks[i].message_start_time <= pending[0][0]):
                    c = chunks[i]
                    i += 1
                    held = self._chunk_messages(f, c)
                    read += len(held)
                    if read > MAX_MESSAGES:  # the statistics may understate what the chunks hold
                        raise LimitExceeded(self.path, f"the chunk at byte {c.chunk_start_offset}",
                                            f"message {read} of the file", f"{MAX_MESSAGES} messages (MAX_MESSAGES)")
                    if len(pending) + len(held) > MAX_MERGE_MESSAGES:  # overlapping chunks are merged in memory
                        raise LimitExceeded(self.path, f"the chunks overlapping in time up to byte {c.chunk_start_offset}",
                                            f"{len(pending) + len(held)} messages to merge at once",
                                            f"{MAX_MERGE_MESSAGES} messages (MAX_MERGE_MESSAGES)")
                    for pos, (channel, m) in enumerate(held):
                        if _wanted(channel, m, names, start, end):
                            heapq.heappush(pending, (m.log_time, c.chunk_start_offset, pos,
                                                     _message(channel, index.schemas, m, path)))
                if pending:
                    yield heapq.heappop(pending)[3]

    def _chunk_messages(self, files: "_LazyFile", c: ChunkIndex) -> list[tuple[Channel, Message]]:
        """The messages of an indexed chunk, checked against its index (from the cache when
        it was read before, else read, checked and kept); LogError if damaged."""
        at = c.chunk_start_offset
        cached = self._cached(at)
        if cached is not None:
            return cached
        self._count(1)  # counted when refused as damaged too
        out = self._read_chunk(files.get(), c)
        self._keep(at, c.uncompressed_size + len(out) * MESSAGE_OVERHEAD_BYTES, out)
        return out

    def _read_chunk(self, f: BinaryIO, c: ChunkIndex) -> list[tuple[Channel, Message]]:
        index = self._index
        at = c.chunk_start_offset
        try:
            opcode, body = read_record(f, at, at + c.chunk_length)
            if opcode != Opcode.CHUNK or HEAD.size + len(body) != c.chunk_length:
                raise Damage(f"the summary indexes a chunk at byte {at} that is not there")
            chunk: Chunk = parse_record(opcode, body, at)
            if (chunk.compression, len(chunk.data), chunk.uncompressed_size, chunk.message_start_time,
                    chunk.message_end_time) != (c.compression, c.compressed_size, c.uncompressed_size,
                                                c.message_start_time, c.message_end_time):
                raise Damage(f"the chunk at byte {at} does not match its index")
            out = []
            for r in chunk_records(chunk, at):
                if isinstance(r, Message):
                    channel = index.channels.get(r.channel_id)
                    if channel is None or not c.message_start_time <= r.log_time <= c.message_end_time:
                        raise Damage(f"a message in the chunk at byte {at} does not match the chunk's index")
                    out.append((channel, r))
            return out
        except Exceeded as e:
            raise self._refused(e) from None
        except Damage as e:
            raise LogError(self.path, f"is damaged: {e}; it holds the messages from {c.message_start_time / 1e9:.3f} s "
                           f"to {c.message_end_time / 1e9:.3f} s",
                           "the summary is intact; messages outside that time range can still be read") from None

    # -- seeking

    def at(self, time_s: float, topics: Iterable[str] | None = None) -> dict[str, LogMessage]:
        """The latest message at or before time_s (seconds of log time) on each topic (topics
        without one are left out; ties go to the later one in the file): the state of the
        trial at that instant, found through the indexes. LogError as for messages()."""
        summary = self.summary()
        wanted = {t.name for t in summary.topics if t.messages} if topics is None else set(topics)
        t_ns = _ns(time_s, "time_s")
        if self._index is None:
            out: dict[str, LogMessage] = {}
            for m in self._scanned_messages(wanted, None, None):
                if m.time_ns > t_ns:
                    if self._ordered:
                        break
                    continue
                if m.topic not in out or m.time_ns >= out[m.topic].time_ns:
                    out[m.topic] = m
            return out
        return self._indexed_at(wanted, t_ns)

    def _indexed_at(self, wanted: set[str], t_ns: int) -> dict[str, LogMessage]:
        index = self._index
        topic_of = {cid: ch.topic for cid, ch in index.channels.items() if ch.topic in wanted}
        # Chunks that can hold one, latest first: a chunk is skipped once every topic it holds
        # has a message later than anything in it.
        chunks = [c for c in index.chunks if c.message_start_time <= t_ns
                  and (not c.message_index_offsets or set(c.message_index_offsets) & set(topic_of))]
        chunks.sort(key=lambda c: (min(c.message_end_time, t_ns), c.chunk_start_offset), reverse=True)
        best: dict[str, tuple[tuple[int, int, int], Channel, Message]] = {}
        with _LazyFile(self) as f:
            for c in chunks:
                bound = min(c.message_end_time, t_ns)
                held = {topic_of[cid] for cid in c.message_index_offsets if cid in topic_of} \
                    if c.message_index_offsets else set(topic_of.values())
                if all(t in best and best[t][0][0] > bound for t in held):
                    continue
                for pos, (channel, m) in enumerate(self._chunk_messages(f, c)):
                    if channel.id in topic_of and m.log_time <= t_ns:
                        key = (m.log_time, c.chunk_start_offset, pos)
                        if channel.topic not in best or key > best[channel.topic][0]:
                            best[channel.topic] = (key, channel, m)
        path = str(self.path)
        return {t: _message(channel, index.schemas, m, path) for t, (_, channel, m) in best.items()}


class _LazyFile:
    """The reader's file, opened when a chunk is first read from it (not for cached ones)."""

    def __init__(self, reader: LogReader) -> None:
        self.reader = reader
        self.file: BinaryIO | None = None

    def get(self) -> BinaryIO:
        if self.file is None:
            self.file = self.reader._open()
        return self.file

    def __enter__(self) -> "_LazyFile":
        return self

    def __exit__(self, *exc) -> None:
        if self.file is not None:
            self.file.close()


def _ns(seconds: float | None, name: str) -> int | None:
    if seconds is None:
        return None
    if not isinstance(seconds, numbers.Real) or not math.isfinite(seconds):
        raise InvalidParameter(name, seconds, "a finite time in seconds")
    return int(round(seconds * 1e9))


def _wanted(channel: Channel, m: Message, names: set[str] | None, start: int | None, end: int | None) -> bool:
    return ((names is None or channel.topic in names) and (start is None or m.log_time >= start)
            and (end is None or m.log_time < end))


def _may_hold(c: ChunkIndex, ids: set[int] | None, start: int | None, end: int | None) -> bool:
    """Whether an indexed chunk may hold messages on these channels in [start, end) ns."""
    if (start is not None and c.message_end_time < start) or (end is not None and c.message_start_time >= end):
        return False
    return ids is None or not c.message_index_offsets or bool(ids & set(c.message_index_offsets))


def _message(channel: Channel, schemas: dict[int, Schema], m: Message, path: str = "") -> LogMessage:
    schema = schemas.get(channel.schema_id)
    return LogMessage(channel.topic, schema.name if schema is not None else "", int(m.log_time), bytes(m.data),
                      channel.message_encoding, path)


def read_summary(path: str | Path) -> LogSummary:
    return LogReader(path).summary()
