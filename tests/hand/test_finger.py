"""Two-link fingers: the fingertip goes where IK says, IK refuses what the finger cannot do."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from paperviz.errors import InvalidParameter
from paperviz.hand.finger import (
    HIGH_SPEED_FINGER,
    FingerSpec,
    Pose,
    fingertip,
    fingertip_frame,
    fingertip_jacobian,
    high_speed_finger,
    pad_normal,
    solve_ik,
)

FINGER = high_speed_finger("index", (0.10, -0.20, 0.05), (0.0, 1.0, 0.0))
LO0, HI0 = FINGER.joint_limits_rad[0]
LO1, HI1 = FINGER.joint_limits_rad[1]


@settings(max_examples=200, deadline=None)
@given(
    q0=st.floats(LO0, HI0),
    q1=st.floats(LO1, HI1).filter(lambda a: abs(a) > 1e-3),
    swing=st.floats(-1.0, 1.0),
)
def test_fingertip_reaches_the_ik_target_within_a_tenth_of_a_millimetre(q0, q1, swing):
    hand = Pose.about_axis((0.0, -0.45, 0.0), (1.0, 0.0, 0.0), swing)
    target = fingertip(FINGER, (q0, q1), hand)
    q = solve_ik(FINGER, target, elbow=1 if q1 > 0 else -1, hand=hand)
    assert np.linalg.norm(fingertip(FINGER, q, hand) - target) < 1e-4
    np.testing.assert_allclose(q, (q0, q1), atol=1e-6)


def test_both_elbows_reach_the_same_point_bending_opposite_ways():
    target = fingertip(FINGER, (-0.6, 0.9))
    up, down = solve_ik(FINGER, target, elbow=1), solve_ik(FINGER, target, elbow=-1)
    assert up[1] > 0 > down[1]
    for q in (up, down):
        assert np.linalg.norm(fingertip(FINGER, q) - target) < 1e-9


def test_ik_refuses_targets_out_of_reach():
    base = np.array(FINGER.base)
    ahead = np.array(FINGER.forward)
    l1, l2 = FINGER.link_lengths_m
    with pytest.raises(InvalidParameter, match="out of reach") as too_far:
        solve_ik(FINGER, base + 1.01 * (l1 + l2) * ahead)
    assert too_far.value.name == "target" and "70.0 mm" in str(too_far.value)
    with pytest.raises(InvalidParameter, match="out of reach"):
        solve_ik(FINGER, base + 0.5 * abs(l1 - l2) * ahead)


def test_ik_refuses_targets_beyond_the_joint_limits_and_names_the_joint():
    # 20 mm from the base needs joint 1 bent ≈ 150°, past its ±90°.
    target = np.array(FINGER.base) + 0.02 * np.array(FINGER.forward)
    with pytest.raises(InvalidParameter, match=r"joint 1 would be .* beyond its limits"):
        solve_ik(FINGER, target)
    # Straight up and over behind the base needs joint 0 past +90°.
    behind = np.array(FINGER.base) + np.array([0.0, -0.03, 0.05])
    with pytest.raises(InvalidParameter, match=r"joint 0 would be"):
        solve_ik(FINGER, behind, elbow=-1)


def test_ik_refuses_targets_off_the_finger_plane():
    target = fingertip(FINGER, (-0.5, 0.5)) + np.array([0.002, 0.0, 0.0])
    with pytest.raises(InvalidParameter, match="2.000 mm off"):
        solve_ik(FINGER, target)


def test_pad_frame_is_a_rotation_with_the_normal_across_the_distal_link():
    for q in [(0.0, 0.0), (-1.0, 1.0), (0.4, -1.2)]:
        frame = fingertip_frame(FINGER, q)
        r = frame.rotation
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)
        phi = q[0] + q[1]
        link = math.cos(phi) * np.array(FINGER.forward) + math.sin(phi) * np.array([0, 0, 1.0])
        np.testing.assert_allclose(r[:, 0], link, atol=1e-12)
        assert abs(frame.normal @ FINGER.axis) < 1e-12  # in the finger's plane
        np.testing.assert_allclose(frame.translation, fingertip(FINGER, q))


def test_a_level_distal_link_holds_its_pad_parallel_to_the_sheet():
    up = high_speed_finger("up", (0, 0, 0), (1, 0, 0), pad_side=1)
    down = up.with_(name="down", pad_side=-1)
    np.testing.assert_allclose(pad_normal(up, (-0.5, 0.5)), [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(pad_normal(down, (-0.5, 0.5)), [0, 0, -1], atol=1e-12)


def test_jacobian_matches_finite_differences():
    q = np.array([-0.3, 0.8])
    hand = Pose.about_axis((0, 0, 0), (0, 1, 0), 0.2)
    jac = fingertip_jacobian(FINGER, q, hand)
    eps = 1e-7
    for j in range(2):
        dq = np.zeros(2)
        dq[j] = eps
        numeric = (fingertip(FINGER, q + dq, hand) - fingertip(FINGER, q - dq, hand)) / (2 * eps)
        np.testing.assert_allclose(jac[:, j], numeric, atol=1e-8)


def test_high_speed_figures_turn_half_a_circle_in_a_tenth_of_a_second():
    speed = np.array(HIGH_SPEED_FINGER["max_speed_rad_s"])
    np.testing.assert_allclose(math.pi / speed, 0.1)
    assert 0.03 <= min(FINGER.link_lengths_m) and max(FINGER.link_lengths_m) <= 0.04
    assert FINGER.reach_m == pytest.approx((0.010, 0.070))


@pytest.mark.parametrize(
    "change, field",
    [
        (dict(forward=(0.0, 0.5, 0.5)), "forward"),
        (dict(link_lengths_m=(0.04, 0.0)), "link_lengths_m"),
        (dict(joint_limits_rad=((0.5, -0.5), (-1, 1))), "joint_limits_rad"),
        (dict(max_torque_nm=(1.0, -1.0)), "max_torque_nm"),
        (dict(pad_side=0), "pad_side"),
    ],
)
def test_bad_finger_figures_are_refused(change, field):
    with pytest.raises(InvalidParameter) as err:
        FINGER.with_(**change)
    assert err.value.name == field


def test_forward_is_normalised_and_the_spec_is_plain_data():
    f = FingerSpec(name="f", base=(0, 0, 0), forward=(0, 3, 0), **HIGH_SPEED_FINGER)  # type: ignore[arg-type]
    assert f.forward == (0.0, 1.0, 0.0)
    assert f == f.with_() and hash(f) == hash(f.with_())


def _frame_numpy(spec, q, hand):
    # fingertip_frame as plain numpy (how it was first written): the fast path must match it.
    q0, q1 = float(q[0]), float(q[1])
    f = np.asarray(spec.forward)
    z = np.array([0.0, 0.0, 1.0])
    phi = q0 + q1
    depth = math.cos(phi) * f + math.sin(phi) * z
    normal = spec.pad_side * (-math.sin(phi) * f + math.cos(phi) * z)
    l1, l2 = spec.link_lengths_m
    tip = (np.asarray(spec.base) + (l1 * math.cos(q0) + l2 * math.cos(phi)) * f
           + (l1 * math.sin(q0) + l2 * math.sin(phi)) * z)
    r = np.column_stack([depth, np.cross(normal, depth), normal])
    return hand.rotation @ r, hand.rotation @ tip + hand.translation


def test_pad_frames_are_exactly_the_numpy_formula():
    rng = np.random.default_rng(3)
    for side in (1, -1):
        spec = high_speed_finger("f", rng.normal(0.0, 0.1, 3), (rng.normal(), rng.normal(), 0.0), pad_side=side)
        for _ in range(50):
            q = rng.uniform(-1.5, 1.5, 2)
            hand = Pose.about_axis(rng.normal(size=3), rng.normal(size=3), float(rng.uniform(-1, 1)))
            for h in (hand, Pose.identity()):
                r, t = _frame_numpy(spec, q, h)
                frame = fingertip_frame(spec, q, h)
                np.testing.assert_array_equal(frame.rotation, r)
                np.testing.assert_array_equal(frame.translation, t)
                assert not frame.rotation.flags.writeable and not frame.translation.flags.writeable


def test_a_pose_refuses_what_is_not_a_rotation():
    for bad in (1.1 * np.eye(3), -np.eye(3), np.full((3, 3), np.nan), np.eye(2)):
        with pytest.raises(InvalidParameter, match="rotation"):
            Pose(bad, np.zeros(3))
    with pytest.raises(InvalidParameter, match="translation"):
        Pose(np.eye(3), [0.0, np.inf, 0.0])
    p = Pose(np.eye(3), [1.0, 2.0, 3.0])
    assert np.array_equal(p.inverse().compose(p).rotation, np.eye(3))
