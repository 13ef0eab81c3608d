"""Joint PD at 1 kHz: moves take the time a real high-speed finger takes, within its limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from paperviz.errors import InvalidParameter
from paperviz.hand.finger import high_speed_finger
from paperviz.hand.pd import FINGER_BANDWIDTH_RAD_S, JointServo, JointSet, PDGains, Trajectory

FINGER = high_speed_finger("f", (0, 0, 0), (1, 0, 0))


def run_step(servo: JointServo, target, seconds: float):
    """Hold a set-point; returns times (K,), q (K, J), qd (K, J), torque (K, J)."""
    n = int(round(seconds / 0.001))
    out = np.empty((n, 3, len(servo.q)))
    for k in range(n):
        servo.step(target)
        out[k] = servo.q, servo.qd, servo.torque_nm
    return (np.arange(n) + 1) * 0.001, out[:, 0], out[:, 1], out[:, 2]


def settle_time(t, q, target, band):
    outside = np.flatnonzero(np.abs(q - target) > band)
    return t[outside[-1] + 1] if len(outside) else t[0]


def test_a_one_radian_step_takes_realistic_time_without_overshoot():
    servo = JointServo.for_finger(FINGER, q0=(-0.5, -0.5))
    target = np.array([0.5, 0.5])
    t, q, qd, _ = run_step(servo, target, 0.4)
    for j in range(2):
        settle = settle_time(t, q[:, j], target[j], 0.02)  # 2 % of the step
        assert 0.05 <= settle <= 0.15, settle
        assert q[9, j] < -0.2  # after 10 ms it has barely started: not instantaneous
        overshoot = (q[:, j].max() - target[j]) / 1.0
        assert overshoot < 0.10
        assert np.all(np.abs(qd[:, j]) <= FINGER.max_speed_rad_s[j] + 1e-12)


def test_a_long_move_runs_at_the_speed_limit_and_never_past_it():
    servo = JointServo.for_finger(FINGER, q0=(-1.4, -1.4))
    target = np.array([1.4, 1.4])
    t, q, qd, _ = run_step(servo, target, 0.4)
    limit = np.array(FINGER.max_speed_rad_s)
    assert np.all(np.abs(qd) <= limit + 1e-12)
    assert np.all(np.abs(qd).max(axis=0) == pytest.approx(limit))  # the PD asks for more; the motor caps it
    # 2.8 rad at ≤ 31.4 rad/s takes at least 89 ms.
    for j in range(2):
        assert settle_time(t, q[:, j], target[j], 0.028) >= 2.8 / limit[j]


def test_torque_saturation_slows_a_heavy_move():
    joints = JointSet.of_finger(FINGER)
    heavy = JointSet(joints.names, 10 * joints.inertia_kg_m2, joints.max_torque_nm, joints.max_speed_rad_s,
                     joints.lower_rad, joints.upper_rad)
    light = JointServo(joints, PDGains.tuned(joints.inertia_kg_m2, FINGER_BANDWIDTH_RAD_S), q0=(0.0, 0.0))
    # Tuned for its own inertia, the heavy joint would follow the same curve if torque were unlimited.
    slow = JointServo(heavy, PDGains.tuned(heavy.inertia_kg_m2, FINGER_BANDWIDTH_RAD_S), q0=(0.0, 0.0))
    target = np.array([1.0, 1.0])
    t, q_light, _, _ = run_step(light, target, 0.5)
    _, q_heavy, qd_heavy, tau_heavy = run_step(slow, target, 0.5)
    assert np.all(np.abs(tau_heavy) <= heavy.max_torque_nm + 1e-12)
    acc = np.abs(np.diff(qd_heavy, axis=0)) / 0.001
    assert np.all(acc <= heavy.max_torque_nm / heavy.inertia_kg_m2 * (1 + 1e-9))
    for j in range(2):
        t_light = t[np.argmax(q_light[:, j] >= 0.9)]
        t_heavy = t[np.argmax(q_heavy[:, j] >= 0.9)]
        # Flat out from rest, 0.9 rad takes √(2θ/a) at the most acceleration a = τ_max/I.
        bang_bang = math.sqrt(2 * 0.9 * heavy.inertia_kg_m2[j] / heavy.max_torque_nm[j])
        assert t_heavy > 1.5 * t_light
        assert t_heavy >= bang_bang


def test_the_joint_stops_hold():
    servo = JointServo.for_finger(FINGER, q0=(0.0, 0.0))
    _, q, _, _ = run_step(servo, (5.0, -5.0), 0.3)
    lo = [a for a, _ in FINGER.joint_limits_rad]
    hi = [b for _, b in FINGER.joint_limits_rad]
    assert np.all(q <= np.array(hi) + 1e-12) and np.all(q >= np.array(lo) - 1e-12)
    np.testing.assert_allclose(q[-1], (hi[0], lo[1]), atol=1e-4)


def test_a_long_step_is_the_same_as_one_millisecond_steps():
    a = JointServo.for_finger(FINGER, q0=(0.0, 0.0))
    b = JointServo.for_finger(FINGER, q0=(0.0, 0.0))
    a.step((1.0, -0.5), dt=0.005)
    for _ in range(5):
        b.step((1.0, -0.5))
    np.testing.assert_allclose(a.q, b.q)
    assert a.time_s == pytest.approx(b.time_s)


def test_velocity_feed_forward_tracks_a_ramp_without_lag():
    traj = Trajectory(np.array([0.0, 0.05, 0.15]), np.array([[0.0, 0.0], [0.0, 0.0], [1.0, -1.0]]))
    plain = JointServo.for_finger(FINGER, q0=(0.0, 0.0))
    fed = JointServo.for_finger(FINGER, q0=(0.0, 0.0))
    lag_plain, lag_fed = 0.0, 0.0
    for k in range(150):
        t = (k + 1) * 0.001
        plain.step(traj.at(t))
        fed.step(traj.at(t), qd_target=traj.velocity(t))
        if t >= 0.1:
            lag_plain = max(lag_plain, abs(traj.at(t)[0] - plain.q[0]))
            lag_fed = max(lag_fed, abs(traj.at(t)[0] - fed.q[0]))
    assert lag_fed < 0.3 * lag_plain
    assert lag_fed < 0.02


def test_trajectory_is_piecewise_linear_and_holds_its_ends():
    traj = Trajectory.hold((0.0, 1.0)).then(1.0, (2.0, 1.0)).then(3.0, (2.0, -1.0))
    np.testing.assert_allclose(traj.at(-1.0), (0.0, 1.0))
    np.testing.assert_allclose(traj.at(0.25), (0.5, 1.0))
    np.testing.assert_allclose(traj.at(2.0), (2.0, 0.0))
    np.testing.assert_allclose(traj.at(9.0), (2.0, -1.0))
    np.testing.assert_allclose(traj.velocity(0.5), (2.0, 0.0))
    np.testing.assert_allclose(traj.velocity(2.5), (0.0, -1.0))
    np.testing.assert_allclose(traj.velocity(3.5), (0.0, 0.0))
    assert traj.joint_count == 2 and traj.end_s == 3.0


def test_bad_inputs_are_refused():
    with pytest.raises(InvalidParameter, match="times_s"):
        Trajectory(np.array([0.0, 0.0]), np.zeros((2, 2)))
    with pytest.raises(InvalidParameter, match="q"):
        Trajectory(np.array([0.0, 1.0]), np.zeros((3, 2)))
    joints = JointSet.of_finger(FINGER)
    with pytest.raises(InvalidParameter, match="stable at 1 kHz"):
        JointServo(joints, PDGains(kp=[1e4, 1e4], kd=[0.0, 0.0]))
    servo = JointServo.for_finger(FINGER)
    with pytest.raises(InvalidParameter, match="q_target"):
        servo.step((1.0,))
    with pytest.raises(InvalidParameter, match="dt"):
        servo.step((0.0, 0.0), dt=0.0)
    with pytest.raises(InvalidParameter, match="q0"):
        JointServo.for_finger(FINGER, q0=(3.0, 0.0))


def test_the_servo_kernel_does_exactly_what_the_numpy_servo_does():
    rng = np.random.default_rng(7)
    joints = JointSet.of_finger(FINGER)
    heavy = JointSet(joints.names, 10 * joints.inertia_kg_m2, joints.max_torque_nm, joints.max_speed_rad_s,
                     joints.lower_rad, joints.upper_rad)
    for js in (joints, heavy):
        gains = PDGains.tuned(js.inertia_kg_m2, FINGER_BANDWIDTH_RAD_S)
        q0 = rng.uniform(-1.4, 1.4, 2)
        fast, slow = JointServo(js, gains, q0), JointServo(js, gains, q0)
        for k in range(400):
            if k % 40 == 0:  # set-points past the stops, speeds past the limits, long steps
                target = rng.uniform(-2.5, 2.5, 2)
            vel = rng.normal(0.0, 20.0, 2) if k % 3 else None
            dt = (0.001, 0.0025, 0.0004)[k % 3]
            np.testing.assert_array_equal(fast.step(target, dt, vel), slow.step_reference(target, dt, vel))
            np.testing.assert_array_equal(fast.qd, slow.qd)
            np.testing.assert_array_equal(fast.torque_nm, slow.torque_nm)
            assert fast.time_s == slow.time_s


def test_a_servo_kept_by_someone_is_not_changed_by_the_next_step():
    servo = JointServo.for_finger(FINGER, q0=(0.0, 0.0))
    q, qd = servo.q, servo.qd
    servo.step(np.array([1.0, 1.0]))
    assert np.all(q == 0.0) and np.all(qd == 0.0)
    with pytest.raises(InvalidParameter, match="q_target"):
        servo.step(np.array([np.nan, 0.0]))
