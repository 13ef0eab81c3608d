"""Rigs as data: every preset puts its pads on every sheet size, either way round, and works."""

from __future__ import annotations

import numpy as np
import pytest

from paperviz.errors import InvalidParameter
from paperviz.hand.finger import fingertip, in_joint_limits
from paperviz.hand.grasp import pad_footprint_xy
from paperviz.hand.rig import RIG_PRESETS, Rig, rig_preset
from paperviz.paper import build_model, paper_preset

SHEETS = [(p, rotated) for p in ("A4", "A5", "B5", "Letter") for rotated in (False, True)]


def sheet(paper: str, rotated: bool):
    spec = paper_preset(paper)
    return spec.rotated() if rotated else spec


def test_there_are_three_presets_and_an_unknown_name_lists_them():
    assert RIG_PRESETS == ("two-handed-jig", "two-handed", "one-handed")
    for name in RIG_PRESETS:
        assert isinstance(rig_preset(name), Rig)
    with pytest.raises(InvalidParameter) as err:
        rig_preset("three-handed")
    assert err.value.name == "rig"
    for name in RIG_PRESETS:
        assert name in str(err.value)


@pytest.mark.parametrize("name", RIG_PRESETS)
@pytest.mark.parametrize("paper, rotated", SHEETS)
def test_pads_sit_on_the_sheet_at_home(name, paper, rotated):
    spec = sheet(paper, rotated)
    rig = rig_preset(name, spec)
    model = build_model(spec)
    half = np.array([spec.size_x_m, spec.size_y_m]) / 2
    ids = rig.pad_particles(model)
    for i, (finger, xy) in enumerate(zip(rig.fingers, rig.grasp_xy)):
        pose = rig.pad_pose(None, i)
        np.testing.assert_allclose(pose.translation, [xy[0], xy[1], 0.0], atol=1e-12)  # touching the flat sheet
        assert abs(abs(pose.normal[2]) - 1.0) < 1e-12  # face parallel to it
        corners = pad_footprint_xy(xy, rig.pads[i], rig.depth_axis_xy(i))
        assert np.all(np.abs(corners) <= half + 1e-12), f"{finger.name} hangs off the sheet"
        assert len(ids[i]) >= 1
        # what it holds lies under it (within a cell of its footprint)
        cell = np.array([spec.spacing_x_m, spec.spacing_y_m])
        assert np.all(np.abs(model.particle_q_rest[ids[i], :2] - xy) <= 0.5 * np.abs(corners[2] - corners[0]).max() + cell)
        # the finger comes from outside the sheet, within its joint limits
        assert np.any(np.abs(np.array(finger.base[:2])) > half)
        assert in_joint_limits(finger, rig.home_q[i])
    held = [set(map(int, i)) for i, r in zip(ids, rig.roles) if r == "pinch"] + [set(map(int, rig.jig_particles(model)))]
    assert sum(len(h) for h in held) == len(set().union(*held)), "two grips share a particle"
    assert rig.joint_count == len(rig.home()) == len(rig.joint_names)


@pytest.mark.parametrize("paper, rotated", SHEETS)
def test_the_jig_rig_holds_one_beta_side_and_works_the_other_with_two_fingers(paper, rotated):
    spec = sheet(paper, rotated)
    rig = rig_preset("two-handed-jig", spec)
    model = build_model(spec)
    jig = rig.jig_particles(model)
    assert len(jig) >= 4 and np.all(model.particle_q_rest[jig, 0] < -0.5 * spec.size_x_m + 2 * spec.spacing_x_m)
    assert len(rig.fingers) == 2 and rig.roles == ("pinch", "pinch") and rig.arm is None
    xs = [xy[0] for xy in rig.grasp_xy]
    assert min(xs) > 0 and xs[0] > xs[1]  # both on the far side: one at the edge, one further in
    assert rig.joint_count == 4  # the paper's Joint [0]–[3]


@pytest.mark.parametrize("paper, rotated", SHEETS)
def test_the_two_handed_rig_is_a_mirror_image(paper, rotated):
    rig = rig_preset("two-handed", sheet(paper, rotated))
    assert len(rig.fingers) == 4 and not rig.jig
    left, right = np.array(rig.grasp_xy[:2]), np.array(rig.grasp_xy[2:])
    np.testing.assert_allclose(left * [-1, 1], right)
    for a, b in zip(rig.fingers[:2], rig.fingers[2:]):
        np.testing.assert_allclose(np.array(a.base) * [-1, 1, 1], b.base)


def test_the_one_handed_rig_pinches_the_corners_pushes_the_middle_and_swings():
    spec = paper_preset("A4")
    rig = rig_preset("one-handed", spec)
    assert rig.roles == ("pinch", "push", "pinch") and rig.sync == ((0, 2),)
    assert rig.home_q[0] == rig.home_q[2]
    grip_y = rig.grasp_xy[0][1]
    assert grip_y - rig.arm.pivot[1] == pytest.approx(0.25, abs=0.015)  # pivot ≈ 0.25 m behind the grip
    assert rig.pad_pose(None, 1).normal[2] == pytest.approx(1.0)  # the middle pad faces up, under the sheet
    q = rig.home()
    q[rig.arm_index] = 0.3
    for i in range(3):
        assert rig.pad_pose(q, i).translation[2] > 0.05  # the swing lifts the whole hand
    # First and third fingers given the same joints move the same way.
    q[rig.finger_slice(0)] += [0.1, -0.2]
    q[rig.finger_slice(2)] += [0.1, -0.2]
    d0 = rig.pad_pose(q, 0).translation - rig.pad_pose(rig.home(), 0).translation
    d2 = rig.pad_pose(q, 2).translation - rig.pad_pose(rig.home(), 2).translation
    assert np.linalg.norm(d0 - d2) < 1e-12


def test_ik_through_the_rig_returns_home_and_reaches_targets_with_the_arm_swung():
    rig = rig_preset("one-handed")
    for i in range(3):
        np.testing.assert_allclose(rig.finger_ik(i, rig.pad_pose(None, i).translation), rig.home_q[i], atol=1e-9)
    q = rig.home()
    q[rig.arm_index] = -0.4
    up = rig.pad_pose(q, 1).translation + rig.hand_pose(q).apply_vector([0.0, 0.0, 0.01])
    qf = rig.finger_ik(1, up, q)
    np.testing.assert_allclose(fingertip(rig.fingers[1], qf, rig.hand_pose(q)), up, atol=1e-9)


def test_a_rig_refuses_a_sheet_it_was_not_laid_out_for():
    rig = rig_preset("two-handed", paper_preset("A4"))
    with pytest.raises(InvalidParameter, match="laid out for"):
        rig.pad_particles(build_model(paper_preset("A5")))


def test_the_rig_servo_moves_every_joint_in_realistic_time():
    rig = rig_preset("one-handed")
    servo = rig.servo()
    np.testing.assert_allclose(servo.q, rig.home())
    target = rig.home() + np.where(rig.home() > 0, -0.3, 0.3)  # 0.3 rad toward the middle of the range
    for _ in range(50):
        servo.step(target)
    assert np.all(np.abs(servo.q - rig.home()) > 0.1)  # all moving
    assert np.all(np.abs(servo.q - target) > 1e-3)  # none there yet after 50 ms
    for _ in range(450):
        servo.step(target)
    np.testing.assert_allclose(servo.q, target, atol=2e-3)


@pytest.mark.parametrize("name", RIG_PRESETS)
def test_finger_points_are_the_two_links_ending_at_each_pad(name):
    rig = rig_preset(name, paper_preset("A4"))
    q = rig.home() + 0.1
    points = rig.finger_points(q)
    assert points.shape == (len(rig.fingers), 3, 3)
    for i, (finger, pose) in enumerate(zip(rig.fingers, rig.pad_poses(q))):
        base, elbow, tip = points[i]
        np.testing.assert_allclose(tip, pose.translation, atol=1e-12)
        l1, l2 = finger.link_lengths_m
        assert np.linalg.norm(elbow - base) == pytest.approx(l1) and np.linalg.norm(tip - elbow) == pytest.approx(l2)
