"""A simulated recording drawn in 3D: the display frame a scene shows at a time.

A simulated recording stores the sheet (100 Hz) and the pads' poses (with its images), not
the markers or the finger links; its configuration rebuilds the sheet's model, so the
curvature bands, the markers' 3D positions and the creases (the folds its crease events
name) are drawn by the live demo's own builder (view.display). A robot's recording has no
sheet: it has no 3D view.
"""

from __future__ import annotations

import re
from functools import cached_property

import numpy as np

from paperviz.log import decode
from paperviz.replay.align import Mark
from paperviz.replay.recording import Recording
from paperviz.rotation import quaternion
from paperviz.sim.config import config_from_dict
from paperviz.sim.setup import describe
from paperviz.view.display import DisplayFrame, DisplayFrameBuilder, PlotSamples, SceneSetup

# Logs written before crease events carried their fold name only its rest position (m).
OLD_CREASE = re.compile(r"crease at \((?P<x>[-\d.]+), (?P<y>[-\d.]+)\) m")
EMPTY_SAMPLES = PlotSamples(*(np.zeros(0) for _ in range(6)))
NO_FINGERS = np.zeros((0, 3, 3), dtype=np.float32)


class RecordingScene:
    """Display frames of a simulated recording (see the module docstring)."""

    def __init__(self, recording: Recording) -> None:
        if not recording.simulated or recording.config is None or not recording.summary.has("/sheet/state"):
            raise ValueError("only a simulated recording with sheet states has a 3D view")
        self.recording = recording
        setup = describe(config_from_dict(recording.config, ignore_unknown=True))
        self.model = setup.model
        self.layouts = setup.layouts
        self.setup: SceneSetup = SceneSetup.of(setup)
        self._builder = DisplayFrameBuilder(setup)
        self._crease_folds = [(m.time_s, f) for m in recording.marks if m.kind == "crease"
                              for f in [self._fold(m)] if f is not None]
        self._slips = [(m.time_s, m.label.split()[1]) for m in recording.marks if m.kind == "slip"]

    def _fold(self, crease: Mark) -> int | None:
        """The fold a crease mark names: its event's, or in an older log the fold whose middle
        lies nearest the position in its message (None without one)."""
        if crease.fold is not None:
            return crease.fold
        hit = OLD_CREASE.search(crease.label)
        if hit is None:
            return None
        mids = self.model.fold_mid_rest
        return int(np.argmin(np.hypot(mids[:, 0] - float(hit["x"]), mids[:, 1] - float(hit["y"]))))

    @cached_property
    def bounds(self) -> np.ndarray:
        """(2, 3) m: the lowest and highest x, y, z the sheet reaches over the whole recording
        (its rest state when no state is stored), for a view that keeps it in sight."""
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for m in self.recording.reader.messages("/sheet/state"):
            q = decode.sheet_state(m).positions
            if q.shape == (self.model.particle_count, 3):
                lo, hi = np.minimum(lo, q.min(axis=0)), np.maximum(hi, q.max(axis=0))
        if not np.isfinite(lo).all():
            rest = self.model.particle_q_rest
            lo, hi = rest.min(axis=0), rest.max(axis=0)
        return np.stack([lo, hi])

    def at(self, t: float) -> DisplayFrame | None:
        rec = self.recording
        sheet = rec.sheet_at(t)
        if sheet is None or sheet.positions.shape[0] != self.model.particle_count:
            return None
        phase, seen, true = rec.state_at(t)
        poses = rec.poses_at(t)
        pads = {}
        if poses is not None:
            for name, tf in poses.transforms.items():
                if name.startswith("pad/"):
                    x, y, z, w = quaternion(tf.rotation)
                    pads[name[4:]] = ((w, x, y, z), tuple(float(v) for v in tf.translation))
        i = int(np.searchsorted(rec.traces.time_s, t, side="right")) - 1
        found = None  # every dot drawn found, unless the camera's measurements say otherwise
        if i >= 0 and self.layouts and rec.config.get("trigger") in ("vision", "predictive"):
            found = np.concatenate([np.full(layout.count, np.isfinite(rec.traces.seen[layout.edge][i]))
                                    for layout in self.layouts])
        return self._builder.build(
            time_s=sheet.time_s,
            phase=phase or "",
            shape=true or seen or "?",
            seen_shape=seen,
            particle_q=sheet.positions,
            marker_found=found,
            folds=[f for time_s, f in self._crease_folds if time_s <= t],
            slipped=tuple(pad for time_s, pad in self._slips if time_s <= t),
            pads={n: pads[n] for n in self.setup.finger_names if n in pads},
            fingers=NO_FINGERS,
            samples=EMPTY_SAMPLES,
            events=(),
        )
