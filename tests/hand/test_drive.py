"""The hand's drives: a commanded pose reaches the sheet only as fast as its PD motors allow."""

from __future__ import annotations

import numpy as np
import pytest

from paperviz.hand.grip import TwoHandPads
from paperviz.errors import InvalidParameter
from paperviz.hand.drive import WRIST_FIGURES, OneHandDrive, TwoHandDrive
from paperviz.hand.finger import HIGH_SPEED_FINGER
from paperviz.hand.rig import rig_preset
from paperviz.paper.model import build_model
from paperviz.paper.spec import paper_preset

DT = 0.001


def run(drive, command: dict, seconds: float, start: dict | None = None) -> list:
    """Step the drive to a command that jumps there at t = 0; the reached poses, one per ms."""
    before = dict(start or {})
    poses = []
    for _ in range(int(round(seconds / DT))):
        poses.append(drive.step(before, command, DT))
        before = command
    return poses


def two_hand_drive(paper: str = "A4"):
    spec = paper_preset(paper)
    pads = TwoHandPads.on(build_model(spec), 2, 3)
    return TwoHandDrive(rig_preset("two-handed", spec), pads.column_m), pads


def test_a_two_handed_inward_step_takes_the_wrist_motors_time_then_arrives():
    drive, _ = two_hand_drive()
    poses = run(drive, {"inward_m": 0.035}, 0.4)
    inward = np.array([p["inward_m"] for p in poses])  # (steps, 2): left, right
    np.testing.assert_allclose(inward[:, 0], inward[:, 1], atol=1e-12)  # the hands mirror each other
    speed = np.abs(np.diff(inward[:, 0])) / DT
    assert speed.max() <= WRIST_FIGURES["max_speed_m_s"] + 1e-9
    # 35 mm at ≤ 0.5 m/s cannot take less than 70 ms
    assert inward[68, 0] < 0.035 - 1e-3
    assert inward[-1, 0] == pytest.approx(0.035, abs=2e-4)
    assert np.all(np.abs(poses[-1]["tilt_rad"]) < 1e-3)


def test_a_two_handed_tilt_is_made_by_the_inner_fingers_and_lags_a_fast_command():
    drive, _ = two_hand_drive()
    poses = run(drive, {"tilt_rad": 0.4}, 0.3)
    tilt = np.array([p["tilt_rad"][0] for p in poses])
    assert tilt[4] < 0.2  # 5 ms after a step the finger has barely started
    assert tilt[-1] == pytest.approx(0.4, abs=2e-3)
    q = drive.servo.q
    inner = [drive.fingers.rig.finger_index("left-inner"), drive.fingers.rig.finger_index("right-inner")]
    outer = [drive.fingers.rig.finger_index("left-outer"), drive.fingers.rig.finger_index("right-outer")]
    home = drive.fingers.rig.home()
    for i in inner:  # the inner fingers' joints moved the pads
        assert np.abs(q[2 * i:2 * i + 2] - home[2 * i:2 * i + 2]).max() > 0.05
    for i in outer:  # the outer ones held still
        np.testing.assert_allclose(q[2 * i:2 * i + 2], home[2 * i:2 * i + 2], atol=1e-9)
    assert np.all(np.abs(drive.servo.qd) <= np.asarray(HIGH_SPEED_FINGER["max_speed_rad_s"]).max() + 1e-9)


def test_the_reached_two_handed_pose_puts_the_pads_where_the_command_would_once_settled():
    drive, pads = two_hand_drive()
    command = {"inward_m": 0.02, "lift_m": 0.0, "tilt_rad": -0.3}
    poses = run(drive, command, 0.5)
    reached = poses[-1]
    np.testing.assert_allclose(
        pads.targets(reached["inward_m"], reached["lift_m"], reached["tilt_rad"]),
        pads.targets(0.02, 0.0, -0.3), atol=2e-4,
    )


def test_the_one_handed_push_raises_the_middle_finger_and_lowers_the_corners_half_each():
    drive = OneHandDrive(rig_preset("one-handed", paper_preset("A4").rotated()))
    poses = run(drive, {"push_m": 0.03}, 0.4)
    assert poses[2]["middle_m"] < 0.005  # the fingers take time
    assert poses[-1]["middle_m"] == pytest.approx(0.015, abs=2e-4)
    assert poses[-1]["corners_m"] == pytest.approx(0.015, abs=2e-4)
    assert poses[-1]["pitch_rad"] == pytest.approx(0.0, abs=1e-9)
    rig = drive.fingers.rig
    q = drive.servo.q
    first, third = rig.sync[0]
    np.testing.assert_allclose(q[rig.finger_slice(first)], q[rig.finger_slice(third)], atol=1e-12)  # synchronised


def test_the_one_handed_arm_swings_the_hand_with_the_fingers():
    drive = OneHandDrive(rig_preset("one-handed", paper_preset("A4").rotated()))
    poses = run(drive, {"pitch_rad": 0.4}, 0.5)
    assert poses[10]["pitch_rad"] < 0.35
    assert poses[-1]["pitch_rad"] == pytest.approx(0.4, abs=2e-3)
    assert drive.joint_names[-1] == "arm" and len(drive.q) == len(drive.joint_names)


def test_a_push_beyond_the_fingers_stroke_is_refused_with_the_limit():
    drive = OneHandDrive(rig_preset("one-handed", paper_preset("A4").rotated()))
    with pytest.raises(InvalidParameter, match="stroke") as err:
        drive.step({}, {"push_m": 0.05}, DT)
    assert err.value.name == "push_m"


def test_drives_refuse_the_wrong_rig():
    spec = paper_preset("A4")
    with pytest.raises(InvalidParameter, match="one-handed rig"):
        OneHandDrive(rig_preset("two-handed", spec))
    with pytest.raises(InvalidParameter, match="symmetric two-handed"):
        TwoHandDrive(rig_preset("two-handed-jig", spec), 0.0175)
