"""The paperviz log format: its topics, their JSON schemas and the metadata record.

One trial is one MCAP file; every message is JSON (`message_encoding` "json") with a
`jsonschema` schema. Where Foxglove has a well-known message type the topic uses it (the
schema here is written for the fields paperviz writes, under Foxglove's schema name, so
Foxglove and Lichtblick recognise the topic; tests validate the messages against
Foxglove's own schemas). The rest are paperviz's own. Units: metres, radians, seconds,
pixels of the stored camera image. docs/log-format.md is the reference for people.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

FORMAT_VERSION = "1"
PROFILE = ""  # no ROS profile: plain MCAP with JSON messages
METADATA_NAME = "paperviz.trial"

# --------------------------------------------------------------------------- building blocks

NUMBER = {"type": "number"}
STRING = {"type": "string"}
INTEGER = {"type": "integer"}
BOOLEAN = {"type": "boolean"}


def _object(properties: dict, required: list[str] | None = None, **extra) -> dict:
    return {"type": "object", "properties": properties, "required": list(properties) if required is None else required, **extra}


def _array(items: dict, **extra) -> dict:
    return {"type": "array", "items": items, **extra}


def _nullable(schema: dict) -> dict:
    return {"anyOf": [schema, {"type": "null"}]}


TIME = _object({"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
               title="time")
COLOR = _object({"r": NUMBER, "g": NUMBER, "b": NUMBER, "a": NUMBER}, title="foxglove.Color")
POINT2 = _object({"x": NUMBER, "y": NUMBER}, title="foxglove.Point2")
VECTOR3 = _object({"x": NUMBER, "y": NUMBER, "z": NUMBER}, title="foxglove.Vector3")
QUATERNION = _object({"x": NUMBER, "y": NUMBER, "z": NUMBER, "w": NUMBER}, title="foxglove.Quaternion")
KEY_VALUE = _object({"key": STRING, "value": STRING})
SHAPE = {"type": "string", "enum": ["A", "B", "C", "D", "E"]}
EDGE = {"type": "string", "enum": ["alpha", "beta"]}

# --------------------------------------------------------------------------- well-known

COMPRESSED_IMAGE = _object(
    {
        "timestamp": TIME,
        "frame_id": STRING,
        "data": {"type": "string", "contentEncoding": "base64"},
        "format": {"type": "string", "enum": ["jpeg", "png"]},
    },
    title="foxglove.CompressedImage",
)

CIRCLE = _object(
    {"timestamp": TIME, "position": POINT2, "diameter": NUMBER, "thickness": NUMBER,
     "fill_color": COLOR, "outline_color": COLOR},
    title="foxglove.CircleAnnotation",
)
POINTS = _object(
    {"timestamp": TIME, "type": {"type": "integer", "enum": [0, 1, 2, 3]}, "points": _array(POINT2),
     "outline_color": COLOR, "outline_colors": _array(COLOR), "fill_color": COLOR, "thickness": NUMBER},
    title="foxglove.PointsAnnotation",
)
TEXT = _object(
    {"timestamp": TIME, "position": POINT2, "text": STRING, "font_size": NUMBER, "text_color": COLOR,
     "background_color": COLOR},
    title="foxglove.TextAnnotation",
)
IMAGE_ANNOTATIONS = _object(
    {"circles": _array(CIRCLE), "points": _array(POINTS), "texts": _array(TEXT)},
    title="foxglove.ImageAnnotations",
)

FRAME_TRANSFORM = _object(
    {"timestamp": TIME, "parent_frame_id": STRING, "child_frame_id": STRING, "translation": VECTOR3,
     "rotation": QUATERNION},
    title="foxglove.FrameTransform",
)
FRAME_TRANSFORMS = _object({"transforms": _array(FRAME_TRANSFORM)}, title="foxglove.FrameTransforms")

JOINT_STATES = _object(
    {
        "timestamp": TIME,
        "joints": _array(_object({"name": STRING, "position": NUMBER, "velocity": NUMBER, "effort": NUMBER},
                                 required=["name"], title="foxglove.JointState")),
    },
    title="foxglove.JointStates",
)

LOG_LEVELS = {"unknown": 0, "debug": 1, "info": 2, "warning": 3, "error": 4, "fatal": 5}
LOG = _object(
    {"timestamp": TIME, "level": {"type": "integer", "enum": list(LOG_LEVELS.values())}, "message": STRING,
     "name": STRING, "file": STRING, "line": {"type": "integer", "minimum": 0},
     "fold": {"type": "integer", "minimum": 0,
              "description": "a crease's fold (index into the sheet model's folds); crease events only"}},
    required=["timestamp", "level", "message", "name", "file", "line"],  # fold: crease events only, since issue 18
    title="foxglove.Log",
)

# --------------------------------------------------------------------------- paperviz's own

SHEET_STATE = _object(
    {
        "grid": _array(INTEGER, minItems=2, maxItems=2, description="(nx, ny) particles along x and y"),
        "encoding": {"type": "string", "enum": ["float32-le-base64"]},
        "positions": {"type": "string", "contentEncoding": "base64",
                      "description": "nx·ny·3 little-endian float32 particle positions (m), row-major (y, x), xyz"},
    },
    title="paperviz.SheetState",
)

_EDGE_BEND = {
    "edge": EDGE,
    "markers_found": _array(BOOLEAN, description="which of the 4 dots the tracker found"),
    "markers_uv": _array(_array(NUMBER, minItems=2, maxItems=2),
                         description="dot centres, px of the vision frame (a predicted dot: where it was predicted)"),
    "bend": _nullable(NUMBER),
    "bend_3d": _nullable(NUMBER),
    "curvature_px": _nullable(_array(NUMBER, minItems=2, maxItems=2)),
    "sign": {"type": "integer", "enum": [-1, 0, 1]},
}
EDGE_CURVATURE = _object(
    {
        "edges": _array(_object({
            **_EDGE_BEND,
            "markers_predicted": _array(BOOLEAN, description="which dots' positions the predictive mode took from "
                                        "the sheet model (hidden dots); absent when none was predicted"),
        }, required=list(_EDGE_BEND))),
        "true_bend": _object({"alpha": NUMBER, "beta": NUMBER}, description="ground-truth bends (rad); simulator only"),
        "true_curvature_per_m": _object({"alpha": NUMBER, "beta": NUMBER}, description="ground-truth mean curvature (1/m)"),
    },
    required=["edges"],
    title="paperviz.EdgeCurvature",
)

PHASE_SHAPE = _object(
    {"phase": STRING, "shape": _nullable(SHAPE), "shape_is_held": BOOLEAN, "true_shape": _nullable(SHAPE)},
    required=["phase", "shape"],
    title="paperviz.PhaseShape",
)

TRIGGER = _object(
    {"phase": STRING, "edge": _nullable(EDGE), "reason": STRING, "name": _nullable(STRING), "time_s": NUMBER},
    required=["phase", "edge", "reason", "time_s"],  # name: logs before the seed's names have none
    title="paperviz.Trigger",
)

OUTCOME = _object(
    {
        "success": BOOLEAN,
        "failure": _nullable(STRING),
        "shape_sequence": _array(SHAPE),
        "trigger_times": {"type": "object", "additionalProperties": NUMBER},
        "crease": BOOLEAN,
        "slip": BOOLEAN,
    },
    required=["success", "failure", "shape_sequence", "trigger_times", "crease", "slip"],
    title="paperviz.Outcome",
)


@dataclass(frozen=True)
class Topic:
    name: str
    schema_name: str
    schema: dict
    description: str

    @property
    def schema_bytes(self) -> bytes:
        return json.dumps(self.schema, separators=(",", ":")).encode()

    @property
    def well_known(self) -> bool:
        return self.schema_name.startswith("foxglove.")


def _topics(*topics: Topic) -> dict[str, Topic]:
    return {t.name: t for t in topics}


TOPICS: dict[str, Topic] = _topics(
    Topic("/camera/image", "foxglove.CompressedImage", COMPRESSED_IMAGE, "camera frames (jpeg or png)"),
    Topic("/camera/annotations", "foxglove.ImageAnnotations", IMAGE_ANNOTATIONS,
          "tracked dots (circles) and the fitted spline (line strip), in stored-image pixels"),
    Topic("/tf", "foxglove.FrameTransforms", FRAME_TRANSFORMS, "camera and finger-pad poses in the world"),
    Topic("/hand/joints", "foxglove.JointStates", JOINT_STATES, "every joint's position, velocity and effort"),
    Topic("/events", "foxglove.Log", LOG, "phase switches, triggers, shape changes, creases, slips"),
    Topic("/sheet/state", "paperviz.SheetState", SHEET_STATE, "particle positions, compact"),
    Topic("/vision/curvature", "paperviz.EdgeCurvature", EDGE_CURVATURE, "edge curvatures and bend signs"),
    Topic("/trial/phase", "paperviz.PhaseShape", PHASE_SHAPE, "the program's phase and the shape seen"),
    Topic("/trial/trigger", "paperviz.Trigger", TRIGGER, "a phase switch fired by a trigger"),
    Topic("/trial/outcome", "paperviz.Outcome", OUTCOME, "the trial's result, once at the end"),
)


def time_of(ns: int) -> dict:
    """A Foxglove time {sec, nsec} for integer nanoseconds from trial start."""
    return {"sec": int(ns) // 1_000_000_000, "nsec": int(ns) % 1_000_000_000}


def seconds_to_ns(seconds: float) -> int:
    return int(round(seconds * 1e9))
