"""The vision stage: the camera's frame through the vision pipeline, which sees pixels only."""

from __future__ import annotations

import numpy as np

from paperviz.control.program import Phase
from paperviz.vision.pipeline import VisionPipeline, VisionResult


class VisionStage:
    """pipeline tracks the dots of each frame, fits its edges' bends and fires their
    straightness triggers (predictive mode: its predictor fills in hidden dots from the
    nominal sheet's run of the same phase). frames_seen counts the frames processed,
    predicted_frames those in which a hidden dot's position was predicted."""

    def __init__(self, pipeline: VisionPipeline) -> None:
        self.pipeline = pipeline
        self.predictor = pipeline.predictor
        self.frames_seen = 0
        self.predicted_frames = 0

    def process(self, frame: np.ndarray, t: float) -> VisionResult:
        """What the camera saw in frame, (H, W) uint8, taken at t (s)."""
        vision = self.pipeline.process(frame, t)
        self.frames_seen += 1
        self.predicted_frames += vision.predicted
        return vision

    def phase_began(self, phase: Phase | None, t: float) -> None:
        """The program entered phase (None: it ended) at t (s): the predictor follows it."""
        if self.predictor is not None:
            self.predictor.begin_phase(phase.name if phase else None, t)
