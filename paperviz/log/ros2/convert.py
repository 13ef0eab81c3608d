"""A bag → a paperviz log (`import_bag`): the plan (which topic goes where, the calibration,
the time base) and the one pass over the bag that writes it."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import cv2

from paperviz.errors import FrameError, InvalidParameter
from paperviz.log.errors import BagImportError, LogError
from paperviz.log.ros2.bag import BagTopic, _Bag, _reason
from paperviz.log.ros2.eye import _Eye
from paperviz.log.ros2.messages import (COMPRESSED_IMAGE, IMAGE, IMAGE_TYPES, JOINT_STATE, JOINT_TYPES,
                                        _ros2_type, _stamp_ns, compressed_image, curvature_message, frame_of, grey8,
                                        joint_states, ros_stamp)
from paperviz.log.ros2.options import CURVATURE_OUT, IMAGE_OUT, JOINTS_OUT, ImportOptions, ImportReport, Progress
from paperviz.log.writer import LogWriter, partial_path
from paperviz.vision.pipeline import Calibration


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
    vision = options.vision
    calibration = options.calibration or (options.calibrate(vision.scenario, vision.paper) if vision else None)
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




def _metadata(bag_path: Path, plan: _Plan, options: ImportOptions) -> dict:
    metadata: dict = {"bag": bag_path.name, "topic_map": plan.mapping, "counts": plan.counts,
                      "curvature": plan.curvature, "clock": plan.clock, "start_ns": str(plan.start_ns)}
    if options.vision is not None:
        metadata["vision"] = {"scenario": options.vision.scenario, "paper": options.vision.paper}
        metadata["scenario"], metadata["paper"] = options.vision.scenario, options.vision.paper
    if options.joint_names:
        metadata["joint_names_from_bag"] = dict(options.joint_names)
    return metadata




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
