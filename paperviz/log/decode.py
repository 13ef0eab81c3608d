"""The paperviz topics decoded: a LogMessage in, numpy arrays and plain values out.

One decoder per topic of `paperviz.log.schema.TOPICS` (`decode(message)` picks it by topic),
each returning a small frozen dataclass whose arrays state their shapes, so no caller
unpacks base64, bytes or nested JSON by hand; `state_at(reader, time_s)` decodes what
`LogReader.at()` finds. (`paperviz.log.series` gives a time range of one topic as JSON-ready
columns.) Both work on logs converted from ROS 2 bags (`paperviz convert`: joints, images,
maybe curvature without ground truth).

Every payload is checked before it is used: a missing field, a wrong type or shape, bad
base64, a wrong byte count, JSON past the limits of paperviz.log.limits, an image that does
not decode (or whose header declares more than MAX_IMAGE_PIXELS or MAX_IMAGE_BYTES) raises
MessageError (paperviz.log.payload), a LogError naming the topic and the message's
time, never another exception; images are checked by their headers first
(paperviz.log.images). Units as in docs/log-format.md: metres, radians, seconds; image
coordinates in pixels of the stored image (EdgeBend.markers_uv: vision pixels).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping

import cv2
import numpy as np

from paperviz.log.errors import LogError
from paperviz.log.images import image_problem
from paperviz.log.limits import JsonPastLimit, loads_bounded
from paperviz.log.payload import MessageError, _Fields, _Payload
from paperviz.log.reader import LogMessage, LogReader
from paperviz.log.schema import LOG_LEVELS, TOPICS

EDGES = ("alpha", "beta")
SHAPES = ("A", "B", "C", "D", "E")
IMAGE_FORMATS = ("jpeg", "png")
LEVEL_NAMES = {v: k for k, v in LOG_LEVELS.items()}


# --------------------------------------------------------------------------- the topics


def _j(x: float | None) -> float | None:
    """A float for JSON: NaN and ±inf become None."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None



@dataclass(frozen=True)
class SheetState:
    """/sheet/state. grid: (nx, ny) particles along x and y; positions: (N, 3) float32 in
    metres, N = nx·ny, particle (row y, column x) at index y·nx + x."""

    time_ns: int
    grid: tuple[int, int]
    positions: np.ndarray = field(repr=False)

    @property
    def time_s(self) -> float:
        return self.time_ns / 1e9

    @property
    def grid_positions(self) -> np.ndarray:
        """The positions as (ny, nx, 3) float32 (a view)."""
        nx, ny = self.grid
        return self.positions.reshape(ny, nx, 3)


@dataclass(frozen=True)
class CameraImage:
    """/camera/image. pixels: (H, W) grey or (H, W, 3) BGR uint8, decoded with OpenCV (a
    16-bit image is brought to 8 bits by its high byte, alpha dropped); format "jpeg" or
    "png"; data: the encoded bytes as stored (to serve without re-encoding); stamp_ns: the
    message's own timestamp (the sensor's clock in a converted bag), None without one."""

    time_ns: int
    format: str
    pixels: np.ndarray = field(repr=False)
    data: bytes = field(repr=False)
    frame_id: str = ""
    stamp_ns: int | None = None

    @property
    def time_s(self) -> float:
        return self.time_ns / 1e9

    @property
    def size_px(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return int(self.pixels.shape[1]), int(self.pixels.shape[0])


@dataclass(frozen=True)
class ImageAnnotations:
    """/camera/annotations, in stored-image pixels. centres: (M, 2) float64 (u, v) of the
    tracked dots; found: (M,) bool, whether the tracker found each in this frame (the
    recorder draws found dots green, lost ones red); diameters: (M,) float64; polylines:
    the point annotations (the fitted splines) as (K, 2) float64 arrays; texts: (u, v, text)."""

    time_ns: int
    centres: np.ndarray
    found: np.ndarray
    diameters: np.ndarray
    polylines: tuple[np.ndarray, ...]
    texts: tuple[tuple[float, float, str], ...] = ()

    @property
    def time_s(self) -> float:
        return self.time_ns / 1e9


@dataclass(frozen=True)
class Transform:
    """One frame in its parent: rotation (3, 3) float64 (columns: the frame's axes in the
    parent), quaternion (4,) float64 (x, y, z, w, unit), translation (3,) float64 in metres."""

    parent: str
    child: str
    rotation: np.ndarray
    quaternion: np.ndarray
    translation: np.ndarray

    def matrix(self) -> np.ndarray:
        """The (4, 4) homogeneous transform, parent ← child."""
        out = np.eye(4)
        out[:3, :3] = self.rotation
        out[:3, 3] = self.translation
        return out


@dataclass(frozen=True)
class FrameTransforms:
    """/tf: child frame name ("camera", "pad/first", …) → its Transform."""

    time_ns: int
    transforms: dict[str, Transform]

    @property
    def time_s(self) -> float:
        return self.time_ns / 1e9


@dataclass(frozen=True)
class JointStates:
    """/hand/joints. names (J,); position (rad, or m for prismatic joints), velocity and
    effort (N·m or N): (J,) float64 each, NaN where the message has no value (a bag's
    JointState may leave any of them out)."""

    time_ns: int
    names: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    stamp_ns: int | None = None

    @property
    def time_s(self) -> float:
        return self.time_ns / 1e9

    def of(self, name: str) -> tuple[float, float, float]:
        """(position, velocity, effort) of one joint; KeyError if it is not in the message."""
        i = self.names.index(name) if name in self.names else None
        if i is None:
            raise KeyError(name)
        return float(self.position[i]), float(self.velocity[i]), float(self.effort[i])


@dataclass(frozen=True)
class EdgeBend:
    """One tracked edge in one vision frame. found: (M,) bool per dot; markers_uv: (M, 2)
    float64 in vision pixels; bend (image bend, ≈ rad) and bend_3d (the calibrated 3D
    estimate, rad, what the trigger watches): NaN when not measured; curvature_px: (2,)
    1/px, NaN when not measured; sign −1, 0 (not measured) or 1; predicted: (M,) bool, the
    dots the predictive mode predicted (all False in logs without them)."""

    edge: str
    found: np.ndarray
    markers_uv: np.ndarray
    bend: float
    bend_3d: float
    curvature_px: np.ndarray
    sign: int
    predicted: np.ndarray | None = None

    @property
    def all_found(self) -> bool:
        return bool(len(self.found)) and bool(self.found.all())


@dataclass(frozen=True)
class EdgeCurvature:
    """/vision/curvature. edges: the tracked edges ("alpha", "beta") of this frame (empty in
    open loop); true_bend and true_curvature_per_m: the simulator's ground truth per edge
    (rad, 1/m), empty in a log without it (a converted bag)."""

    time_ns: int
    edges: dict[str, EdgeBend]
    true_bend: dict[str, float]
    true_curvature_per_m: dict[str, float]

    @property
    def time_s(self) -> float:
        return self.time_ns / 1e9

    def bend_3d(self, edge: str) -> float:
        """The measured 3D bend of an edge (rad), NaN when it was not measured."""
        e = self.edges.get(edge)
        return e.bend_3d if e is not None else math.nan


@dataclass(frozen=True)
class PhaseShape:
    """/trial/phase: the program's phase, the shape vision saw (A–E, None without vision),
    whether it is held (the dots out of sight), and the simulator's true shape (or None)."""

    time_ns: int
    phase: str
    shape: str | None
    true_shape: str | None
    shape_is_held: bool = False

    @property
    def time_s(self) -> float:
        return self.time_ns / 1e9


@dataclass(frozen=True)
class Trigger:
    """/trial/trigger: the phase that ended, the edge it watched (or None), why it ended
    ("trigger", "open-loop", "timeout"), and when (s); name: the switch's name in the seed's
    procedure ("t", "t1", "t2"; None in logs written before names were recorded)."""

    time_ns: int
    phase: str
    edge: str | None
    reason: str
    trigger_time_s: float
    name: str | None = None

    @property
    def time_s(self) -> float:
        return self.time_ns / 1e9


@dataclass(frozen=True)
class Outcome:
    """/trial/outcome (and the paperviz.outcome metadata record): the trial's result."""

    time_ns: int
    success: bool
    failure: str | None
    shape_sequence: tuple[str, ...]
    trigger_times: dict[str, float]
    crease: bool
    slip: bool
    sim_s: float | None = None
    frames: int | None = None

    @property
    def time_s(self) -> float:
        return self.time_ns / 1e9

    def to_dict(self) -> dict:
        return {"success": self.success, "failure": self.failure, "shape_sequence": list(self.shape_sequence),
                "trigger_times": {k: _j(v) for k, v in self.trigger_times.items()}, "crease": self.crease,
                "slip": self.slip, "sim_s": _j(self.sim_s), "frames": self.frames}


@dataclass(frozen=True)
class LogEntry:
    """/events (foxglove.Log): level 0–5 (level_name "info", "warning", "error", …), the
    event's name ("program", "trigger", "shape", "crease", "slip", "outcome") and its text;
    fold: a crease's fold (None for other events, and in logs written before issue 18)."""

    time_ns: int
    level: int
    name: str
    message: str
    stamp_ns: int | None = None
    fold: int | None = None

    @property
    def time_s(self) -> float:
        return self.time_ns / 1e9

    @property
    def level_name(self) -> str:
        return LEVEL_NAMES.get(self.level, "unknown")


# --------------------------------------------------------------------------- decoders


def sheet_state(message: LogMessage) -> SheetState:
    """/sheet/state → SheetState (positions (nx·ny, 3) float32, m)."""
    p = _Payload(message)
    d = p.data
    grid = p.list(p.get(d, "grid", "the message"), "grid", 2)
    nx, ny = (p.integer(g, "grid[]", 1, 1 << 20) for g in grid)
    encoding = p.get(d, "encoding", "the message", "float32-le-base64")
    if encoding != "float32-le-base64":
        raise p.fail(f"encoding is {encoding!r}, not 'float32-le-base64'")
    raw = p.b64(p.get(d, "positions", "the message"), "positions")
    want = nx * ny * 3 * 4
    if len(raw) != want:
        raise p.fail(f"positions hold {len(raw)} bytes, not the {want} of {nx}×{ny} particles × 3 float32")
    q = np.frombuffer(raw, dtype="<f4").astype(np.float32).reshape(nx * ny, 3)
    return SheetState(message.time_ns, (nx, ny), q)


def camera_image(message: LogMessage) -> CameraImage:
    """/camera/image → CameraImage (pixels (H, W) or (H, W, 3) uint8). Refuses data that is
    not the jpeg or png its format says, that declares more than MAX_IMAGE_PIXELS, or that
    OpenCV cannot decode."""
    p = _Payload(message)
    d = p.data
    fmt = p.string(p.get(d, "format", "the message"), "format", choices=IMAGE_FORMATS)
    data = p.b64(p.get(d, "data", "the message"), "data")
    frame_id = p.string(p.get(d, "frame_id", "the message", ""), "frame_id")
    stamp = p.stamp_ns(d)
    pixels = _decode_pixels(p, data, fmt)
    return CameraImage(message.time_ns, fmt, pixels, data, frame_id, stamp)


def _decode_pixels(p: _Payload, data: bytes, fmt: str) -> np.ndarray:
    problem = image_problem(data, fmt)
    if problem is not None:
        raise p.fail(problem)
    try:
        pixels = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    except cv2.error as e:
        raise p.fail(f"its {fmt} data does not decode ({' '.join(str(e).split())[:120]})") from None
    if pixels is None or pixels.size == 0:
        raise p.fail(f"its {len(data)} bytes of {fmt} data do not decode to an image")
    if pixels.dtype == np.uint16:
        pixels = (pixels >> 8).astype(np.uint8)
    elif pixels.dtype != np.uint8:
        raise p.fail(f"its {fmt} data decodes to {pixels.dtype} pixels, not 8- or 16-bit")
    if pixels.ndim == 3:
        if pixels.shape[2] == 1:
            pixels = pixels[:, :, 0]
        elif pixels.shape[2] == 4:
            pixels = cv2.cvtColor(pixels, cv2.COLOR_BGRA2BGR)
    return np.ascontiguousarray(pixels)


def image_annotations(message: LogMessage) -> ImageAnnotations:
    """/camera/annotations → ImageAnnotations (centres (M, 2), found (M,), polylines)."""
    p = _Payload(message)
    d = p.data
    circles = p.list(p.get(d, "circles", "the message", []), "circles")
    centres = np.zeros((len(circles), 2))
    found = np.zeros(len(circles), dtype=bool)
    diameters = np.zeros(len(circles))
    for i, c in enumerate(circles):
        where = f"circles[{i}]"
        c = p.obj(c, where)
        centres[i] = p.point(p.get(c, "position", where), f"{where}.position", "xy")
        r, g = p.point(p.get(c, "outline_color", where), f"{where}.outline_color", "rg")
        found[i] = g > r
        diameters[i] = p.number(p.get(c, "diameter", where, math.nan), f"{where}.diameter", nullable=True)
    lines = []
    for i, a in enumerate(p.list(p.get(d, "points", "the message", []), "points")):
        where = f"points[{i}]"
        pts = p.list(p.get(p.obj(a, where), "points", where), f"{where}.points")
        lines.append(np.array([p.point(q, f"{where}.points[{j}]", "xy") for j, q in enumerate(pts)],
                              dtype=np.float64).reshape(len(pts), 2))
    texts = []
    for i, t in enumerate(p.list(p.get(d, "texts", "the message", []), "texts")):
        where = f"texts[{i}]"
        t = p.obj(t, where)
        u, v = p.point(p.get(t, "position", where), f"{where}.position", "xy")
        texts.append((u, v, p.string(p.get(t, "text", where), f"{where}.text")))
    return ImageAnnotations(message.time_ns, centres, found, diameters, tuple(lines), tuple(texts))


def _rotation(q: np.ndarray) -> np.ndarray:
    """The rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def frame_transforms(message: LogMessage) -> FrameTransforms:
    """/tf → FrameTransforms (child frame → rotation (3, 3), quaternion, translation (3,))."""
    p = _Payload(message)
    out: dict[str, Transform] = {}
    for i, t in enumerate(p.list(p.get(p.data, "transforms", "the message"), "transforms")):
        where = f"transforms[{i}]"
        t = p.obj(t, where)
        parent = p.string(p.get(t, "parent_frame_id", where), f"{where}.parent_frame_id")
        child = p.string(p.get(t, "child_frame_id", where), f"{where}.child_frame_id")
        translation = np.array(p.point(p.get(t, "translation", where), f"{where}.translation", "xyz"))
        q = np.array(p.point(p.get(t, "rotation", where), f"{where}.rotation", "xyzw"))
        scale = float(np.abs(q).max())  # scaled first, so a huge quaternion does not overflow its norm
        if not (math.isfinite(scale) and scale > 1e-9 and np.all(np.isfinite(translation))):
            raise p.fail(f"{where} ({child!r}) is not a rotation and a translation "
                         f"(quaternion {q.tolist()}, translation {translation.tolist()})")
        q = q / scale
        q = q / np.linalg.norm(q)
        out[child] = Transform(parent, child, _rotation(q), q, translation)
    return FrameTransforms(message.time_ns, out)


def joint_states(message: LogMessage) -> JointStates:
    """/hand/joints → JointStates (names; position, velocity, effort (J,), NaN where absent)."""
    p = _Payload(message)
    joints = p.list(p.get(p.data, "joints", "the message"), "joints")
    names = []
    values = np.full((3, len(joints)), np.nan)
    for i, j in enumerate(joints):
        where = f"joints[{i}]"
        j = p.obj(j, where)
        names.append(p.string(p.get(j, "name", where), f"{where}.name"))
        for k, key in enumerate(("position", "velocity", "effort")):
            values[k, i] = p.number(j.get(key), f"{where}.{key}", nullable=True)
    return JointStates(message.time_ns, tuple(names), values[0], values[1], values[2], p.stamp_ns(p.data))


def _per_edge(p: _Payload, d: dict, key: str) -> dict[str, float]:
    if key not in d or d[key] is None:
        return {}
    v = p.obj(d[key], key)
    return {e: p.number(v[e], f"{key}.{e}", nullable=True) for e in EDGES if e in v}


def edge_curvature(message: LogMessage) -> EdgeCurvature:
    """/vision/curvature → EdgeCurvature (per tracked edge: found flags, bend_3d NaN when not
    measured; the true bends when the log has them)."""
    p = _Payload(message)
    d = p.data
    edges: dict[str, EdgeBend] = {}
    for i, e in enumerate(p.list(p.get(d, "edges", "the message"), "edges")):
        where = f"edges[{i}]"
        e = p.obj(e, where)
        name = p.string(p.get(e, "edge", where), f"{where}.edge", choices=EDGES)
        if name in edges:
            raise p.fail(f"edge {name!r} is listed twice")
        found = [p.boolean(f, f"{where}.markers_found[]") for f in
                 p.list(p.get(e, "markers_found", where), f"{where}.markers_found")]
        uv_list = p.list(p.get(e, "markers_uv", where, None) or [], f"{where}.markers_uv")
        if uv_list and len(uv_list) != len(found):
            raise p.fail(f"{where} has {len(uv_list)} marker positions for {len(found)} markers")
        uv = np.array([[p.number(x, f"{where}.markers_uv[]") for x in p.list(u, f"{where}.markers_uv[]", 2)]
                       for u in uv_list], dtype=np.float64).reshape(len(uv_list), 2)
        curv = e.get("curvature_px")
        curvature = np.full(2, np.nan) if curv is None else np.array(
            [p.number(x, f"{where}.curvature_px[]", nullable=True) for x in p.list(curv, f"{where}.curvature_px", 2)])
        bend = p.number(e.get("bend"), f"{where}.bend", nullable=True)
        bend_3d = p.number(e.get("bend_3d"), f"{where}.bend_3d", nullable=True)
        sign = p.integer(e.get("sign", 0 if math.isnan(bend) else int(math.copysign(1, bend))), f"{where}.sign", -1, 1)
        guessed = e.get("markers_predicted")
        predicted = np.zeros(len(found), dtype=bool) if guessed is None else np.array(
            [p.boolean(f, f"{where}.markers_predicted[]") for f in p.list(guessed, f"{where}.markers_predicted")],
            dtype=bool)
        if len(predicted) != len(found):
            raise p.fail(f"{where} has {len(predicted)} predicted flags for {len(found)} markers")
        edges[name] = EdgeBend(name, np.array(found, dtype=bool), uv, bend, bend_3d, curvature, sign, predicted)
    return EdgeCurvature(message.time_ns, edges, _per_edge(p, d, "true_bend"), _per_edge(p, d, "true_curvature_per_m"))


def phase_shape(message: LogMessage) -> PhaseShape:
    """/trial/phase → PhaseShape."""
    p = _Payload(message)
    d = p.data
    return PhaseShape(message.time_ns, p.string(p.get(d, "phase", "the message"), "phase"),
                      p.string(d.get("shape"), "shape", nullable=True, choices=SHAPES),
                      p.string(d.get("true_shape"), "true_shape", nullable=True, choices=SHAPES),
                      p.boolean(d.get("shape_is_held", False), "shape_is_held"))


def trigger(message: LogMessage) -> Trigger:
    """/trial/trigger → Trigger."""
    p = _Payload(message)
    d = p.data
    return Trigger(message.time_ns, p.string(p.get(d, "phase", "the message"), "phase"),
                   p.string(d.get("edge"), "edge", nullable=True, choices=EDGES),
                   p.string(p.get(d, "reason", "the message"), "reason"),
                   p.number(d.get("time_s", message.time_ns / 1e9), "time_s"),
                   p.string(d.get("name"), "name", nullable=True))


def outcome_from(p: "_Payload | _Fields", d: dict, time_ns: int) -> Outcome:
    """An Outcome from the outcome message's fields (d), checked through p."""
    failure = p.string(p.get(d, "failure", "the outcome"), "failure", nullable=True)
    shapes = tuple(p.string(s, "shape_sequence[]", choices=SHAPES)
                   for s in p.list(p.get(d, "shape_sequence", "the outcome"), "shape_sequence"))
    times = p.obj(d.get("trigger_times", {}), "trigger_times")
    frames = d.get("frames")
    return Outcome(time_ns, p.boolean(p.get(d, "success", "the outcome"), "success"), failure, shapes,
                   {str(k): p.number(v, f"trigger_times.{k}") for k, v in times.items()},
                   p.boolean(d.get("crease", False), "crease"), p.boolean(d.get("slip", False), "slip"),
                   None if d.get("sim_s") is None else p.number(d["sim_s"], "sim_s"),
                   None if frames is None else p.integer(frames, "frames", 0))


def outcome(message: LogMessage) -> Outcome:
    """/trial/outcome → Outcome."""
    p = _Payload(message)
    return outcome_from(p, p.data, message.time_ns)


def log_entry(message: LogMessage) -> LogEntry:
    """/events → LogEntry (level, name, message)."""
    p = _Payload(message)
    d = p.data
    fold = p.integer(d["fold"], "fold", 0) if d.get("fold") is not None else None
    return LogEntry(message.time_ns, p.integer(p.get(d, "level", "the message"), "level", 0, 5),
                    p.string(d.get("name", ""), "name"), p.string(p.get(d, "message", "the message"), "message"),
                    p.stamp_ns(d), fold)


DECODERS: dict[str, Callable[[LogMessage], Any]] = {
    "/sheet/state": sheet_state,
    "/camera/image": camera_image,
    "/camera/annotations": image_annotations,
    "/tf": frame_transforms,
    "/hand/joints": joint_states,
    "/vision/curvature": edge_curvature,
    "/trial/phase": phase_shape,
    "/trial/trigger": trigger,
    "/trial/outcome": outcome,
    "/events": log_entry,
}
assert set(DECODERS) == set(TOPICS), "a topic of the format without a decoder"


def decode(message: LogMessage):
    """The message decoded by its topic's decoder (DECODERS); LogError for a topic that is
    not one of the format's, MessageError for a bad payload."""
    decoder = DECODERS.get(message.topic)
    if decoder is None:
        raise LogError(message.path or message.topic, f"topic {message.topic!r} is not one of the paperviz topics",
                       "decode its message.data yourself")
    return decoder(message)


def check_message(message: LogMessage) -> None:
    """MessageError when a JSON message passes a limit of paperviz.log.limits (its size,
    values or nesting) or, on /camera/image, declares an image past MAX_IMAGE_PIXELS or
    MAX_IMAGE_BYTES; read from its header, no pixel is decoded. What an upload's every
    message must pass; other encodings (a bag's CDR) are checked when converted."""
    if message.encoding != "json":
        return
    if message.topic != "/camera/image":
        try:
            loads_bounded(message.raw)
        except JsonPastLimit as e:
            raise MessageError(message, str(e)) from None
        except ValueError:  # only a limit is refused here: what a foreign log's JSON holds is its own affair
            pass
        return
    p = _Payload(message)
    fmt = p.string(p.get(p.data, "format", "the message"), "format", choices=IMAGE_FORMATS)
    problem = image_problem(p.b64(p.get(p.data, "data", "the message"), "data"), fmt)
    if problem is not None:
        raise p.fail(problem)


def state_at(reader: LogReader, time_s: float, topics: Iterable[str] | None = None) -> dict[str, Any]:
    """The latest message at or before time_s on each paperviz topic (or those given),
    decoded: topic → SheetState, CameraImage, … (topics without one are left out)."""
    wanted = [t for t in (topics if topics is not None else DECODERS) if t in DECODERS]
    return {topic: decode(m) for topic, m in reader.at(time_s, wanted).items()}


def outcome_from_metadata(values: Mapping[str, str], what: str = "the paperviz.outcome record") -> Outcome:
    """The Outcome stored in a paperviz.outcome metadata record (each value the JSON of the
    outcome message's field of that name). LogError (naming `what`) when it is not one."""
    fields = _Fields(what)
    d = {}
    for k, v in values.items():
        try:
            d[k] = loads_bounded(v)
        except (ValueError, TypeError, RecursionError):
            raise fields.fail(f"its value {k!r} is not JSON") from None
    return outcome_from(fields, d, 0)
