"""The vision stage: the camera's frames through the pipeline, counted."""

from __future__ import annotations

from paperviz.sim.config import TrialConfig


def test_every_processed_frame_is_counted_and_none_predicted_without_a_predictor(assembled):
    parts = assembled(TrialConfig("one-handed", "vision", "paper-sim"))
    q = parts.physics.state.particle_q
    vision = parts.vision
    for i in range(3):
        frame, _ = parts.camera.capture(0.002 * (i + 1), q, ())
        seen = vision.process(frame, 0.002 * (i + 1))
        assert seen.time_s == 0.002 * (i + 1)
        assert [e.name for e in seen.edges] == [lay.edge for lay in parts.setup.layouts]
    assert vision.frames_seen == 3 and vision.predicted_frames == 0
    vision.phase_began(parts.runner.phase, 0.006)  # no predictor to tell: nothing happens
