"""Write one paperviz log: an MCAP file, zstd chunks, JSON messages on the format's topics.

The file is written as `<path>.partial` and renamed to `<path>` by close(); a process
killed mid-trial leaves the `.partial` file, whose complete chunks the reader recovers. The
file is unbuffered on the Python side, so a chunk is on disk as soon as it is complete.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Mapping

from mcap.writer import CompressionType, Writer

from paperviz import __version__
from paperviz.errors import InvalidParameter
from paperviz.log.errors import LogError
from paperviz.log.schema import FORMAT_VERSION, METADATA_NAME, PROFILE, TOPICS, Topic

CHUNK_BYTES = 1 << 20  # 1 MiB of messages per chunk: a seek decompresses at most this much
OUTCOME_METADATA_NAME = "paperviz.outcome"  # the outcome again, as metadata: a listing reads it without a chunk
PARTIAL_SUFFIX = ".partial"
SOURCES = ("simulator", "hardware")


def partial_path(path: str | Path) -> Path:
    p = Path(path)
    return p.with_name(p.name + PARTIAL_SUFFIX)


def check_path(path: str | Path) -> Path:
    """The path a log can be written to, or the error that says why not, raised before
    anything is created: a name ending in .mcap (InvalidParameter), in a folder that exists
    and can be written, and neither it nor its .partial file a folder (LogError)."""
    p = Path(path)
    if p.suffix != ".mcap":
        raise InvalidParameter("path", str(path), "a file name ending in .mcap")
    if not p.parent.is_dir():
        raise LogError(p, "its folder does not exist", "create it first")
    for target in (p, partial_path(p)):
        if target.is_dir():
            raise LogError(target, "is a folder", "give the log a file name")
    if not os.access(p.parent, os.W_OK | os.X_OK):
        raise LogError(p, "cannot be written: its folder is not writable")
    return p


class LogWriter:
    """Messages in, an MCAP file out. Use as a context manager or call close().

    metadata: the trial's parameters (values are turned into strings; nested ones into
    JSON); source: "simulator" or "hardware". The metadata record also gets the format and
    software versions. Topics must be the format's (schema.TOPICS) unless extra_topics adds
    more.
    """

    def __init__(self, path: str | Path, metadata: Mapping[str, object], source: str = "simulator",
                 chunk_bytes: int = CHUNK_BYTES, extra_topics: Mapping[str, Topic] | None = None) -> None:
        if source not in SOURCES:
            raise InvalidParameter("source", source, "'simulator' or 'hardware'")
        self.path = check_path(path)
        self.topics = {**TOPICS, **(extra_topics or {})}
        self.partial = partial_path(self.path)
        try:
            self._file = open(self.partial, "wb")
        except OSError as e:
            raise LogError(self.partial, f"cannot be written: {e.strerror}") from None
        self._writer = Writer(self._file, chunk_size=chunk_bytes, compression=CompressionType.ZSTD, enable_data_crcs=True)
        self._writer.start(profile=PROFILE, library=f"paperviz {__version__}")
        self._channels: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self.bytes_in = 0  # JSON bytes handed to the writer
        self.messages = 0
        self.last_ns = 0
        record = {"format_version": FORMAT_VERSION, "software_version": __version__, "source": source}
        record.update(_strings(metadata))
        self._writer.add_metadata(METADATA_NAME, record)
        self._records = {METADATA_NAME}
        self.closed = False

    def _channel(self, topic: str) -> int:
        channel = self._channels.get(topic)
        if channel is None:
            if topic not in self.topics:
                raise InvalidParameter("topic", topic, "one of " + ", ".join(self.topics))
            t = self.topics[topic]
            schema = self._writer.register_schema(t.schema_name, "jsonschema", t.schema_bytes)
            channel = self._writer.register_channel(topic, "json", schema)
            self._channels[topic] = channel
            self._sequence[topic] = 0
        return channel

    def write(self, topic: str, time_ns: int, message: Mapping) -> None:
        """One message at time_ns (integer nanoseconds from trial start)."""
        if self.closed:
            raise LogError(self.path, "is already closed")
        if not isinstance(time_ns, int) or time_ns < 0:
            raise InvalidParameter("time_ns", time_ns, "integer nanoseconds ≥ 0 from trial start")
        data = json.dumps(message, separators=(",", ":"), allow_nan=False).encode()
        self.write_raw(topic, time_ns, data)

    def write_raw(self, topic: str, time_ns: int, data: bytes) -> None:
        """One message already encoded as JSON bytes."""
        channel = self._channel(topic)
        seq = self._sequence[topic]
        self._sequence[topic] = seq + 1
        self._writer.add_message(channel, log_time=time_ns, data=data, publish_time=time_ns, sequence=seq)
        self.bytes_in += len(data)
        self.messages += 1
        self.last_ns = max(self.last_ns, time_ns)

    def add_metadata(self, name: str, values: Mapping[str, object]) -> None:
        """Another metadata record (values as for the trial record: strings kept, the rest
        JSON), e.g. the outcome at the end (OUTCOME_METADATA_NAME). The summary section
        indexes every record, so a reader finds it without reading a chunk. One record per
        name; the trial record's name is taken."""
        if self.closed:
            raise LogError(self.path, "is already closed")
        if not isinstance(name, str) or not name or name in self._records:
            raise InvalidParameter("name", name, "a metadata record name not yet used in this log")
        self._records.add(name)
        self._writer.add_metadata(name, _strings(values))

    def close(self) -> Path:
        """Finish the file (summary, indexes) and move it to its final name."""
        if self.closed:
            return self.path
        self.closed = True
        self._writer.finish()
        self._file.close()
        os.replace(self.partial, self.path)
        return self.path

    def flush(self) -> None:
        """End the chunk in progress and push it to the disk: a process killed after this
        loses nothing written before it."""
        self._writer.flush()

    def abandon(self) -> None:
        """Stop without a summary (an interrupted trial): what was written stays in the
        .partial file, the chunk in progress included, for the reader to recover."""
        if not self.closed:
            self.closed = True
            try:
                self._writer.flush()
            finally:
                self._file.close()

    def __enter__(self) -> "LogWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None or not issubclass(exc_type, (KeyboardInterrupt, SystemExit)):
            self.close()
        else:
            self.abandon()


def _strings(values: Mapping[str, object]) -> dict[str, str]:
    """MCAP metadata values are strings: strings as they are, everything else as JSON."""
    return {str(k): v if isinstance(v, str) else json.dumps(v) for k, v in values.items()}
