"""The camera stage: what the camera records at a frame, the sheet rendered (integrated over
the exposure: motion blur) with a fingertip hiding a dot while the occlusion lasts."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from paperviz.paper.model import SheetModel
from paperviz.sim.setup import REFERENCE_SHEET_M
from paperviz.vision.camera import Camera
from paperviz.vision.markers import MarkerLayout, marker_points
from paperviz.vision.render import FrameRenderer, Occluder, exposure_samples


class CameraStage:
    """renderer draws model's sheet as camera sees it. occlusion: (start s, duration s) during
    which a fingertip hides dot occluded_marker of the first layout (None: never);
    exposure_s > 0: each frame averages the sheet over the last exposure_s (s), from the
    positions the physics stage keeps, every dt_s (s)."""

    def __init__(self, renderer: FrameRenderer, camera: Camera, model: SheetModel, layout: MarkerLayout,
                 occlusion: tuple[float, float] | None, occluded_marker: int, exposure_s: float,
                 dt_s: float) -> None:
        self.renderer, self.camera, self.model, self.layout = renderer, camera, model, layout
        self.occlusion, self.occluded_marker = occlusion, occluded_marker
        self.exposure_s, self.dt_s = exposure_s, dt_s
        spec = model.spec
        self._half_m = 0.3 * max(spec.size_x_m, spec.size_y_m) / REFERENCE_SHEET_M * 0.01

    def occluders(self, t: float, q: np.ndarray) -> list[Occluder]:
        """A fingertip between the camera and one dot while the occlusion lasts (q: (N, 3) m)."""
        occ = self.occlusion
        if occ is None or not occ[0] <= t < occ[0] + occ[1]:
            return []
        layout = self.layout
        dot = marker_points(self.model, q, layout)[min(self.occluded_marker, layout.count - 1)]
        towards = self.camera.eye - dot
        centre = dot + 0.3 * towards
        side = np.cross(towards, [0.0, 0.0, 1.0])
        side /= max(np.linalg.norm(side), 1e-12)
        up = np.cross(side, towards / np.linalg.norm(towards))
        half = self._half_m
        return [Occluder(np.array([centre + half * (a * side + b * up) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]))]

    def capture(self, t: float, q: np.ndarray, past_q: Sequence[np.ndarray]) -> tuple[np.ndarray, list[Occluder]]:
        """The (H, W) uint8 frame at t (s) of the sheet at q (past_q: its positions over the
        exposure, newest first), and what hid its dots."""
        occluders = self.occluders(t, q)
        if self.exposure_s > 0.0:  # the frame integrates the light over the exposure
            qs = exposure_samples(list(past_q), self.dt_s, self.exposure_s)
            return self.renderer.render_exposure(qs, occluders), occluders
        return self.renderer.render(q, occluders), occluders
