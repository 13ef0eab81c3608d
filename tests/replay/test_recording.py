"""A recording opened for replay: its timeline, what it shows at a time, and the picture for slides."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from paperviz.replay.align import align, anchors
from paperviz.replay.display import RecordingScene
from paperviz.replay.export import comparison_png
from paperviz.replay.recording import GREEN, Recording
from paperviz.view.sheet import area_m2

SESSIONS = Path(__file__).resolve().parents[2] / "sessions"


@pytest.fixture(scope="module")
def one_handed():
    return Recording(SESSIONS / "one-handed-A4-vision.mcap")


@pytest.fixture(scope="module")
def robot(tmp_path_factory):
    from paperviz.log.ros2.upload import convert_for_replay
    from paperviz.sim.setup import calibration_for

    out = tmp_path_factory.mktemp("robot") / "robot.mcap"
    convert_for_replay(SESSIONS / "robot-one-handed-A4-synthetic.mcap", out, calibrate=calibration_for)
    return Recording(out)


def test_the_timeline_has_the_trials_switches_trigger_and_shapes(one_handed):
    r = one_handed
    kinds = {m.kind for m in r.marks}
    assert {"switch", "trigger", "shape"} <= kinds
    switches = [m.phase for m in r.marks if m.kind == "switch"]
    assert switches == ["grasp", "swing-up", "stop", "swing-down", "push", "return", "hold"]
    assert r.trigger_s == pytest.approx(1.356, abs=1e-6)
    assert "trigger" in anchors(r.marks) and "shape:E" in anchors(r.marks)
    assert len(r.traces.time_s) == 1279 and r.traces.watched == ("beta",)
    assert "arm" in r.joints.names and r.joints.position.shape[0] == len(r.joints.time_s)
    assert r.state_at(1.35) == ("swing-down", "D", "E") and r.state_at(-1.0) == (None, None, None)


def test_a_frame_shows_the_dots_and_the_spline_where_the_recording_put_them(one_handed):
    rgb, at = one_handed.image_at(1.25)
    assert rgb.shape == (300, 400, 3) and at == pytest.approx(1.24)
    green = np.all(np.abs(rgb.astype(int) - GREEN) < 40, axis=2)
    assert green.sum() > 40  # four rings drawn


def test_a_robots_recording_has_no_events_but_its_trigger_is_found_in_its_bends(robot):
    assert not robot.simulated and robot.summary.synthetic
    assert robot.traces.watched == ("beta",)
    # The straightening of its swing: where the simulated trial it was made from switched (1.356 s).
    assert robot.trigger_s == pytest.approx(1.356, abs=0.008)
    rgb, _ = robot.image_at(1.3)
    assert rgb.shape == (600, 800, 3)
    assert np.all(np.abs(rgb.astype(int) - GREEN) < 40, axis=2).sum() > 20  # dots from its curvature messages


def test_a_simulated_recording_is_drawn_in_3d(one_handed):
    scene = RecordingScene(one_handed)
    f = scene.at(1.35)  # the free end flipped to E, the camera about to see β straight
    assert f.particle_q.shape == (scene.model.particle_count, 3)
    assert sum(area_m2(v, faces) for v, faces in f.sheet_bands if len(faces)) == pytest.approx(
        area_m2(f.particle_q, scene.model.triangles), rel=1e-4)  # the curvature bands share out the whole sheet
    assert set(f.pads) == {"first", "middle", "third"} and f.markers.shape == (4, 3)
    assert f.shape == "E" and f.phase == "swing-down"


def test_the_picture_for_slides_holds_both_frames_and_the_plot(one_handed, robot):
    png = comparison_png(one_handed, robot, align(one_handed.marks, robot.marks, "trigger"), 1.39)
    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    assert img is not None and img.shape[1] >= 1000 and img.shape[0] >= 700
    alone = cv2.imdecode(np.frombuffer(comparison_png(one_handed, None, None, 1.0), np.uint8), cv2.IMREAD_COLOR)
    assert alone is not None
