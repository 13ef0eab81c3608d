"""MarkerPredictor on a synthetic template: four dots on an arc whose bend runs from curved
to straight and on, as an edge's does in a swing."""

from __future__ import annotations

import numpy as np
import pytest

from paperviz.vision.predictor import MAX_PREDICT_S, MarkerPredictor, MarkerTemplate, PhaseTemplate

FRAME_S = 0.002


def arc(bend: float, centre=(400.0, 300.0), length: float = 150.0) -> np.ndarray:
    """(4, 2) px: 4 dots spread over `length` px of an arc turning by `bend` rad."""
    s = np.linspace(-0.5, 0.5, 4) * length
    if abs(bend) < 1e-9:
        return np.stack([centre[0] + s, np.full(4, centre[1])], axis=1)
    r = length / bend
    return np.stack([centre[0] + r * np.sin(s / r), centre[1] + r * (1 - np.cos(s / r))], axis=1)


def bend_at(tau: float) -> float:
    return 1.2 - 8.0 * tau  # straight at τ = 0.15 s


def template() -> MarkerTemplate:
    tau = np.arange(0.0, 0.3, FRAME_S)
    uv = np.stack([arc(bend_at(t)) for t in tau])[:, None]  # (K, 1 edge, 4, 2)
    return MarkerTemplate(("beta",), {"swing": PhaseTemplate(tau, uv)})


def real(t: float, pace: float = 1.15, shift=(6.0, -4.0)) -> np.ndarray:
    """The real sheet: 15 % ahead of the model, seen 6 px right and 4 px up."""
    return arc(bend_at(pace * t)) + np.asarray(shift)


def test_a_hidden_dot_is_put_where_the_shape_of_the_seen_ones_says():
    p = MarkerPredictor(template())
    p.begin_phase("swing", 0.0)
    found = np.ones(4, bool)
    for k in range(20):  # all four seen: the match and the offsets are learnt
        assert p.update(0, k * FRAME_S, real(k * FRAME_S), found) is None
    hidden = np.array([True, False, True, True])
    errors = []
    for k in range(20, 90):  # hidden through the straight moment (τ_real = 0.13 s)
        t = k * FRAME_S
        truth = real(t)
        seen = np.where(hidden[:, None], truth, np.nan)
        guess = p.update(0, t, seen, hidden)
        assert guess is not None and guess.predicted.tolist() == [False, True, False, False]
        assert np.array_equal(guess.uv[hidden], truth[hidden])  # the seen dots are kept as seen
        errors.append(np.hypot(*(guess.uv[1] - truth[1])))
        assert guess.tau_s == pytest.approx(1.15 * t, abs=0.004)  # it keeps up with the faster sheet
    assert max(errors) < 0.5


def test_nothing_is_predicted_from_one_dot_without_a_match_without_a_template_or_after_too_long():
    p = MarkerPredictor(template())
    one = np.array([True, False, False, False])
    p.begin_phase("swing", 0.0)
    assert p.update(0, 0.0, real(0.0), one) is None  # one dot cannot start a match
    p.begin_phase("swing", 0.0)
    p.update(0, 0.0, real(0.0), np.ones(4, bool))
    going = p.update(0, FRAME_S, real(FRAME_S), one)  # but it goes on with one: the pace gives the time
    assert going is not None and np.hypot(*(going.uv[3] - real(FRAME_S)[3])) < 1.0
    three = np.array([True, True, False, True])
    assert p.update(0, 2 * FRAME_S, real(2 * FRAME_S), three) is not None
    late = 2 * FRAME_S + MAX_PREDICT_S + 0.01
    assert p.update(0, late, real(late), three) is None  # unseen for longer than 0.4 s: lost
    p.begin_phase("no-such-phase", 1.0)
    assert p.update(0, 1.0, real(1.0), three) is None


def test_a_template_must_be_in_time_order():
    with pytest.raises(Exception, match="increasing"):
        PhaseTemplate(np.array([0.0, 0.002, 0.001]), np.zeros((3, 1, 4, 2)))
