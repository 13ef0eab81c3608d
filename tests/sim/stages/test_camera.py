"""The camera stage: frames of the sheet, a fingertip hiding a dot while the occlusion lasts."""

from __future__ import annotations

import numpy as np

from paperviz.sim.config import TrialConfig


def test_a_fingertip_hides_a_dot_only_while_the_occlusion_lasts(assembled):
    parts = assembled(TrialConfig("one-handed", "vision", "paper-sim", occlusion=(0.1, 0.05)))
    camera, q = parts.camera, parts.physics.state.particle_q
    assert camera.occluders(0.098, q) == [] and camera.occluders(0.151, q) == []
    assert len(camera.occluders(0.1, q)) == 1 and len(camera.occluders(0.14, q)) == 1
    hidden, occluders = camera.capture(0.12, q, ())
    seen, none = camera.capture(0.2, q, ())
    assert len(occluders) == 1 and none == []
    assert hidden.shape == seen.shape == parts.setup.frame_shape and hidden.dtype == np.uint8
    assert (hidden != seen).sum() > 20  # the fingertip covers pixels the sheet showed


def test_an_exposure_blurs_a_moving_sheet_and_not_a_still_one(assembled):
    parts = assembled(TrialConfig("one-handed", "vision", "paper-sim", exposure_s=0.002))
    camera, q = parts.camera, parts.physics.state.particle_q.copy()
    moved = q + np.array([0.004, 0.0, 0.0])
    still = camera.capture(0.1, q, [q, q, q])[0]
    blurred = camera.capture(0.1, q, [q, moved, moved])[0]
    sharp = assembled(TrialConfig("one-handed", "vision", "paper-sim")).camera.capture(0.1, q, ())[0]
    assert (blurred != still).sum() > 20
    assert np.abs(still.astype(int) - sharp.astype(int)).max() <= 1  # still: the same picture, bar rounding
