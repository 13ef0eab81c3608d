"""Every paper a list offers succeeds with the default settings, or the page can say before
Run why it will not (paperviz.sim.limits)."""

from __future__ import annotations

import pytest

from paperviz.control.operations import SCENARIOS
from paperviz.sim.config import TrialConfig
from paperviz.sim.limits import KNOWN_FAILURES, known_failure
from paperviz.sim.options import PAPERS, choices
from paperviz.sim.run import run_trial


@pytest.mark.parametrize("paper", PAPERS)
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_a_default_trial_succeeds_unless_its_known_failure_says_why(scenario, paper):
    r = run_trial(TrialConfig(scenario, "vision", paper))
    why = known_failure(scenario, paper)
    assert r.success == (why is None), (r.failure, r.note, r.shape_sequence)


def test_a_list_offers_a_real_size_first_and_each_known_failure_names_what_to_do():
    assert choices("paper") == PAPERS and PAPERS[0] == "A4" and PAPERS[-1] == "paper-sim"
    for (scenario, paper), why in KNOWN_FAILURES.items():
        assert scenario in SCENARIOS and paper in PAPERS and "Use " in why
    assert known_failure("two-handed", "paper-sim") is None
