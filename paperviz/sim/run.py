"""Trials made with what their trigger mode needs: `make_trial(config, program)` builds the
predictive mode's predictor (its template from the nominal sheet's runs, paperviz.sim.template)
and gives it to the `Trial`; `run_trial` runs one to its result.
"""

from __future__ import annotations

from paperviz.control.program import Program
from paperviz.sim.config import TrialConfig
from paperviz.sim.result import TrialResult
from paperviz.sim.template import marker_template
from paperviz.sim.trial import Trial
from paperviz.vision.predictor import MarkerPredictor


def make_trial(config: TrialConfig, program: Program | None = None) -> Trial:
    """A trial of config running program (default: its operation's)."""
    # Predictive mode: hidden dots come from the nominal sheet run along the same program.
    predictor = MarkerPredictor(marker_template(config, program)) if config.trigger == "predictive" else None
    return Trial(config, program, predictor=predictor)


def run_trial(config: TrialConfig, *, program: Program | None = None) -> TrialResult:
    """The result of a trial of config running program (paperviz.recording records one)."""
    return make_trial(config, program).run()
