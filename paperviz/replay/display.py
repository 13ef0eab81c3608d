"""A simulated recording drawn in 3D: the display frame a scene shows at a time.

A simulated recording stores the sheet (100 Hz) and the pads' poses (with its images), not
the markers or the finger links; its configuration rebuilds the sheet's model, so the
curvature bands, the markers' 3D positions and the creases (from their events) can be drawn
as the live demo draws them. A robot's recording has no sheet: it has no 3D view.
"""

from __future__ import annotations

import re

import numpy as np

from paperviz.replay.recording import Recording
from paperviz.rotation import quaternion
from paperviz.trial_setup import TrialConfig, describe
from paperviz.view.display import DisplayFrame, PlotSamples, SceneSetup
from paperviz.view.sheet import band_faces
from paperviz.vision.markers import marker_points

CREASE_AT = re.compile(r"crease at \((?P<x>[-\d.]+), (?P<y>[-\d.]+)\) m")
EMPTY_SAMPLES = PlotSamples(*(np.zeros(0) for _ in range(6)))


def trial_config(config: dict) -> TrialConfig:
    """The TrialConfig a recording's metadata describes (JSON lists back to tuples)."""
    fields = {k: v for k, v in config.items() if k in TrialConfig.__dataclass_fields__}
    if fields.get("occlusion") is not None:
        fields["occlusion"] = tuple(fields["occlusion"])
    return TrialConfig(**fields)


class RecordingScene:
    """Display frames of a simulated recording (see the module docstring)."""

    def __init__(self, recording: Recording) -> None:
        if not recording.simulated or recording.config is None or not recording.summary.has("/sheet/state"):
            raise ValueError("only a simulated recording with sheet states has a 3D view")
        self.recording = recording
        setup = describe(trial_config(recording.config))
        self.model = setup.model
        self.layouts = setup.layouts
        self.setup: SceneSetup = SceneSetup.of(setup)
        self._marker_edge = tuple(layout.edge for layout in self.layouts for _ in range(layout.count))
        mids = self.model.fold_mid_rest
        self._crease_folds: list[tuple[float, int]] = []
        for m in recording.marks:
            hit = CREASE_AT.search(m.label) if m.kind == "crease" else None
            if hit:
                f = int(np.argmin(np.hypot(mids[:, 0] - float(hit["x"]), mids[:, 1] - float(hit["y"]))))
                self._crease_folds.append((m.time_s, f))
        self._slips = [(m.time_s, m.label.split()[1]) for m in recording.marks if m.kind == "slip"]

    def at(self, t: float) -> DisplayFrame | None:
        rec = self.recording
        sheet = rec.sheet_at(t)
        if sheet is None or sheet.positions.shape[0] != self.model.particle_count:
            return None
        q = sheet.positions.astype(np.float64)
        phase, seen, true = rec.state_at(t)
        poses = rec.poses_at(t)
        pads = {}
        if poses is not None:
            for name, tf in poses.transforms.items():
                if name.startswith("pad/"):
                    x, y, z, w = quaternion(tf.rotation)
                    pads[name[4:]] = ((w, x, y, z), tuple(float(v) for v in tf.translation))
        markers = np.concatenate([marker_points(self.model, q, layout) for layout in self.layouts])
        folds = [f for time_s, f in self._crease_folds if time_s <= t]
        edges = self.model.hinge_ids[self.model.fold_hinges[folds, 0], :2] if folds else np.zeros((0, 2), int)
        i = int(np.searchsorted(rec.traces.time_s, t, side="right")) - 1
        found = np.ones(len(markers), dtype=bool)
        if i >= 0 and rec.config.get("trigger") in ("vision", "predictive"):
            k = 0
            for layout in self.layouts:
                measured = np.isfinite(rec.traces.seen[layout.edge][i])
                found[k:k + layout.count] = measured
                k += layout.count
        return DisplayFrame(
            time_s=sheet.time_s,
            phase=phase or "",
            shape=true or seen or "?",
            seen_shape=seen,
            particle_q=sheet.positions,
            band_faces=tuple(band_faces(self.model, q)),
            markers=markers.astype(np.float32),
            marker_edge=self._marker_edge,
            marker_found=found,
            pads={n: pads[n] for n in self.setup.finger_names if n in pads},
            fingers=np.zeros((0, 3, 3), dtype=np.float32),
            creases=q[edges].astype(np.float32) if len(folds) else np.zeros((0, 2, 3), dtype=np.float32),
            slipped=tuple(pad for time_s, pad in self._slips if time_s <= t),
            samples=EMPTY_SAMPLES,
            events=(),
        )
