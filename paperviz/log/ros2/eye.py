"""The vision pipeline over a bag's frames, with a cold start and a whole-frame search for lost dots."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from paperviz.vision.pipeline import Calibration, VisionPipeline, VisionResult
from paperviz.vision.tracking.acquire import acquire_edges

ACQUIRE_EVERY = 10  # frames between whole-frame searches for dots that stay lost (~3 ms each)


class _Eye:
    """The vision pipeline over a bag's frames, with a cold start and a search for lost dots.

    The tracker starts where the calibration put the dots (the sheet at its calibrated
    pose) and follows them from frame to frame. A bag's camera may start with the sheet
    elsewhere (mid-swing, say), where the tracker would never find them, and after a fast
    move that lost them the tracker's local search may not find them again in a noisy
    camera. So a frame where the dots are not all found is searched whole: the first
    frame, and then every ACQUIRE_EVERY frames while they stay lost. The dots found (all
    of them, or the search changes nothing) become the edges' start positions (several
    edges: each dot to the marker nearest it, in one assignment; each edge's dots in the
    calibrated order along the edge) and the pipeline restarts from them on that frame.
    """

    def __init__(self, calibration: Calibration) -> None:
        self.calibration = calibration
        self.pipeline = VisionPipeline(calibration)
        self.missing = 0  # frames in a row without every dot
        self.frames = 0
        self.acquired: list[int] = []  # frames where the dots were found by the whole-frame search

    def process(self, frame: np.ndarray, time_s: float) -> VisionResult:
        index = self.frames
        self.frames += 1
        result = self.pipeline.process(frame, time_s)
        if result.markers_found:
            self.missing = 0
            return result
        self.missing += 1
        if not (index == 0 or self.missing % ACQUIRE_EVERY == 0):
            return result
        last_seen = [e.track.uv for e in result.edges]  # a lost dot keeps its last place
        starts = acquire_edges(frame, [e.layout.count for e in self.calibration.edges], last_seen,
                               self.pipeline.tracker_settings)
        if starts is None:
            return result
        calibration = replace(self.calibration, edges=tuple(replace(e, initial_uv=uv)
                                                            for e, uv in zip(self.calibration.edges, starts)))
        pipeline = VisionPipeline(calibration, tracker_settings=self.pipeline.tracker_settings,
                                  trigger_settings=self.pipeline.trigger_settings)
        again = pipeline.process(frame, time_s)
        if not again.markers_found:
            return result
        self.pipeline, self.missing = pipeline, 0
        self.acquired.append(index)
        return again
