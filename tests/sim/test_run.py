"""A trial made with what its mode needs: the predictive mode is given its predictor."""

from __future__ import annotations

import pytest

from paperviz.errors import InvalidParameter
from paperviz.sim.config import TrialConfig
from paperviz.sim.run import make_trial
from paperviz.sim.template import marker_template
from paperviz.sim.trial import Trial
from paperviz.vision.predictor import MarkerPredictor


def test_a_predictive_trial_needs_its_predictor_and_the_others_take_none():
    predictive = TrialConfig("one-handed", "predictive", "paper-sim")
    with pytest.raises(InvalidParameter, match="make_trial"):
        Trial(predictive)
    with pytest.raises(InvalidParameter, match="predictor"):
        Trial(TrialConfig("one-handed", "vision", "paper-sim"), predictor=MarkerPredictor(marker_template(predictive)))


def test_make_trial_gives_the_predictive_mode_the_template_of_the_nominal_sheet_on_the_same_program():
    trial = make_trial(TrialConfig("one-handed", "predictive", "paper-sim", seed=4, noise_sigma=2.0))
    predictor = trial.parts.vision.predictor
    assert predictor is not None
    assert predictor.template is marker_template(TrialConfig("one-handed", "predictive", "paper-sim"))  # nominal
    assert set(predictor.template.phases) <= {p.name for p in trial.program.phases}
    assert make_trial(TrialConfig("one-handed", "vision", "paper-sim")).parts.vision.predictor is None
