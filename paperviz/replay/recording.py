"""One recording opened for replay: its timeline, its traces, and what it shows at a time.

Opening reads the light topics whole — the curvature at every vision frame, the phase and
shape, the joints, the events — into arrays (a few thousand samples a trial); the heavy
ones (camera images, sheet states, poses) are read at the time asked for, through the
reader's chunk cache, so scrubbing back and forth stays fast.

A simulated recording's events name its phase switches (and why), trigger firings, shape
changes, creases and slips. A robot's recording (a converted bag) has none: its trigger
marks are found by running the same straightness trigger over the bends its camera
measured, and its "trigger" anchor is the steepest of those (the swing's straightening).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import cv2
import numpy as np

from paperviz.log import decode
from paperviz.log.reader import LogReader
from paperviz.log.sessions import SessionSummary, summarize
from paperviz.replay.align import Mark, STRAIGHT_REASONS
from paperviz.view.bends import BendSeries
from paperviz.vision.curvature import sample_spline
from paperviz.vision.trigger import StraightnessTrigger, TriggerSettings

EDGES = decode.EDGES
# "phase swing-down ended at 1.356 s (trigger t)": the switch's name (t, t1, t2) since issue 11
SWITCH = re.compile(r"^phase (?P<phase>\S+) ended at [-\d.]+ s \((?P<reason>[\w-]+)(?: (?P<name>\w+))?\)$")
SHAPE = re.compile(r"^shape (?P<shape>[A-E])$")
GREEN, RED, BLUE = (40, 200, 60), (230, 40, 30), (40, 110, 255)


@dataclass(frozen=True)
class Joints:
    time_s: np.ndarray
    names: tuple[str, ...]
    position: np.ndarray  # (T, J), NaN where a message has no value


@dataclass(frozen=True)
class Phases:
    time_s: np.ndarray
    phase: tuple[str, ...]
    shape: tuple[str | None, ...]
    true_shape: tuple[str | None, ...]


class Recording:
    """A recording at path (see the module docstring); reader: one already open on it."""

    def __init__(self, path: str | Path, reader: LogReader | None = None) -> None:
        self.path = Path(path)
        self.reader = reader if reader is not None else LogReader(self.path)
        self.summary: SessionSummary = summarize(self.path, self.reader)
        self.metadata = self.reader.summary().metadata
        self.config: dict | None = _json(self.metadata.get("config"))
        self.start_s = self.summary.start_s
        self.end_s = self.summary.end_s
        self.traces = self._traces()
        self.phases = self._phases()
        self.joints = self._joints()
        self.marks = self._marks()

    @property
    def simulated(self) -> bool:
        return self.summary.source == "simulator"

    @property
    def label(self) -> str:
        return self.summary.label or self.path.stem

    # -- loading

    def _traces(self) -> BendSeries:
        """The bend series at every vision frame (the camera's and, simulated, the truth)."""
        items = [decode.edge_curvature(m) for m in self.reader.messages("/vision/curvature")]
        t = np.array([m.time_s for m in items])
        seen = {e: np.array([m.bend_3d(e) for m in items], dtype=np.float64) for e in EDGES}
        true = {e: np.array([m.true_bend.get(e, math.nan) for m in items], dtype=np.float64) for e in EDGES}
        return BendSeries(t, seen, true)

    def _phases(self) -> Phases:
        items = [decode.phase_shape(m) for m in self.reader.messages("/trial/phase")]
        return Phases(np.array([m.time_s for m in items]), tuple(m.phase for m in items),
                      tuple(m.shape for m in items), tuple(m.true_shape for m in items))

    def _joints(self) -> Joints:
        items = [decode.joint_states(m) for m in self.reader.messages("/hand/joints")]
        names: list[str] = []
        for m in items:
            names.extend(n for n in m.names if n not in names)
        col = {n: i for i, n in enumerate(names)}
        pos = np.full((len(items), len(names)), np.nan)
        for k, m in enumerate(items):
            for n, v in zip(m.names, m.position):
                pos[k, col[n]] = v
        return Joints(np.array([m.time_s for m in items]), tuple(names), pos)

    def _marks(self) -> list[Mark]:
        marks: list[Mark] = []
        for m in self.reader.messages("/events"):
            e = decode.log_entry(m)
            if e.name == "program" and (hit := SWITCH.match(e.message)):
                named = f" {hit['name']}" if hit["name"] else ""
                marks.append(Mark(e.time_s, "switch", f"{hit['phase']} ended ({hit['reason']}{named})", phase=hit["phase"],
                                  reason=hit["reason"]))
            elif e.name == "shape" and (hit := SHAPE.match(e.message)):
                marks.append(Mark(e.time_s, "shape", e.message, shape=hit["shape"]))
            elif e.name == "crease":
                marks.append(Mark(e.time_s, "crease", e.message, fold=e.fold))
            elif e.name in ("trigger", "slip"):
                marks.append(Mark(e.time_s, e.name, e.message))
        if not any(m.kind == "trigger" for m in marks):
            marks.extend(self._computed_triggers())
        return sorted(marks, key=lambda m: m.time_s)

    def _computed_triggers(self) -> list[Mark]:
        """Trigger firings found by running the straightness trigger over the measured bends
        (a recording without events); the steepest is flagged as the anchor."""
        out = []
        tr = self.traces
        for edge in tr.watched:
            trig = StraightnessTrigger(TriggerSettings())
            bend = tr.seen[edge]
            for t, b in zip(tr.time_s, bend):
                ev = trig.update(float(t), float(b) if np.isfinite(b) else None)
                if ev is not None:
                    out.append((float(t), edge, _steepness(tr.time_s, bend, float(t))))
        if not out:
            return []
        steepest = max(out, key=lambda x: x[2])
        return [Mark(t, "switch" if (t, e, s) == steepest else "trigger",
                     f"the {e} edge went straight (found in the camera's bends)",
                     phase="straight" if (t, e, s) == steepest else None,
                     reason="trigger" if (t, e, s) == steepest else None)
                for t, e, s in out]

    # -- at a time

    def state_at(self, t: float) -> tuple[str | None, str | None, str | None]:
        """(phase, shape the camera saw, true shape) at time t (s), None where not recorded."""
        p = self.phases
        i = int(np.searchsorted(p.time_s, t, side="right")) - 1
        if i < 0:
            return (None, None, None)
        return p.phase[i], p.shape[i], p.true_shape[i]

    def image_at(self, t: float) -> tuple[np.ndarray, float] | None:
        """The camera frame at or before t as (h, w, 3) RGB with the tracked dots (green found,
        red lost) and the fitted spline drawn, and its time; None without frames."""
        got = decode.state_at(self.reader, t, ["/camera/image", "/camera/annotations", "/vision/curvature"])
        image = got.get("/camera/image")
        if image is None:
            return None
        px = image.pixels
        rgb = cv2.cvtColor(px, cv2.COLOR_GRAY2RGB) if px.ndim == 2 else cv2.cvtColor(px, cv2.COLOR_BGR2RGB)
        notes = got.get("/camera/annotations")
        seen = got.get("/vision/curvature")
        if notes is not None and notes.time_ns == image.time_ns:
            lines, dots = list(notes.polylines), list(zip(notes.centres, notes.found, notes.diameters / 2))
        elif seen is not None and abs(seen.time_ns - image.time_ns) <= 2_000_000:
            lines, dots = self._marks_from_vision(seen, image, rgb.shape)
        else:
            lines, dots = [], []
        for line in lines:
            if len(line) >= 2:
                cv2.polylines(rgb, [np.round(line).astype(np.int32).reshape(-1, 1, 2)], False, BLUE, 2, cv2.LINE_AA)
        for (u, v), found, r in dots:
            cv2.circle(rgb, (int(round(u)), int(round(v))), max(3, int(round(r))), GREEN if found else RED, 2,
                       cv2.LINE_AA)
        return rgb, image.time_s

    def _marks_from_vision(self, seen: decode.EdgeCurvature, image: decode.CameraImage, shape) -> tuple[list, list]:
        """Dots and splines from the curvature message (a converted bag stores no annotations):
        its markers are in the vision's pixels, scaled to the stored image."""
        vision_w = _json_list(self.metadata.get("vision_size_px"))
        k = shape[1] / vision_w[0] if vision_w else 1.0
        lines, dots = [], []
        for edge in seen.edges.values():
            uv = edge.markers_uv * k
            dots.extend((p, bool(f), 7 * k) for p, f in zip(uv, edge.found))
            if edge.all_found and np.isfinite(uv).all():
                lines.append(sample_spline(uv))
        return lines, dots

    def sheet_at(self, t: float) -> decode.SheetState | None:
        return decode.state_at(self.reader, t, ["/sheet/state"]).get("/sheet/state")

    def poses_at(self, t: float) -> decode.FrameTransforms | None:
        return decode.state_at(self.reader, t, ["/tf"]).get("/tf")

    @property
    def edge(self) -> str:
        """The edge to compare recordings by: the one the operation switches on (two hands: α
        at t2; one hand: β), else one the camera saw."""
        if self.summary.operation == "two-handed":
            return "alpha"
        if self.summary.operation == "one-handed":
            return "beta"
        return self.traces.watched[0] if self.traces.watched else "beta"

    @cached_property
    def trigger_s(self) -> float | None:
        """When the recording's hand switched on a straight edge (its first such switch)."""
        return next((m.time_s for m in self.marks if m.kind == "switch" and m.reason in STRAIGHT_REASONS), None)


def _steepness(t: np.ndarray, bend: np.ndarray, at: float, window_s: float = 0.02) -> float:
    """How fast the bend changed in the window before a firing (rad/s)."""
    sel = (t >= at - window_s) & (t <= at) & np.isfinite(bend)
    if sel.sum() < 2:
        return 0.0
    tt, bb = t[sel], bend[sel]
    return float(abs(bb[-1] - bb[0]) / max(tt[-1] - tt[0], 1e-9))


def _json_list(text: str | None) -> list | None:
    try:
        value = json.loads(text) if text else None
    except ValueError:
        return None
    return value if isinstance(value, list) and value and isinstance(value[0], (int, float)) else None


def _json(text: str | None) -> dict | None:
    if not text:
        return None
    try:
        value = json.loads(text)
    except ValueError:
        return None
    return value if isinstance(value, dict) else None
