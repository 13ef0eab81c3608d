"""A raw rosbag2 upload converted for the replay page: `convert_for_replay`, the import with nothing to choose.

It finds the topics, takes the scenario and paper to calibrate for (and the time origin
and joint names) from the bag's own `paperviz.synthetic` or `paperviz.setup` metadata
when there is one, keeps the header stamps as the clock when they agree with the log
times, and carries a synthetic label into the log.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from paperviz.errors import InvalidParameter
from paperviz.log.errors import BagImportError, LogError
from paperviz.log.ros2.bag import _Bag
from paperviz.log.ros2.convert import _check_out, _candidates, _first_stamps, _import, _Plan, _plan
from paperviz.log.ros2.messages import COMPRESSED_IMAGE, IMAGE, IMAGE_TYPES, JOINT_STATE, JOINT_TYPES
from paperviz.log.ros2.options import Calibrate, ImportOptions, ImportReport, NothingToImport, Progress, VisionSetup
from paperviz.paper.spec import PRESETS

# Bag metadata records that describe the recording (the synthetic label, or a rig's own setup).
LABEL_NAMES = ("paperviz.synthetic", "paperviz.setup")
STAMPS_AGREE_NS = 1_000_000_000  # header stamps within 1 s of the log times are on the same clock


def convert_for_replay(bag_path: str | Path, out_path: str | Path, vision: VisionSetup | None = None,
                       progress: Progress | None = None, *, calibrate: Calibrate) -> ImportReport:
    """Convert a raw rosbag2 upload for replay, choosing what `paperviz convert` is told.

    - Topics: the one JointState topic and the one CompressedImage/Image topic, found by
      type as import_bag finds them; topics that cannot be decoded are skipped (and named
      in the notes) rather than stopping the upload.
    - Calibration: vision if given, else the scenario and paper of the bag's
      `paperviz.synthetic` (or `paperviz.setup`) metadata record, so curvature is added;
      without either the frames are imported without curvature and a note says how to
      add it by hand. calibrate gives the calibration for that scenario and paper (the
      caller's paperviz.sim.setup.calibration_for).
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
        options = ImportOptions(vision=setup, skip_undecodable=True, joint_names=tuple(rename.items()),
                                calibrate=calibrate)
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
