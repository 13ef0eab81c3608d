"""The hand-and-grip stage: the grip follows the joints, the pads slip past their limit."""

from __future__ import annotations

import numpy as np

from paperviz.sim.config import TrialConfig


def test_the_grip_follows_the_pose_the_joints_reached_not_the_command(assembled):
    hand = assembled(TrialConfig("one-handed", "open-loop", "paper-sim")).hand
    before = hand.held_q
    command = {"pitch_rad": 0.0, "push_m": 0.0}
    jump = {"pitch_rad": -0.5, "push_m": 0.0}
    reached, grip = hand.step(command, jump, 0.0, hand.dt_s)
    assert reached["pitch_rad"] > -0.1  # a PD motor takes its time over a 0.5 rad jump
    assert (grip.t0_s, grip.t1_s) == (0.0, hand.dt_s)
    np.testing.assert_array_equal(grip.positions_from, before)  # from where the hand held the sheet
    np.testing.assert_allclose(grip.positions_to, hand.targets(reached))  # to where the joints went
    np.testing.assert_array_equal(grip.particle_ids, hand.grip.ids)


def test_a_grip_offset_shifts_the_held_particles_along_x(assembled):
    centred = assembled(TrialConfig("one-handed", "open-loop", "paper-sim")).hand
    shifted = assembled(TrialConfig("one-handed", "open-loop", "paper-sim", grip_offset_m=0.004)).hand
    np.testing.assert_allclose(shifted.held_q - centred.held_q, np.tile([0.004, 0.0, 0.0], (len(centred.held_q), 1)),
                               atol=1e-12)


def _overstretched(hand) -> None:
    """The pads pulled 10 cm apart: far past the sponge's friction limit."""
    q = hand.held_q.copy()
    n = hand.grip.n_left
    away = q[n:].mean(axis=0) - q[:n].mean(axis=0)
    q[n:] += 0.1 * away / np.linalg.norm(away)
    hand.held_q = q


def test_overstretched_pads_slip_once_the_right_pad_lets_go_and_the_grip_holds_the_left_only(assembled):
    parts = assembled(TrialConfig("two-handed", "open-loop", "paper-sim"))
    hand, events = parts.hand, parts.events
    n = hand.grip.n_left
    hand.check_slip(0.1)
    assert not hand.slipped and events == []  # at rest the pads hold
    _overstretched(hand)
    hand.check_slip(0.2)
    assert hand.slipped
    (slip,) = events
    assert slip.kind == "slip" and slip.time_s == 0.2 and slip.detail["pad"] == "right"
    assert slip.detail["force_n"] > slip.detail["limit_n"]
    command = parts.runner.targets(0.2)
    _, grip = hand.step(command, command, 0.2, 0.2 + hand.dt_s)
    np.testing.assert_array_equal(grip.particle_ids, hand.grip.ids[:n])
    assert grip.positions_from.shape == grip.positions_to.shape == (n, 3)
    hand.check_slip(0.3)
    assert len(events) == 1  # a pad slips once


def test_a_fork_moves_on_by_itself(assembled):
    parts = assembled(TrialConfig("two-handed", "open-loop", "paper-sim"))
    hand = parts.hand
    q, held = hand.drive.q, hand.held_q.copy()
    fork = hand.fork()
    command = parts.runner.targets(0.0)
    pulled = {**command, "lift_m": command.get("lift_m", 0.0) + 0.02}
    for i in range(20):
        fork.step(command, pulled, i * fork.dt_s, (i + 1) * fork.dt_s)
    _overstretched(fork)
    fork.check_slip(0.1)  # a fork checks no slip
    assert not np.allclose(fork.drive.q, q)
    np.testing.assert_array_equal(hand.drive.q, q)
    np.testing.assert_array_equal(hand.held_q, held)
    assert parts.events == [] and not hand.slipped and not fork.slipped
