"""Real robots' recordings in: rosbag2 MCAP files (profile `ros2`, CDR messages) → paperviz logs.

A bag is read with `mcap` and its CDR messages decoded by `mcap-ros2-support`, without
ROS. `bag_topics` lists a bag's topics and whether each can be decoded; `check_bag`
decodes every message and names the first topic that cannot be decoded, and why.
`import_bag` writes a paperviz log: `sensor_msgs/msg/JointState` → `/hand/joints`,
`sensor_msgs/msg/CompressedImage` and `sensor_msgs/msg/Image` → `/camera/image` (jpeg or
png). A ROS bag carries no paperviz curvature, so when it has frames and the import is
given a calibration (`VisionSetup`: scenario and paper, calibrated as a trial would), the
vision pipeline runs over the frames and adds `/vision/curvature`. A camera may start with
the sheet anywhere in view, or lose the dots in a fast move: a frame without every dot is
searched whole for them (the tracker's `acquire`) and tracking restarts from the dots found.

`convert_for_replay` is the same import with nothing to choose, for a server handed a raw
upload: it finds the topics, takes the calibration (and the time origin and joint names)
from the bag's own `paperviz.synthetic` or `paperviz.setup` metadata when there is one,
keeps the header stamps as the clock when they agree with the log times, and carries a
synthetic label into the log.

Times: a paperviz log's time is integer ns from an origin: by default the bag's first
message (its log time), with each message at its log time; `ImportOptions.clock="stamp"`
places each message at its header stamp instead and `start_ns` sets the origin. Each
message's `timestamp` field keeps the sensor's own clock (the ROS header stamp, or the
bag's log time when the stamp is zero).
"""

from __future__ import annotations

import base64
import contextlib
import io
import json
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Iterator

import cv2
import numpy as np
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap_ros2.decoder import DecoderFactory

from paperviz.errors import FrameError, InvalidParameter
from paperviz.log.decode import image_format, image_problem
from paperviz.log.errors import BagImportError, LogError
from paperviz.log.limits import (MAX_CHUNK_BYTES, MAX_IMAGE_BYTES, MAX_IMAGE_PIXELS, MAX_MESSAGES, LimitExceeded,
                                 size_text)
from paperviz.log.messages import vision_edges
from paperviz.log.schema import time_of
from paperviz.log.writer import LogWriter, partial_path
from paperviz.paper.spec import PRESETS
from paperviz.trial_setup import calibration_for
from paperviz.vision.pipeline import Calibration, VisionPipeline, VisionResult
from paperviz.vision.tracker import TrackerSettings, acquire

MCAP_MAGIC = b"\x89MCAP0\r\n"
ROS2_PROFILE = "ros2"
CDR = "cdr"
ROS2MSG = "ros2msg"
JOINT_STATE = "sensor_msgs/msg/JointState"
COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"
IMAGE = "sensor_msgs/msg/Image"
JOINT_TYPES = (JOINT_STATE,)
IMAGE_TYPES = (COMPRESSED_IMAGE, IMAGE)

JOINTS_OUT = "/hand/joints"
IMAGE_OUT = "/camera/image"
CURVATURE_OUT = "/vision/curvature"

CLOCKS = ("log", "stamp")  # a message's time in the log: its bag log time, or its header stamp
# Bag metadata records that describe the recording (the synthetic label, or a rig's own setup).
LABEL_NAMES = ("paperviz.synthetic", "paperviz.setup")
STAMPS_AGREE_NS = 1_000_000_000  # header stamps within 1 s of the log times are on the same clock
ACQUIRE_EVERY = 10  # frames between whole-frame searches for dots that stay lost (~3 ms each)

# sensor_msgs/Image encodings read here: (sample type, channels, conversion to OpenCV's order).
RAW_ENCODINGS: dict[str, tuple[type, int, int | None]] = {
    "mono8": (np.uint8, 1, None),
    "8UC1": (np.uint8, 1, None),
    "mono16": (np.uint16, 1, None),
    "16UC1": (np.uint16, 1, None),
    "bgr8": (np.uint8, 3, None),
    "8UC3": (np.uint8, 3, None),
    "rgb8": (np.uint8, 3, cv2.COLOR_RGB2BGR),
    "bgra8": (np.uint8, 4, None),
    "8UC4": (np.uint8, 4, None),
    "rgba8": (np.uint8, 4, cv2.COLOR_RGBA2BGRA),
}

Progress = Callable[[int, int], None]  # (messages done, messages to do)


# --------------------------------------------------------------------------- topics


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


# --------------------------------------------------------------------------- reading a bag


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


# --------------------------------------------------------------------------- messages


def ros_stamp(message: object, log_time_ns: int) -> dict:
    """{sec, nsec} of the message's header stamp, or of the log time (ns) when it has none."""
    header = getattr(message, "header", None)
    stamp = getattr(header, "stamp", None)
    sec, nsec = getattr(stamp, "sec", 0), getattr(stamp, "nanosec", 0)
    if (sec > 0 or nsec > 0) and sec >= 0 and 0 <= nsec < 1_000_000_000:
        return {"sec": int(sec), "nsec": int(nsec)}
    return time_of(log_time_ns)


def joint_states(message: object, stamp: dict) -> dict:
    """foxglove.JointStates of a sensor_msgs/JointState.

    Position (rad or m), velocity and effort are ROS arrays that may be empty or shorter
    than the names; a joint gets only the values present, and none that are NaN or ±inf
    (ROS's "unknown").
    """
    values = {key: list(getattr(message, key, None) or []) for key in ("position", "velocity", "effort")}
    joints = []
    for i, name in enumerate(message.name):  # type: ignore[attr-defined]
        joint: dict = {"name": str(name)}
        for key, column in values.items():
            if i < len(column) and math.isfinite(column[i]):
                joint[key] = float(column[i])
        joints.append(joint)
    return {"timestamp": stamp, "joints": joints}


def raw_image(message: object) -> np.ndarray:
    """The pixels of a sensor_msgs/Image: (H, W) or (H, W, C) uint8/uint16, colour as BGR(A).

    Honours the row step (padding) and is_bigendian. Raises ValueError for an encoding not
    in RAW_ENCODINGS or data too short for height × step.
    """
    encoding = str(message.encoding)  # type: ignore[attr-defined]
    if encoding not in RAW_ENCODINGS:
        raise ValueError(f"image encoding {encoding!r} is not one of {', '.join(RAW_ENCODINGS)}")
    sample, channels, conversion = RAW_ENCODINGS[encoding]
    height, width, step = int(message.height), int(message.width), int(message.step)  # type: ignore[attr-defined]
    data = bytes(message.data)  # type: ignore[attr-defined]
    row_bytes = width * channels * np.dtype(sample).itemsize
    if height == 0 or width == 0:
        raise ValueError(f"an empty {width}×{height} image")
    decoded = width * height * channels * np.dtype(sample).itemsize
    if width * height > MAX_IMAGE_PIXELS or decoded > MAX_IMAGE_BYTES:
        raise ValueError(f"it declares a {width}×{height} {encoding} image ({size_text(decoded)}), beyond the limit "
                         f"of {MAX_IMAGE_PIXELS} pixels (MAX_IMAGE_PIXELS) or {size_text(MAX_IMAGE_BYTES)} "
                         f"(MAX_IMAGE_BYTES)")
    if step < row_bytes or len(data) < step * height:
        raise ValueError(f"{len(data)} bytes of data for a {width}×{height} {encoding} image with a row step of "
                         f"{step} bytes (needs {row_bytes} bytes a row, {step * height} in all)")
    rows = np.frombuffer(data, np.uint8, count=step * height).reshape(height, step)[:, :row_bytes]
    dtype = np.dtype(sample).newbyteorder(">" if message.is_bigendian else "<")  # type: ignore[attr-defined]
    pixels = np.ascontiguousarray(rows).view(dtype).astype(sample).reshape(height, width, channels)
    pixels = pixels[:, :, 0] if channels == 1 else pixels
    return cv2.cvtColor(pixels, conversion) if conversion is not None else pixels


def compressed_format(ros_format: str) -> str | None:
    """"jpeg" or "png" from a sensor_msgs/CompressedImage format string, None when unknown.

    "jpeg", "png", "rgb8; jpeg compressed bgr8", "bgr8; png compressed bgr8" name their
    codec (after the ';' when there is one); "compressedDepth" data has a header before the
    png, so it counts as unknown.
    """
    text = ros_format.lower()
    if "compresseddepth" in text:
        return None
    words = set(re.split(r"[^a-z0-9]+", text.split(";")[-1]))
    if words & {"jpeg", "jpg"}:
        return "jpeg"
    if "png" in words:
        return "png"
    return None


def decode_image(data: bytes) -> np.ndarray:
    """Compressed image bytes → (H, W) or (H, W, C) pixels as stored; ValueError if not an
    image, or if a jpeg or png header declares more than the limits allow (checked before
    OpenCV allocates the pixels)."""
    if image_format(data) is not None and (problem := image_problem(data)) is not None:
        raise ValueError(problem)
    pixels = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED) if data else None
    if pixels is None:
        raise ValueError(f"its {len(data)} bytes of data are not an image OpenCV can decode")
    return pixels


def png_bytes(pixels: np.ndarray) -> bytes:
    """(H, W) uint8/uint16 or (H, W, 3|4) uint8 BGR(A) pixels → PNG file bytes."""
    ok, buf = cv2.imencode(".png", pixels)
    if not ok:
        raise ValueError(f"pixels of shape {pixels.shape} and type {pixels.dtype} cannot be stored as png")
    return buf.tobytes()


def grey8(pixels: np.ndarray) -> np.ndarray:
    """(H, W) uint8 grey frame for the vision pipeline: colour by luminance, 16-bit by its high byte."""
    if pixels.ndim == 3:
        pixels = cv2.cvtColor(pixels, cv2.COLOR_BGRA2GRAY if pixels.shape[2] == 4 else cv2.COLOR_BGR2GRAY)
    if pixels.dtype == np.uint16:
        pixels = (pixels >> 8).astype(np.uint8)
    return np.ascontiguousarray(pixels)


def frame_of(ros_type: str, message: object, need_pixels: bool) -> tuple[str, bytes, np.ndarray | None]:
    """(format "jpeg"/"png", file bytes, pixels or None) of a CompressedImage or an Image.

    jpeg and png data pass through unchanged; raw images and other codecs become png.
    Pixels are decoded only when need_pixels (or to re-encode). Raises ValueError.
    """
    if ros_type == IMAGE:
        pixels = raw_image(message)
        return "png", png_bytes(pixels), pixels
    data = bytes(message.data)  # type: ignore[attr-defined]
    fmt = compressed_format(str(message.format))  # type: ignore[attr-defined]
    if fmt is None:
        pixels = decode_image(data)
        return "png", png_bytes(pixels), pixels
    if not need_pixels and (problem := image_problem(data)) is not None:  # passed through: its header checked still
        raise ValueError(problem)
    return fmt, data, decode_image(data) if need_pixels else None


def compressed_image(message: object, stamp: dict, fmt: str, data: bytes) -> dict:
    """foxglove.CompressedImage: timestamp, the header's frame_id, format and base64 data."""
    header = getattr(message, "header", None)
    return {"timestamp": stamp, "frame_id": str(getattr(header, "frame_id", "")), "format": fmt,
            "data": base64.b64encode(data).decode("ascii")}


def curvature_message(result: VisionResult) -> dict:
    """paperviz.EdgeCurvature of one processed frame (no true_bend: there is no ground truth)."""
    return {"edges": vision_edges(result)}


# --------------------------------------------------------------------------- import


@dataclass(frozen=True)
class VisionSetup:
    """Calibrate the vision pipeline for imported frames exactly as a trial would: the
    scenario's camera preset moved out for the paper, its marker layout, and (one-handed)
    the hanging sheet as the reference pose. scenario: "two-handed" or "one-handed";
    paper: a paper preset (A4, A5, B5, Letter, paper-sim)."""

    scenario: str = "two-handed"
    paper: str = "A4"

    def __post_init__(self) -> None:
        if self.scenario not in ("two-handed", "one-handed"):
            raise InvalidParameter("scenario", self.scenario, "'two-handed' or 'one-handed'")
        if self.paper not in PRESETS:
            raise InvalidParameter("paper", self.paper, "one of " + ", ".join(PRESETS))

    def calibration(self) -> Calibration:
        """The calibration a trial of this scenario and paper uses (trial_setup.calibration_for)."""
        return calibration_for(self.scenario, self.paper)


@dataclass(frozen=True)
class ImportOptions:
    """How a bag becomes a paperviz log.

    joints_topic / image_topic: the bag topics to import as /hand/joints and /camera/image;
        None finds the one topic of the right type (JointState; CompressedImage or Image).
    vision: calibrate as a trial would and add /vision/curvature from the frames; or give
        calibration directly. Without either, no curvature is added (the report says why).
    skip_undecodable: import the mapped topics even when other topics cannot be decoded
        (by default any undecodable topic with messages stops the import).
    clock: "log" places each message at its bag log time (when the recorder received it);
        "stamp" at its header stamp (when the sensor took it; the log time when the stamp
        is zero), so a frame lands where it was exposed, not where it arrived.
    start_ns: the instant on that clock (ns, ROS time) that becomes t = 0 in the log; None:
        the bag's first message (its log time; with "stamp", the earliest first stamp of
        the imported topics). A message before it is an error.
    joint_names: (bag name, log name) pairs renaming joints (a driver's names → paperviz's);
        joints not named keep their bag name.
    """

    joints_topic: str | None = None
    image_topic: str | None = None
    vision: VisionSetup | None = None
    calibration: Calibration | None = None
    skip_undecodable: bool = False
    clock: str = "log"
    start_ns: int | None = None
    joint_names: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if self.vision is not None and self.calibration is not None:
            raise InvalidParameter("vision", self.vision, "None when a calibration is given")
        for name in ("joints_topic", "image_topic"):
            value = getattr(self, name)
            if value is not None and (not isinstance(value, str) or not value):
                raise InvalidParameter(name, value, "a topic name of the bag, or None to find it by type")
        if self.clock not in CLOCKS:
            raise InvalidParameter("clock", self.clock, "'log' (bag log times) or 'stamp' (header stamps)")
        if self.start_ns is not None and (isinstance(self.start_ns, bool) or not isinstance(self.start_ns, int)
                                          or self.start_ns < 0):
            raise InvalidParameter("start_ns", self.start_ns, "integer ns ≥ 0 on the chosen clock, or None")
        if not all(isinstance(p, tuple) and len(p) == 2 and all(isinstance(n, str) for n in p)
                   for p in self.joint_names):
            raise InvalidParameter("joint_names", self.joint_names, "(bag name, log name) pairs of strings")


@dataclass(frozen=True)
class ImportReport:
    """What import_bag (or convert_for_replay) did.

    topics: every topic of the bag; mapping: paperviz topic → bag topic imported;
    counts: messages written per paperviz topic; skipped: bag topics not imported;
    duration_ns: from the first to the last message of the bag (log times);
    curvature: "added", "no-frames" (nothing to run vision on) or "no-calibration";
    clock, start_ns: the log's time base ("log" or "stamp") and the bag instant (ns) that
    is its t = 0; acquired_frames: frames (0-based among the images) where the dots were
    found by searching the whole frame (the sheet away from its calibrated pose, or dots
    the tracker had lost); vision: the calibration used, if any; synthetic: the bag
    says it was made from a simulation; notes: what a person should know, one sentence each.
    """

    bag: Path
    out: Path
    topics: tuple[BagTopic, ...]
    mapping: dict[str, str]
    counts: dict[str, int]
    skipped: tuple[str, ...]
    duration_ns: int
    curvature: str
    frames_tracked: int = 0  # frames in which every marker was found
    clock: str = "log"
    start_ns: int = 0
    acquired_frames: tuple[int, ...] = ()
    vision: VisionSetup | None = None
    synthetic: bool = False
    notes: tuple[str, ...] = ()

    @property
    def curvature_note(self) -> str:
        return {
            "added": f"added by the vision pipeline ({self.frames_tracked} of {self.counts.get(IMAGE_OUT, 0)} frames "
                     "with every marker found)",
            "no-frames": "not added: the bag has no camera frames",
            "no-calibration": "not added: the frames need a calibration (a scenario and a paper, as a trial calibrates)",
        }[self.curvature]

    def to_dict(self) -> dict:
        return {"bag": str(self.bag), "out": str(self.out), "topics": [t.to_dict() for t in self.topics],
                "mapping": self.mapping, "counts": self.counts, "skipped": list(self.skipped),
                "duration_ns": self.duration_ns, "curvature": self.curvature, "frames_tracked": self.frames_tracked,
                "clock": self.clock, "start_ns": self.start_ns, "acquired_frames": list(self.acquired_frames),
                "vision": None if self.vision is None else {"scenario": self.vision.scenario,
                                                            "paper": self.vision.paper},
                "synthetic": self.synthetic, "notes": list(self.notes)}


class NothingToImport(BagImportError):
    """A bag without a joint-state or camera topic: what it holds, and how a bag that has
    them converts by hand."""

    def __init__(self, path: str | Path, cause: str, hint: str) -> None:
        self.topic = ""
        self.cause = cause
        LogError.__init__(self, path, cause, hint)


@dataclass
class _Plan:
    """The resolved import: which bag topic goes where, the vision if any, the time base."""

    joints: BagTopic | None
    image: BagTopic | None
    calibration: Calibration | None
    curvature: str
    counts: dict[str, int] = field(default_factory=dict)
    clock: str = "log"
    start_ns: int | None = None  # None: the first message's log time, known once it is read

    @property
    def mapping(self) -> dict[str, str]:
        pairs = ((JOINTS_OUT, self.joints), (IMAGE_OUT, self.image))
        return {out: t.name for out, t in pairs if t is not None}


def import_bag(bag_path: str | Path, out_path: str | Path, options: ImportOptions | None = None,
               progress: Progress | None = None) -> ImportReport:
    """Write the bag's joint states and camera frames (and curvature from them) as a paperviz log.

    out_path: a .mcap file; it appears only when the import succeeds (on any failure the
    writer's .partial file is removed and an existing out_path is left as it was).
    progress(done, total) is called per imported message. Raises LogError / BagImportError
    (naming the topic and the cause) and InvalidParameter (bad options or out path).
    """
    options = options or ImportOptions()
    bag_path, out_path = Path(bag_path), Path(out_path)
    _check_out(bag_path, out_path)
    with _Bag(bag_path) as bag:
        topics = bag.topics()
        return _import(bag, topics, _plan(bag, topics, options), out_path, options, progress)


# --------------------------------------------------------------------------- an upload, for the replay page


def convert_for_replay(bag_path: str | Path, out_path: str | Path, vision: VisionSetup | None = None,
                       progress: Progress | None = None) -> ImportReport:
    """Convert a raw rosbag2 upload for replay, choosing what `paperviz convert` is told.

    - Topics: the one JointState topic and the one CompressedImage/Image topic, found by
      type as import_bag finds them; topics that cannot be decoded are skipped (and named
      in the notes) rather than stopping the upload.
    - Calibration: vision if given, else the scenario and paper of the bag's
      `paperviz.synthetic` (or `paperviz.setup`) metadata record, so curvature is added;
      without either the frames are imported without curvature and a note says how to
      add it by hand.
    - Time: header stamps from the record's `trial_start_ns` when it has one (a synthetic
      trial's start, so the log's times are the trial's); else header stamps from the
      earliest when the bag's stamps agree with its log times (within 1 s); else log
      times from the first message. report.clock and report.start_ns say which.
    - Joint names: renamed to paperviz's by the record's `joint_map` (JSON) when present.
    - Metadata: source hardware, as any import; `synthetic` "true" and the record itself
      (`bag_label`, JSON) when the bag says it was made from a simulation.

    Raises BagImportError with how to convert by hand when the bag has nothing to import
    (NothingToImport) or two topics of a type; LogError when the file is not a readable
    rosbag2 MCAP; as import_bag otherwise.
    """
    bag_path, out_path = Path(bag_path), Path(out_path)
    _check_out(bag_path, out_path)
    with _Bag(bag_path) as bag:
        topics = bag.topics()
        joints, images = _candidates(topics, JOINT_TYPES), _candidates(topics, IMAGE_TYPES)
        by_hand = _by_hand(bag.path)
        if not joints and not images:
            listing = ", ".join(f"{t.name} ({t.ros_type})" for t in topics) or "none"
            raise NothingToImport(bag.path, f"has nothing to replay: no {JOINT_STATE}, {COMPRESSED_IMAGE} or {IMAGE} "
                                            f"topic with messages (its topics: {listing})",
                                  f"record the robot's joint states and camera; a bag that has them converts by "
                                  f"hand with `{by_hand}`")
        for found, what, option in ((joints, "joint-state", "--joints-topic"),
                                    (images, "camera-image", "--image-topic")):
            if len(found) > 1:
                raise BagImportError(bag.path, found[0].name,
                                     f"is one of {len(found)} {what} topics ({', '.join(t.name for t in found)}), so "
                                     f"the replay cannot choose; convert by hand with `{by_hand} {option} TOPIC`")
        record_name, record = _label(bag.metadata())
        notes: list[str] = []
        setup = vision or _setup_of(bag.path, record_name, record)
        rename = _joint_map(bag.path, record_name, record)
        options = ImportOptions(vision=setup, skip_undecodable=True, joint_names=tuple(rename.items()))
        plan = _plan(bag, topics, options)
        clock, start_ns, clock_note = _time_base(bag, plan, record_name, record)
        plan.clock, plan.start_ns = clock, start_ns
        options = replace(options, clock=clock, start_ns=start_ns)
        notes.append(clock_note)
        synthetic = record.get("synthetic", "").strip().lower() == "true"
        extra: dict = {}
        if synthetic:
            extra["synthetic"] = "true"
        if record:
            extra["bag_label"] = {"name": record_name, **record}
        report = _import(bag, topics, plan, out_path, options, progress, extra)
    if synthetic:
        notes.insert(0, f"synthetic: the bag says it was made by {record.get('made_by', 'a simulation')}, "
                        f"not recorded on a robot")
    if report.curvature == "added":
        source = "given" if vision is not None else f"from the bag's {record_name} metadata"
        notes.append(f"curvature {report.curvature_note}; calibrated as a {setup.scenario} trial on {setup.paper} "
                     f"({source})")
    elif report.curvature == "no-calibration":
        notes.append(f"no curvature: the bag does not say which scenario and paper it recorded; convert by hand "
                     f"with `{by_hand}` to add it")
    if report.acquired_frames:
        at = ", ".join(str(i) for i in report.acquired_frames)
        images_at = f"image{'s' * (len(report.acquired_frames) > 1)} {at}"
        notes.append(f"the dots were found by searching the whole frame at {images_at} "
                     f"(the sheet was away from its calibrated pose, or the tracker had lost them)")
    undecodable = [t.name for t in topics if t.message_count and not t.decodable]
    if undecodable:
        notes.append(f"skipped, cannot be decoded: {', '.join(undecodable)}")
    return replace(report, synthetic=synthetic, notes=tuple(notes))


def _by_hand(bag_path: Path) -> str:
    return (f"paperviz convert {bag_path.name} OUT.mcap --scenario {'|'.join(('one-handed', 'two-handed'))} "
            f"--paper {'|'.join(PRESETS)}")


def _label(metadata: dict[str, dict[str, str]]) -> tuple[str, dict[str, str]]:
    """The bag's description of itself: (record name, its keys), or ("", {})."""
    for name in LABEL_NAMES:
        if name in metadata:
            return name, dict(metadata[name])
    return "", {}


def _setup_of(path: Path, record_name: str, record: dict[str, str]) -> VisionSetup | None:
    """The calibration the bag's record names (scenario and paper), or None."""
    if "scenario" not in record:
        return None
    try:
        return VisionSetup(record["scenario"], record.get("paper", "A4"))
    except InvalidParameter as e:
        raise LogError(path, f"its {record_name} metadata names a calibration paperviz does not know: {e}",
                       f"convert by hand with `{_by_hand(path)}`") from None


def _joint_map(path: Path, record_name: str, record: dict[str, str]) -> dict[str, str]:
    """The record's joint_map (bag name → paperviz name), or {}."""
    if "joint_map" not in record:
        return {}
    try:
        names = json.loads(record["joint_map"])
    except ValueError:
        names = None
    if not isinstance(names, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in names.items()):
        raise LogError(path, f"its {record_name} metadata has a joint_map that is not a JSON object of names")
    return names


def _time_base(bag: _Bag, plan: _Plan, record_name: str, record: dict[str, str]) -> tuple[str, int | None, str]:
    """(clock, start_ns, a note saying which): the record's trial start on the stamps' clock;
    else header stamps when they are on the log's clock, from the earliest; else log times."""
    if "trial_start_ns" in record:
        try:
            start = int(record["trial_start_ns"])
        except ValueError:
            raise LogError(bag.path, f"its {record_name} metadata has a trial_start_ns that is not integer ns: "
                                     f"{record['trial_start_ns']!r}") from None
        return "stamp", start, (f"times: header stamps, t = 0 at the trial's start ({record_name} trial_start_ns "
                                f"{start} ns)")
    firsts = _first_stamps(bag, plan)
    apart = {topic: abs(stamp - log) for topic, (stamp, log) in firsts.items()}
    if apart and all(d < STAMPS_AGREE_NS for d in apart.values()):
        start = min(stamp for stamp, _ in firsts.values())
        return "stamp", start, f"times: header stamps, t = 0 at the earliest first stamp ({start} ns)"
    worst = max(apart, key=apart.get) if apart else None
    why = f" ({worst}'s stamps are {apart[worst] / 1e9:.1f} s from its log times)" if worst else ""
    return "log", None, (f"times: the bag's log times from its first message; the header stamps are on another "
                         f"clock{why}")


def _import(bag: _Bag, topics: list[BagTopic], plan: _Plan, out_path: Path, options: ImportOptions,
            progress: Progress | None, extra_metadata: dict | None = None) -> ImportReport:
    """The one pass of an import whose plan is made: write the log, report what was done."""
    if plan.clock == "stamp" and plan.start_ns is None:
        firsts = _first_stamps(bag, plan)
        plan.start_ns = min((stamp for stamp, _ in firsts.values()), default=None)
    copy = _Copy(bag, plan, dict(options.joint_names))
    try:
        duration_ns = copy.run(progress, lambda: _open_log(out_path, bag.path, plan, options, extra_metadata))
    except BaseException as e:
        if copy.writer is not None:
            copy.writer.abandon()
        partial_path(out_path).unlink(missing_ok=True)
        if isinstance(e, OSError):
            raise LogError(out_path, f"cannot be written: {e.strerror or e}") from None
        raise
    writer = copy.writer or _open_log(out_path, bag.path, plan, options, extra_metadata)  # a bag without messages
    writer.close()
    skipped = tuple(t.name for t in topics if t.name not in plan.mapping.values())
    eye = copy.eye
    return ImportReport(bag.path, out_path, tuple(topics), plan.mapping, dict(plan.counts), skipped, duration_ns,
                        plan.curvature, copy.tracked, plan.clock, plan.start_ns or 0,
                        tuple(eye.acquired) if eye is not None else (), options.vision)


def _open_log(out_path: Path, bag_path: Path, plan: _Plan, options: ImportOptions,
              extra_metadata: dict | None) -> LogWriter:
    """The log's writer, opened once the time origin is known (it goes into the metadata)."""
    return LogWriter(out_path, {**_metadata(bag_path, plan, options), **(extra_metadata or {})}, source="hardware")


def _check_out(bag_path: Path, out_path: Path) -> None:
    """Refuse an output the writer would refuse before the bag is read (it may take a while)."""
    if out_path.suffix != ".mcap":
        raise InvalidParameter("out_path", str(out_path), "a file name ending in .mcap")
    if not out_path.parent.is_dir():
        raise LogError(out_path.parent, "does not exist", "create the folder for the log first")
    if out_path.exists() and bag_path.exists() and out_path.resolve() == bag_path.resolve():
        raise InvalidParameter("out_path", str(out_path), "a file other than the bag")


def _plan(bag: _Bag, topics: list[BagTopic], options: ImportOptions) -> _Plan:
    joints = _pick(bag.path, topics, options.joints_topic, JOINT_TYPES, "joint-state", "joints_topic")
    image = _pick(bag.path, topics, options.image_topic, IMAGE_TYPES, "camera-image", "image_topic")
    mapped = {t.name for t in (joints, image) if t is not None}
    for t in topics:
        if t.message_count and not t.decodable and (t.name in mapped or not options.skip_undecodable):
            cause = t.problem or "its messages cannot be decoded"
            if mapped and t.name not in mapped:
                cause += "; skip_undecodable (paperviz convert --skip-undecodable) imports the other topics anyway"
            raise BagImportError(bag.path, t.name, cause)
    if joints is None and image is None:
        listing = ", ".join(f"{t.name} ({t.ros_type})" for t in topics) or "none"
        raise LogError(bag.path, f"has nothing to import: no {JOINT_STATE}, {COMPRESSED_IMAGE} or {IMAGE} topic "
                                 f"with messages (its topics: {listing})")
    calibration, curvature = _calibration(image, options)
    counts = {JOINTS_OUT: joints.message_count if joints else 0, IMAGE_OUT: image.message_count if image else 0,
              CURVATURE_OUT: image.message_count if image and calibration else 0}
    return _Plan(joints, image, calibration, curvature, counts, options.clock, options.start_ns)


def _calibration(image: BagTopic | None, options: ImportOptions) -> tuple[Calibration | None, str]:
    """The calibration for the frames, if there are frames and one is given; and the curvature status."""
    if image is None or not image.message_count:
        return None, "no-frames"
    calibration = options.calibration or (options.vision.calibration() if options.vision else None)
    if calibration is None:
        return None, "no-calibration"
    return calibration, "added"


def _pick(path: Path, topics: list[BagTopic], wanted: str | None, types: tuple[str, ...], what: str,
          option: str) -> BagTopic | None:
    """The mapped topic (checked to exist and have a right type) or the one topic of a right type."""
    if wanted is not None:
        found = next((t for t in topics if t.name == wanted), None)
        if found is None:
            names = ", ".join(t.name for t in topics) or "none"
            raise BagImportError(path, wanted, f"is not in the bag (its topics: {names})")
        if _ros2_type(found.ros_type) not in types:
            raise BagImportError(path, wanted, f"carries {found.ros_type}, not {' or '.join(types)}")
        return found
    candidates = _candidates(topics, types)
    if len(candidates) > 1:
        names = ", ".join(t.name for t in candidates)
        raise LogError(path, f"has {len(candidates)} {what} topics: {names}",
                       f"choose one with ImportOptions.{option} (paperviz convert --{option.replace('_', '-')})")
    return candidates[0] if candidates else None


def _candidates(topics: list[BagTopic], types: tuple[str, ...]) -> list[BagTopic]:
    """The topics of one of these types that have messages."""
    return [t for t in topics if _ros2_type(t.ros_type) in types and t.message_count > 0]


def _ros2_type(ros_type: str | None) -> str | None:
    """"sensor_msgs/JointState" (ROS 1 style) → "sensor_msgs/msg/JointState"."""
    if ros_type is None or ros_type.count("/") != 1:
        return ros_type
    package, name = ros_type.split("/")
    return f"{package}/msg/{name}"


def _metadata(bag_path: Path, plan: _Plan, options: ImportOptions) -> dict:
    metadata: dict = {"bag": bag_path.name, "topic_map": plan.mapping, "counts": plan.counts,
                      "curvature": plan.curvature, "clock": plan.clock, "start_ns": str(plan.start_ns)}
    if options.vision is not None:
        metadata["vision"] = {"scenario": options.vision.scenario, "paper": options.vision.paper}
        metadata["scenario"], metadata["paper"] = options.vision.scenario, options.vision.paper
    if options.joint_names:
        metadata["joint_names_from_bag"] = dict(options.joint_names)
    return metadata


def _stamp_ns(stamp: dict) -> int:
    return stamp["sec"] * 1_000_000_000 + stamp["nsec"]


def _first_stamps(bag: _Bag, plan: _Plan) -> dict[str, tuple[int, int]]:
    """(header stamp, log time) in ns of the first message of each imported topic: reads the
    bag only until each has been seen (messages of other topics are not decoded)."""
    wanted = set(plan.mapping.values())
    seen: dict[str, tuple[int, int]] = {}
    for channel, message in bag.messages():
        if channel.topic in wanted and channel.topic not in seen:
            ros = bag.decode(channel, message, 0)
            seen[channel.topic] = (_stamp_ns(ros_stamp(ros, message.log_time)), message.log_time)
            if len(seen) == len(wanted):
                break
    return seen


class _Eye:
    """The vision pipeline over a bag's frames, with a cold start and a search for lost dots.

    The tracker starts where the calibration put the dots (the sheet at its calibrated
    pose) and follows them from frame to frame. A bag's camera may start with the sheet
    elsewhere (mid-swing, say), where the tracker would never find them, and after a fast
    move that lost them the tracker's local search may not find them again in a noisy
    camera. So a frame where the dots are not all found is searched whole: the first
    frame, and then every ACQUIRE_EVERY frames while they stay lost. The dots found (all
    of them, or the search changes nothing) become the edges' start positions (several
    edges: each dot to the marker nearest it, in one assignment; each edge's dots in the
    calibrated order along the edge) and the pipeline restarts from them on that frame.
    """

    def __init__(self, calibration: Calibration) -> None:
        self.calibration = calibration
        self.pipeline = VisionPipeline(calibration)
        self.missing = 0  # frames in a row without every dot
        self.frames = 0
        self.acquired: list[int] = []  # frames where the dots were found by the whole-frame search

    def process(self, frame: np.ndarray, time_s: float) -> VisionResult:
        index = self.frames
        self.frames += 1
        result = self.pipeline.process(frame, time_s)
        if result.markers_found:
            self.missing = 0
            return result
        self.missing += 1
        if not (index == 0 or self.missing % ACQUIRE_EVERY == 0):
            return result
        last_seen = [e.track.uv for e in result.edges]  # a lost dot keeps its last place
        starts = _acquired_edges(frame, self.calibration, last_seen, self.pipeline.tracker_settings)
        if starts is None:
            return result
        calibration = replace(self.calibration, edges=tuple(replace(e, initial_uv=uv)
                                                            for e, uv in zip(self.calibration.edges, starts)))
        pipeline = VisionPipeline(calibration, tracker_settings=self.pipeline.tracker_settings,
                                  trigger_settings=self.pipeline.trigger_settings)
        again = pipeline.process(frame, time_s)
        if not again.markers_found:
            return result
        self.pipeline, self.missing = pipeline, 0
        self.acquired.append(index)
        return again


def _acquired_edges(frame: np.ndarray, calibration: Calibration, last_seen: list[np.ndarray],
                    settings: TrackerSettings) -> list[np.ndarray] | None:
    """Each edge's (count, 2) dot centres found anywhere in the frame, or None when not all
    are there; last_seen: each edge's (count, 2) last known dots, which say whose a dot is
    and which way along the edge they run."""
    edges = calibration.edges
    counts = [e.layout.count for e in edges]
    uv = acquire(frame, sum(counts), settings)
    if np.isnan(uv).any():
        return None
    if len(edges) > 1:  # which dot is whose: the assignment nearest the last known positions
        from scipy.optimize import linear_sum_assignment  # only several edges need it

        known = np.vstack(last_seen)
        rows, cols = linear_sum_assignment(np.linalg.norm(known[:, None, :] - uv[None, :, :], axis=2))
        uv = uv[cols[np.argsort(rows)]]
    out, at = [], 0
    for seen, n in zip(last_seen, counts):
        out.append(_along_edge(uv[at:at + n], seen))
        at += n
    return out


def _along_edge(uv: np.ndarray, known_uv: np.ndarray) -> np.ndarray:
    """(n, 2) dots ordered along their line, first to last the way the known dots run."""
    centred = uv - uv.mean(axis=0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][0]
    if np.dot(axis, known_uv[-1] - known_uv[0]) < 0.0:
        axis = -axis
    return uv[np.argsort(centred @ axis)]


class _Copy:
    """One pass over the bag: the mapped topics' messages converted and written.

    The writer is opened at the first message (the origin it records may be the first
    message's log time); open_log makes it.
    """

    def __init__(self, bag: _Bag, plan: _Plan, rename: dict[str, str]) -> None:
        self.bag, self.plan, self.rename = bag, plan, rename
        self.writer: LogWriter | None = None
        self.joints = plan.joints.name if plan.joints else None
        self.image = plan.image.name if plan.image else None
        self.image_type = _ros2_type(plan.image.ros_type) if plan.image else None
        self.eye = _Eye(plan.calibration) if plan.calibration is not None else None
        self.tracked = 0  # frames in which every marker was found

    def run(self, progress: Progress | None, open_log: Callable[[], LogWriter]) -> int:
        """Write every message of the mapped topics; return the bag's duration (ns of log time)."""
        total = self.plan.counts[JOINTS_OUT] + self.plan.counts[IMAGE_OUT]
        seen = {topic: 0 for topic in (self.joints, self.image) if topic is not None}  # messages per mapped topic
        stamped = self.plan.clock == "stamp"
        first = last = None
        for channel, message in self.bag.messages():  # every topic: the first message is the default t = 0
            if first is None:
                first = message.log_time
                if self.plan.start_ns is None:
                    self.plan.start_ns = first
                self.writer = open_log()
            last = message.log_time
            if channel.topic not in seen:
                continue
            index = seen[channel.topic]
            seen[channel.topic] += 1
            ros = self.bag.decode(channel, message, index)
            stamp = ros_stamp(ros, message.log_time)
            t_ns = (_stamp_ns(stamp) if stamped else message.log_time) - self.plan.start_ns
            if t_ns < 0:
                raise self._error(channel.topic, f"message {index} ({'stamp' if stamped else 'log time'} "
                                                 f"{_stamp_ns(stamp) if stamped else message.log_time} ns) is "
                                                 f"{-t_ns / 1e6:.3f} ms before the log's start "
                                                 f"({self.plan.start_ns} ns)")
            if channel.topic == self.joints:
                self._joints(index, ros, stamp, t_ns)
            else:
                self._frame(index, ros, stamp, t_ns)
            if progress is not None:
                progress(sum(seen.values()), total)
        return last - first if first is not None else 0

    def _error(self, topic: str | None, cause: str) -> BagImportError:
        return BagImportError(self.bag.path, topic or "", cause)

    def _joints(self, index: int, ros: object, stamp: dict, t_ns: int) -> None:
        try:
            message = joint_states(ros, stamp)
        except (TypeError, ValueError, AttributeError) as e:
            raise self._error(self.joints, f"message {index} is not a usable JointState: {_reason(e)}") from None
        if self.rename:
            for joint in message["joints"]:
                joint["name"] = self.rename.get(joint["name"], joint["name"])
        self.writer.write(JOINTS_OUT, t_ns, message)

    def _frame(self, index: int, ros: object, stamp: dict, t_ns: int) -> None:
        """One camera frame to /camera/image and, with a calibration, its curvature to /vision/curvature."""
        eye = self.eye
        try:
            fmt, data, pixels = frame_of(self.image_type or "", ros, need_pixels=eye is not None)
        except ValueError as e:  # raised here with a sentence that says what is wrong
            raise self._error(self.image, f"message {index}: {e}") from None
        except (TypeError, AttributeError, cv2.error) as e:
            raise self._error(self.image, f"message {index} is not a usable image: {_reason(e)}") from None
        self.writer.write(IMAGE_OUT, t_ns, compressed_image(ros, stamp, fmt, data))
        if eye is None or pixels is None:
            return
        try:
            result = eye.process(grey8(pixels), t_ns / 1e9)
        except FrameError:
            h, w = eye.calibration.camera.frame_shape
            raise self._error(self.image, f"message {index} is a {pixels.shape[1]}×{pixels.shape[0]} frame; "
                                          f"the calibrated camera takes {w}×{h} frames") from None
        self.writer.write(CURVATURE_OUT, t_ns, curvature_message(result))
        self.tracked += result.markers_found
