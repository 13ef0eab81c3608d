"""Each what-if preset shows the failure it names, for the reason the seed paper gives."""

from __future__ import annotations

import pytest

from paperviz.sim.what_if import WHAT_IFS, what_if
from paperviz.errors import InvalidParameter
from paperviz.sim.run import run_trial


@pytest.mark.parametrize("preset", WHAT_IFS, ids=lambda w: w.name)
def test_a_what_if_fails_the_way_it_says(preset):
    config = preset.trial_config()
    r = run_trial(config, program=preset.program(config.spec()))
    assert not r.success and r.failure == preset.failure, r.to_dict()
    if preset.failure == "crease":
        assert r.creases and "A" not in r.shape_sequence[-1:]
    else:  # the sheet never ends in A: it stays in (or falls back to) D
        assert r.shape_sequence[-1] == "D", r.shape_sequence
    if preset.name == "lost-marker":
        assert [s.reason for s in r.switches if s.phase == "swing-down"] == ["timeout"]


def test_every_preset_has_a_title_and_an_explanation_and_unknown_names_are_refused():
    assert len({w.name for w in WHAT_IFS}) == len(WHAT_IFS) == 4
    for w in WHAT_IFS:
        assert w.title and len(w.explains) > 40
    with pytest.raises(InvalidParameter, match="skip-flat"):
        what_if("time-travel")
