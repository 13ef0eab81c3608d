"""A time range of one paperviz topic as JSON-ready columns (lists, NaN as None): `series`.

The layout per topic is in docs/log-format.md ("Series"); the messages are decoded by
paperviz.log.decode, images only checked (their pixels are not decoded).
"""

from __future__ import annotations

from typing import Iterable

import numpy as np

from paperviz.errors import InvalidParameter
from paperviz.log.decode import (DECODERS, EDGES, IMAGE_FORMATS, EdgeCurvature, FrameTransforms, ImageAnnotations,
                                 JointStates, PhaseShape, SheetState, _j)
from paperviz.log.errors import LogError
from paperviz.log.payload import _Payload
from paperviz.log.reader import LogMessage, LogReader



def _js(values: Iterable[float]) -> list[float | None]:
    return [_j(v) for v in values]


def _empty_edge() -> dict:
    return {"bend_3d": [], "bend": [], "sign": [], "found": [], "markers_found": [], "predicted": []}


def _series_curvature(items: list[EdgeCurvature]) -> dict:
    out: dict = {"time_s": [m.time_s for m in items], "edges": []}
    for e in EDGES:
        col = _empty_edge()
        for m in items:
            b = m.edges.get(e)
            col["bend_3d"].append(_j(b.bend_3d) if b else None)
            col["bend"].append(_j(b.bend) if b else None)
            col["sign"].append(b.sign if b else None)
            col["found"].append(b.all_found if b else None)
            col["markers_found"].append([bool(f) for f in b.found] if b else None)
            col["predicted"].append(bool(b.predicted.any()) if b and b.predicted is not None else None)
        out[e] = col
        if any(e in m.edges for m in items):
            out["edges"].append(e)
    out["true_bend"] = {e: [_j(m.true_bend.get(e)) for m in items] for e in EDGES}
    out["true_curvature_per_m"] = {e: [_j(m.true_curvature_per_m.get(e)) for m in items] for e in EDGES}
    return out


def _series_joints(items: list[JointStates]) -> dict:
    names: list[str] = []
    for m in items:
        for n in m.names:
            if n not in names:
                names.append(n)
    column = {n: i for i, n in enumerate(names)}
    out: dict = {"time_s": [m.time_s for m in items], "names": names}
    for key in ("position", "velocity", "effort"):
        rows = []
        for m in items:
            row: list[float | None] = [None] * len(names)
            for n, v in zip(m.names, getattr(m, key)):
                row[column[n]] = _j(v)
            rows.append(row)
        out[key] = rows
    return out


def _series_phase(items: list[PhaseShape]) -> dict:
    return {"time_s": [m.time_s for m in items], "phase": [m.phase for m in items],
            "shape": [m.shape for m in items], "true_shape": [m.true_shape for m in items],
            "shape_is_held": [m.shape_is_held for m in items]}


def _series_sheet(items: list[SheetState], path: str) -> dict:
    grid = list(items[0].grid) if items else None
    for m in items:
        if list(m.grid) != grid:
            raise LogError(path, f"the /sheet/state message at {m.time_s:.6f} s: its grid {list(m.grid)} is not "
                                 f"the {grid} of the messages before it")
    return {"time_s": [m.time_s for m in items], "grid": grid,
            "positions": [np.round(m.positions.astype(np.float64), 7).tolist() for m in items]}


def _series_tf(items: list[FrameTransforms]) -> dict:
    frames: dict[str, dict] = {}
    for k, m in enumerate(items):
        for child, t in m.transforms.items():
            f = frames.setdefault(child, {"parent": t.parent, "translation": [None] * len(items),
                                          "quaternion": [None] * len(items)})
            f["translation"][k] = t.translation.tolist()
            f["quaternion"][k] = t.quaternion.tolist()
    return {"time_s": [m.time_s for m in items], "frames": frames}


def _series_annotations(items: list[ImageAnnotations]) -> dict:
    return {"time_s": [m.time_s for m in items], "centres": [m.centres.tolist() for m in items],
            "found": [m.found.tolist() for m in items], "polylines": [[p.tolist() for p in m.polylines] for m in items]}


def _image_fields(message: LogMessage) -> tuple[str, int, str]:
    """(format, encoded bytes, frame_id) of an image message, checked without decoding pixels."""
    p = _Payload(message)
    d = p.data
    fmt = p.string(p.get(d, "format", "the message"), "format", choices=IMAGE_FORMATS)
    return fmt, len(p.b64(p.get(d, "data", "the message"), "data")), p.string(d.get("frame_id", ""), "frame_id")


def series(reader: LogReader, topic: str, start_s: float | None = None, end_s: float | None = None) -> dict | list:
    """One paperviz topic over [start_s, end_s) as JSON-ready data (lists; NaN and missing
    values as None), in time order. Columns for the sampled topics, a list of records for
    the sparse ones (/events, /trial/trigger, /trial/outcome); the layout per topic is in
    docs/log-format.md ("Series"). A topic the log does not have gives empty columns (or an
    empty list). InvalidParameter for a topic that is not a paperviz topic; MessageError
    for a bad payload."""
    if topic not in DECODERS:
        raise InvalidParameter("topic", topic, "one of " + ", ".join(DECODERS))
    messages = reader.messages(topic, start_s=start_s, end_s=end_s)
    if topic == "/camera/image":
        fields = [(m.time_s, *_image_fields(m)) for m in messages]
        return {"time_s": [f[0] for f in fields], "format": [f[1] for f in fields],
                "bytes": [f[2] for f in fields], "frame_id": [f[3] for f in fields]}
    items = [DECODERS[topic](m) for m in messages]
    if topic == "/events":
        return [{"time_s": m.time_s, "level": m.level, "level_name": m.level_name, "name": m.name,
                 "message": m.message} for m in items]
    if topic == "/trial/trigger":
        return [{"time_s": m.time_s, "phase": m.phase, "edge": m.edge, "reason": m.reason,
                 "trigger_time_s": _j(m.trigger_time_s)} for m in items]
    if topic == "/trial/outcome":
        return [{"time_s": m.time_s, **m.to_dict()} for m in items]
    if topic == "/sheet/state":
        return _series_sheet(items, str(reader.path))
    return {
        "/vision/curvature": _series_curvature,
        "/hand/joints": _series_joints,
        "/trial/phase": _series_phase,
        "/tf": _series_tf,
        "/camera/annotations": _series_annotations,
    }[topic](items)
