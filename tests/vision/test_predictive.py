"""The predictive trigger: a finger hides a dot through the switching moment, and the switch
still comes on time, where the plain vision trigger loses it (the seed's failure)."""

from __future__ import annotations

import numpy as np
import pytest

from paperviz.log.decode import edge_curvature
from paperviz.log.reader import LogReader
from paperviz.log.recorder import RecordOptions, TrialRecorder
from paperviz.sim.config import TrialConfig
from paperviz.sim.run import make_trial
from paperviz.sim.trial import Trial
from paperviz.vision.markers import marker_points

# The nominal one-handed A4 trial, a fingertip over the second dot from 40 ms into the swing
# for 200 ms: past the moment the edge goes straight (≈ 1.36 s) and the phase's timeout.
HIDDEN = (1.24, 0.20)


def _config(mode: str) -> TrialConfig:
    return TrialConfig("one-handed", mode, "A4", occlusion=HIDDEN, occluded_marker=1)


@pytest.fixture(scope="module")
def vision():
    return Trial(_config("vision")).run()


@pytest.fixture(scope="module")
def predictive(tmp_path_factory):
    """The predictive trial, recorded, with every frame's dots beside where they truly were."""
    path = tmp_path_factory.mktemp("predictive") / "hidden.mcap"
    trial = make_trial(_config("predictive"))
    recorder = TrialRecorder(trial.setup, path, RecordOptions())
    rows = []
    cam, model, layout = trial.setup.camera, trial.setup.model, trial.setup.layouts[0]
    for f in trial.frames():
        recorder.frame(f)
        if f.vision is not None:
            truth = cam.project(marker_points(model, f.particle_q, layout))[0]
            rows.append((f.time_s, f.vision.edges[0], truth))
    recorder.finish(trial.result)
    return trial.result, rows, path


def test_vision_loses_the_hidden_dot_and_switches_too_late(vision):
    assert not vision.success and vision.failure == "marker-lost"
    assert vision.switch_timing["t"] == "late"


def test_predictive_switches_on_time_through_the_occlusion_and_succeeds(predictive):
    result, _, _ = predictive
    assert result.success, result.failure
    assert result.shape_sequence[-1] == "A" and not result.crease
    assert result.switch_timing["t"] == "on time"
    assert abs(result.switch_errors_s["t"]) <= 0.008
    assert result.predicted_frames >= 50  # most of the 200 ms hidden, at 500 fps


def test_the_hidden_dot_is_predicted_within_a_few_pixels_of_where_it_is(predictive):
    _, rows, _ = predictive
    errors = [np.hypot(*(e.uv[1] - truth[1])) for t, e, truth in rows
              if HIDDEN[0] <= t < HIDDEN[0] + HIDDEN[1] and e.predicted is not None and e.predicted[1]]
    assert len(errors) >= 50
    assert np.median(errors) < 3.0 and max(errors) < 10.0


def test_the_trigger_that_switched_was_fed_by_the_prediction(predictive):
    result, rows, _ = predictive
    switch = result.triggers["t"]["time_s"]
    at = next(e for t, e, _ in rows if abs(t - switch) < 1e-9)
    assert at.predicted is not None and at.predicted[1] and not at.track.found[1]


def test_the_tracker_finds_the_dot_again_when_the_finger_leaves(predictive):
    _, rows, _ = predictive
    after = [(e, truth) for t, e, truth in rows if HIDDEN[0] + HIDDEN[1] + 0.01 <= t < HIDDEN[0] + HIDDEN[1] + 0.1]
    found = [e for e, _ in after if e.track.found[1]]
    assert len(found) >= 0.8 * len(after)
    assert all(np.hypot(*(e.track.uv[1] - truth[1])) < 3.0 for e, truth in after if e.track.found[1])


def test_the_log_marks_the_predicted_dots(predictive):
    result, rows, path = predictive
    messages = [edge_curvature(m) for m in LogReader(path).messages("/vision/curvature")]
    flagged = sum(bool(m.edges["beta"].predicted.any()) for m in messages)
    assert flagged == result.predicted_frames == sum(e.predicted is not None for _, e, _ in rows)
    hidden = next(m for m in messages if m.edges["beta"].predicted.any())
    b = hidden.edges["beta"]
    assert not b.found[b.predicted].any()  # a predicted dot is never one the tracker found
    assert np.isfinite(b.bend_3d)  # the edge stayed measured


def test_without_a_finger_the_predictive_switch_is_the_vision_one():
    config = TrialConfig("one-handed", "predictive", "A5")
    plain = Trial(TrialConfig("one-handed", "vision", "A5")).run()
    guessed = make_trial(config).run()
    assert guessed.success == plain.success
    assert guessed.triggers["t"]["time_s"] == pytest.approx(plain.triggers["t"]["time_s"], abs=0.0021)
