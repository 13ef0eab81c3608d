"""The truth stage: the shape at every step, when a straight phase's edge really went straight."""

from __future__ import annotations

import numpy as np
import pytest

from paperviz.sim.config import TrialConfig
from tests.sim.stages.conftest import bend_program, rolled

FPS = 500.0


def test_the_truth_sees_the_flat_sheet_as_c_and_a_rolled_one_as_another_shape(assembled):
    parts = assembled(TrialConfig("one-handed", "vision", "paper-sim"))
    truth, model = parts.truth, parts.setup.model
    c, shape = truth.observe(0.001, model.particle_q_rest.copy())
    assert shape == "C" and abs(c.beta_bend) < 1e-6
    _, rolled_shape = truth.observe(0.002, rolled(model, 0.6))
    assert rolled_shape in ("D", "E")
    assert truth.shapes.last_time_s == 0.002


def test_a_straight_phase_is_watched_until_its_edge_really_goes_straight(assembled):
    parts = assembled(TrialConfig("one-handed", "vision", "paper-sim", fps=FPS), bend_program("beta"))
    truth, runner, model = parts.truth, parts.runner, parts.setup.model
    truth.begin(0.0, runner)
    assert list(truth.watching) == ["bend"] and truth.truth_s == {"bend": None}
    t = 0.0
    for _ in range(10):  # the edge clearly bent for 20 ms …
        t += 1 / FPS
        truth.feed(t, rolled(model, 0.6))
    assert truth.truth_s["bend"] is None and truth.window_s("bend") is None
    for _ in range(5):  # … then straight
        t += 1 / FPS
        truth.feed(t, model.particle_q_rest.copy())
    straight_s = 11 / FPS
    assert truth.truth_s["bend"] == pytest.approx(straight_s) and "bend" not in truth.watching
    ideal = truth.ideal_s["bend"]
    assert ideal is not None and ideal <= straight_s + 1e-12  # the trial's trigger, lead and all
    lo, hi = truth.window_s("bend")
    assert (lo + hi) / 2 == pytest.approx(ideal - straight_s) and hi - lo == pytest.approx(4 / FPS)


def test_a_phase_that_is_not_straight_is_not_watched(assembled):
    parts = assembled(TrialConfig("one-handed", "vision", "paper-sim"), bend_program("beta"))
    runner = parts.runner
    runner.update(0.1, {"beta"})  # on to the hold
    parts.truth.begin(0.1, runner)
    assert parts.truth.watching == {} and parts.truth.truth_s == {}


def test_a_phase_left_before_its_truth_goes_on_as_a_what_if_that_leaves_the_trial_alone(assembled):
    parts = assembled(TrialConfig("one-handed", "vision", "paper-sim"), bend_program("beta", timeout_s=0.1))
    truth, state, hand = parts.truth, parts.physics.state, parts.hand
    truth.begin(0.0, parts.runner)
    q, joints, step = state.particle_q.copy(), hand.drive.q, state.step
    truth.left("bend", state, hand)
    assert "bend" not in truth.watching and "bend" in truth.truth_s  # its moment, or None: never within 0.1 s
    np.testing.assert_array_equal(state.particle_q, q)
    np.testing.assert_array_equal(hand.drive.q, joints)
    assert state.step == step
    truth.left("bend", state, hand)  # no longer watched: nothing to do
