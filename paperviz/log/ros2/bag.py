"""Reading a rosbag2 MCAP file (profile `ros2`, CDR messages) with `mcap` and `mcap-ros2-support`, without ROS.

`bag_topics` lists a bag's topics and whether each can be decoded; `check_bag` decodes
every message and names the first topic that cannot be decoded, and why. `_Bag` is the
open file the import reads (the package's own): every failure of the mcap reader or the
CDR decoder comes out of it as a LogError or a BagImportError.
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap_ros2.decoder import DecoderFactory

from paperviz.log.errors import BagImportError, LogError
from paperviz.log.limits import MAX_CHUNK_BYTES, MAX_MESSAGES, LimitExceeded, size_text

MCAP_MAGIC = b"\x89MCAP0\r\n"
ROS2_PROFILE = "ros2"
CDR = "cdr"
ROS2MSG = "ros2msg"


@dataclass(frozen=True)
class BagTopic:
    """One topic of a bag.

    ros_type: the schema name, e.g. "sensor_msgs/msg/JointState" (None without a schema).
    serialization: the channel's message encoding ("cdr" in a rosbag2 MCAP).
    schema_encoding: how the type is defined ("ros2msg"; "" without a schema).
    decodable: whether its messages can be decoded; problem says why not.
    """

    name: str
    ros_type: str | None
    serialization: str
    schema_encoding: str
    message_count: int
    decodable: bool
    problem: str | None = None

    def to_dict(self) -> dict:
        return {"name": self.name, "ros_type": self.ros_type, "serialization": self.serialization,
                "schema_encoding": self.schema_encoding, "message_count": self.message_count,
                "decodable": self.decodable, "problem": self.problem}


def bag_topics(path: str | Path) -> list[BagTopic]:
    """Every topic of a bag with its message count, and whether its type can be decoded.

    Reads the bag's summary (or, without one, scans its records); decodes no message.
    Raises LogError when the file is not a readable rosbag2 MCAP.
    """
    with _Bag(path) as bag:
        return bag.topics()


def check_bag(path: str | Path) -> list[BagTopic]:
    """Decode every message of every topic; return the topics with the counts decoded.

    Raises BagImportError naming the first topic (with messages) that cannot be decoded and
    why: an unknown serialization, a schema the decoder rejects, or message data that does
    not fit its schema. Raises LogError when the file itself cannot be read.
    """
    with _Bag(path) as bag:
        topics = bag.topics()
        for t in topics:
            if t.message_count and not t.decodable:
                raise BagImportError(bag.path, t.name, t.problem or "its messages cannot be decoded")
        decoded = {t.name: 0 for t in topics}
        for channel, message in bag.messages():
            bag.decode(channel, message, decoded[channel.topic])
            decoded[channel.topic] += 1
        return [_with_count(t, decoded[t.name]) for t in topics]


def _with_count(topic: BagTopic, count: int) -> BagTopic:
    return BagTopic(topic.name, topic.ros_type, topic.serialization, topic.schema_encoding, count,
                    topic.decodable, topic.problem)



class _Bag:
    """An open rosbag2 MCAP file: its channels, schemas, message counts and decoders.

    Every failure of the mcap reader or the CDR decoder comes out as a LogError (the file)
    or a BagImportError (one topic), never as the library's own exception.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file = _open_mcap(self.path)
        try:
            self._reader = make_reader(self._file)
            self._check_profile()
            self.channels, self.schemas, self.counts = self._index()
        except LogError:
            self._file.close()
            raise
        except Exception as e:  # the mcap reader's McapError, struct.error, EndOfFile, …
            self._file.close()
            raise _damaged(self.path, e) from None
        self._factory = DecoderFactory()
        self._decoders: dict[int, Callable[[bytes], object]] = {}
        self._problems: dict[int, str | None] = {}

    def __enter__(self) -> "_Bag":
        return self

    def __exit__(self, *exc) -> None:
        self._file.close()

    def _check_profile(self) -> None:
        profile = self._reader.get_header().profile
        if profile != ROS2_PROFILE:
            raise LogError(self.path, f"is an MCAP file with profile {profile!r}, not a rosbag2 (profile 'ros2')",
                           "a paperviz log needs no conversion" if profile == "" else "")

    def _index(self) -> tuple[dict[int, Channel], dict[int, Schema], dict[int, int]]:
        """Channels, schemas and messages per channel id, from the summary when there is one."""
        summary = self._reader.get_summary()
        if summary is not None:  # the mcap reader allocates what a chunk declares: check it first
            for c in summary.chunk_indexes:
                if c.uncompressed_size > MAX_CHUNK_BYTES:
                    raise LimitExceeded(self.path, f"the chunk at byte {c.chunk_start_offset}",
                                        f"{size_text(c.uncompressed_size)} uncompressed",
                                        f"{size_text(MAX_CHUNK_BYTES)} (MAX_CHUNK_BYTES)")
            if summary.statistics is not None and summary.statistics.message_count > MAX_MESSAGES:
                raise LimitExceeded(self.path, "its statistics record", f"{summary.statistics.message_count} messages",
                                    f"{MAX_MESSAGES} messages (MAX_MESSAGES)")
        if summary is not None and summary.statistics is not None:
            counts = dict(summary.statistics.channel_message_counts)
            return dict(summary.channels), dict(summary.schemas), counts
        channels = dict(summary.channels) if summary is not None else {}
        schemas = dict(summary.schemas) if summary is not None else {}
        counts = {cid: 0 for cid in channels}
        for schema, channel, _message in self._reader.iter_messages(log_time_order=False):
            channels.setdefault(channel.id, channel)
            if schema is not None:
                schemas.setdefault(schema.id, schema)
            counts[channel.id] = counts.get(channel.id, 0) + 1
        return channels, schemas, counts

    def topics(self) -> list[BagTopic]:
        """The bag's topics in channel order."""
        out = []
        for cid, channel in sorted(self.channels.items()):
            schema = self.schemas.get(channel.schema_id)
            problem = self.problem(channel)
            out.append(BagTopic(channel.topic, schema.name if schema else None, channel.message_encoding,
                                schema.encoding if schema else "", self.counts.get(cid, 0), problem is None, problem))
        return out

    def problem(self, channel: Channel) -> str | None:
        """Why this channel's messages cannot be decoded, or None when they can."""
        if channel.id not in self._problems:
            self._problems[channel.id] = self._build_decoder(channel)
        return self._problems[channel.id]

    def _build_decoder(self, channel: Channel) -> str | None:
        """Build and keep the channel's decoder; return why it cannot be built, or None."""
        schema = self.schemas.get(channel.schema_id)
        if schema is None:
            return "it has no schema, so its messages cannot be decoded"
        if channel.message_encoding != CDR:
            return (f"its messages are serialized as {channel.message_encoding!r}, which no decoder here knows "
                    f"(a rosbag2 MCAP stores {CDR!r}, the ROS 2 default)")
        if schema.encoding != ROS2MSG:
            return (f"its type {schema.name!r} is defined as {schema.encoding!r}; "
                    f"the ROS 2 decoder reads only {ROS2MSG!r} (.msg) definitions")
        try:
            # The vendored rosidl parser prints its complaints to stderr: keep them out of the CLI's one line.
            with contextlib.redirect_stderr(io.StringIO()):
                decoder = self._factory.decoder_for(channel.message_encoding, schema)
        except Exception as e:  # the vendored parser raises its own types, ValueError, UnicodeDecodeError, …
            return _schema_problem(schema, e)
        if decoder is None:
            return f"the ROS 2 decoder does not accept its type {schema.name!r}"
        self._decoders[channel.id] = decoder
        return None

    def metadata(self) -> dict[str, dict[str, str]]:
        """The bag's MCAP metadata records: name → {key: value} (records of one name merged)."""
        out: dict[str, dict[str, str]] = {}
        try:
            for record in self._reader.iter_metadata():
                out.setdefault(record.name, {}).update(record.metadata)
        except Exception as e:  # a damaged metadata record or index
            raise _damaged(self.path, e) from None
        return out

    def messages(self) -> Iterator[tuple[Channel, Message]]:
        """Every (channel, message) of the bag in log-time order, undecoded."""
        it = self._reader.iter_messages()
        while True:
            try:
                _schema, channel, message = next(it)
            except StopIteration:
                return
            except Exception as e:  # a damaged chunk: McapError, zstd errors, struct.error, …
                raise _damaged(self.path, e) from None
            yield channel, message

    def decode(self, channel: Channel, message: Message, index: int) -> object:
        """The decoded ROS message (attributes as in its .msg); index: its place on the topic."""
        problem = self.problem(channel)
        if problem is not None:
            raise BagImportError(self.path, channel.topic, problem)
        try:
            return self._decoders[channel.id](message.data)
        except Exception as e:  # data that does not fit the schema: struct.error, ValueError, IndexError, …
            schema = self.schemas[channel.schema_id]
            raise BagImportError(self.path, channel.topic,
                                 f"message {index} (log time {message.log_time} ns, {len(message.data)} bytes) "
                                 f"is not a valid {schema.name}: {_reason(e)}") from None


def _open_mcap(path: Path) -> io.BufferedReader:
    """The file opened for reading, checked to start like an MCAP file."""
    if path.is_dir():
        raise LogError(path, "is a folder, not a bag file",
                       "rosbag2 records a folder with metadata.yaml and NAME_0.mcap: give the .mcap file")
    try:
        f = path.open("rb")
    except FileNotFoundError:
        raise LogError(path, "does not exist") from None
    except OSError as e:
        raise LogError(path, f"cannot be read: {e.strerror}") from None
    magic = f.read(len(MCAP_MAGIC))
    if magic != MCAP_MAGIC:
        f.close()
        if not magic:
            raise LogError(path, "is empty")
        raise LogError(path, "is not an MCAP file (it does not start with the MCAP magic bytes)",
                       "record with `ros2 bag record -s mcap`, or convert a .db3 bag with `ros2 bag convert`")
    f.seek(0)
    return f


def _damaged(path: Path, e: BaseException) -> LogError:
    return LogError(path, f"is truncated or damaged: {_reason(e)}",
                    "a recording cut short can be repaired with `mcap recover BAG -o FIXED.mcap`")


def _schema_problem(schema: Schema, e: BaseException) -> str:
    text = schema.data.decode(errors="replace")
    if any(line.strip() == "---" for line in text.splitlines()):
        return (f"its schema {schema.name!r} is a service or action definition (parts separated by '---'), "
                f"which the ROS 2 message decoder rejects")
    return f"the ROS 2 decoder rejects its schema {schema.name!r}: {_reason(e)}"


def _reason(e: BaseException) -> str:
    """The exception as one line: its type (struct.error, not a bare "error") and its text."""
    name = type(e).__name__
    name = f"{type(e).__module__}.{name}" if name == "error" else name
    text = " ".join(str(e).split())
    return f"{name}: {text}" if text else name

