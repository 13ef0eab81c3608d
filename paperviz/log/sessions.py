"""What a recording is, in a line: cheap enough to list hundreds of files.

`summarize(path)` reads a log's footer, summary section, header and metadata records (the
trial record and, in logs written since it existed, the `paperviz.outcome` record) — no
chunk of messages. A log without the outcome record (written before it) has its
`/trial/outcome` message read instead, one chunk. A file without a usable summary (a
`.partial`, a truncated or damaged file) is scanned as LogReader does, and the summary says
`recovered` and why in `note`; a file that cannot be read at all raises LogError.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

from paperviz.log.decode import Outcome, outcome, outcome_from_metadata
from paperviz.log.errors import LogError
from paperviz.log.limits import loads_bounded
from paperviz.log.reader import LogReader, LogSummary
from paperviz.log.writer import OUTCOME_METADATA_NAME

OUTCOME_TOPIC = "/trial/outcome"
TRUE_WORDS = ("true", "1", "yes")
LABEL_RECORDS = ("paperviz.synthetic", "paperviz.setup")  # a bag's own description (tools/make_robot_bag.py)
# What a listing calls a topic, in the order the label names them.
TOPIC_WORDS = {"/camera/image": "images", "/hand/joints": "joints", "/vision/curvature": "curvature",
               "/sheet/state": "sheet", "/tf": "poses", "/events": "events"}


@dataclass(frozen=True)
class SessionSummary:
    """One recording, as a listing shows it.

    operation: the scenario ("two-handed", "one-handed"; for a converted bag the one its
    vision was calibrated for), paper, trigger ("vision", "open-loop", …), seed, program:
    None when the log does not say. success / failure / shape_sequence: the outcome (None,
    None, () when the log has none, e.g. a robot's recording); outcome_from: where it was
    read ("metadata", "message" or None). source: "simulator" or "hardware" (None for an
    MCAP file that is not a paperviz log); synthetic: a hardware-format file made from a
    simulation (its metadata says `synthetic`). duration_s, start_s, end_s: of its messages
    (s of log time); topics: name → message count; indexed / recovered / note as in
    LogSummary. label: one line for people.
    """

    path: str
    name: str
    source: str | None
    synthetic: bool
    operation: str | None
    paper: str | None
    trigger: str | None
    seed: int | None
    program: str | None
    success: bool | None
    failure: str | None
    shape_sequence: tuple[str, ...]
    outcome_from: str | None
    duration_s: float
    start_s: float
    end_s: float
    messages: int
    topics: dict[str, int] = field(default_factory=dict)
    profile: str = ""
    size_bytes: int = 0
    indexed: bool = True
    recovered: bool = False
    note: str | None = None
    label: str = ""

    def has(self, topic: str) -> bool:
        """Whether the recording has any message on this topic."""
        return self.topics.get(topic, 0) > 0

    def to_dict(self) -> dict:
        return {"path": self.path, "name": self.name, "label": self.label, "source": self.source,
                "synthetic": self.synthetic, "operation": self.operation, "paper": self.paper,
                "trigger": self.trigger, "seed": self.seed, "program": self.program,
                "outcome": {"success": self.success, "failure": self.failure,
                            "shape_sequence": list(self.shape_sequence)},
                "outcome_from": self.outcome_from, "duration_s": round(self.duration_s, 6),
                "start_s": round(self.start_s, 9), "end_s": round(self.end_s, 9), "messages": self.messages,
                "topics": dict(self.topics), "profile": self.profile, "size_bytes": self.size_bytes,
                "indexed": self.indexed, "recovered": self.recovered, "note": self.note}


def summarize(path: str | Path, reader: LogReader | None = None) -> SessionSummary:
    """The recording at path, summarised (see the module docstring). reader: one already
    open on that file, to reuse its summary and cache. LogError when the file cannot be
    read at all."""
    reader = reader if reader is not None else LogReader(path)
    s = reader.summary()
    meta = s.metadata
    problems: list[str] = []
    result, outcome_from = _outcome(reader, s, problems)
    label = _bag_label(meta)  # what a bag made from a simulation says about itself
    # Where each fact may be: the trial record, its config, a converted bag's calibration,
    # the bag's label and the config of the trial it was made from.
    sources = [meta, _json(meta.get("config"), dict) or {}, _json(meta.get("vision"), dict) or {}, label,
               _json(label.get("from"), dict) or {}]

    def text(key: str) -> str | None:
        value = next((d[key] for d in sources if key in d), None)
        return value if isinstance(value, str) and value else None

    seed = next((v for v in (_integer(d.get("seed")) for d in sources) if v is not None), None)
    source = text("source") or ("hardware" if s.profile == "ros2" else None)
    summary = SessionSummary(
        path=str(reader.path), name=_stem(reader.path), source=source, synthetic=_synthetic(meta),
        operation=text("scenario"), paper=text("paper"), trigger=text("trigger"), seed=seed,
        program=text("program"),
        success=result.success if result else None, failure=result.failure if result else None,
        shape_sequence=result.shape_sequence if result else (), outcome_from=outcome_from,
        duration_s=s.duration_s, start_s=s.start_ns / 1e9, end_s=s.end_ns / 1e9, messages=s.messages,
        topics={t.name: t.messages for t in s.topics}, profile=s.profile, size_bytes=reader.size,
        indexed=s.indexed, recovered=s.recovered or bool(problems),
        note="; ".join(([s.note] if s.note else []) + problems) or None)
    return _labelled(summary)


def _outcome(reader: LogReader, s: LogSummary, notes: list[str]) -> tuple[Outcome | None, str | None]:
    """The outcome from the metadata record, else from the outcome message; problems → notes."""
    prefix = OUTCOME_METADATA_NAME + "."
    record = {k[len(prefix):]: v for k, v in s.metadata.items() if k.startswith(prefix)}
    if record:
        try:
            return outcome_from_metadata(record, f"{reader.path}: its {OUTCOME_METADATA_NAME} record"), "metadata"
        except LogError as e:
            notes.append(str(e))
    topic = s.topic(OUTCOME_TOPIC)
    if topic is None or not topic.messages:
        return None, None
    try:
        message = next(iter(reader.messages(OUTCOME_TOPIC)), None)
        return (outcome(message), "message") if message is not None else (None, None)
    except LogError as e:
        notes.append(f"its outcome could not be read: {e}")
        return None, None


def _json(value: str | None, kind: type):
    if not isinstance(value, str):
        return None
    try:
        parsed = loads_bounded(value)
    except (ValueError, RecursionError):
        return None
    return parsed if isinstance(parsed, kind) and not (kind is int and isinstance(parsed, bool)) else None


def _integer(value) -> int | None:
    if isinstance(value, str):
        value = _json(value, int)
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def _bag_label(meta: dict[str, str]) -> dict:
    """A converted log's `bag_label` (JSON), or a raw bag's own paperviz.synthetic /
    paperviz.setup record; {} without one."""
    label = _json(meta.get("bag_label"), dict)
    if label is not None:
        return label
    for name in LABEL_RECORDS:
        prefix = name + "."
        found = {k[len(prefix):]: v for k, v in meta.items() if k.startswith(prefix)}
        if found:
            return found
    return {}


def _synthetic(meta: dict[str, str]) -> bool:
    """`synthetic` in the trial record (or in another record) says true."""
    for key, value in meta.items():
        if key == "synthetic" or key.endswith(".synthetic"):
            if isinstance(value, str) and value.strip().strip('"').lower() in TRUE_WORDS:
                return True
    return False


def _stem(path: Path) -> str:
    name = path.name
    for suffix in (".partial", ".mcap"):
        name = name[: -len(suffix)] if name.endswith(suffix) else name
    return name


def _labelled(s: SessionSummary) -> SessionSummary:
    parts = []
    what = " ".join(x for x in (s.operation, s.paper) if x)
    if s.source == "hardware":
        raw = s.profile == "ros2"  # a robot's bag itself, not yet converted for replay
        kind = ("synthetic " if s.synthetic else "") + ("robot bag" if raw else "robot log")
        details = "; ".join(x for x in ("ROS 2" if raw else "", what) if x)
        parts.append(kind + (f" ({details})" if details else ""))
    elif s.source == "simulator":
        parts.append(" ".join(x for x in (what or "trial", s.trigger) if x))
    else:
        parts.append(f"MCAP file ({s.profile} profile)" if s.profile else "MCAP file")
    if s.success is not None:
        shapes = "→".join(s.shape_sequence)
        result = "success" if s.success else f"failure: {s.failure or 'unknown'}"
        parts.append(result + (f", {shapes}" if shapes else ""))
    parts.append(f"{s.duration_s:.2f} s")
    if s.source == "hardware":
        have = [word for topic, word in TOPIC_WORDS.items() if s.has(topic)]
        if have:
            parts.append(", ".join(have))
    if s.recovered:
        parts.append("damaged or unfinished: partly recovered")
    label = " · ".join(parts)
    return replace(s, label=label)
