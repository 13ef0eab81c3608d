"""The crease stage: a fold concentrated on one grid line past the threshold is a crease."""

from __future__ import annotations

import numpy as np
import pytest

from paperviz.paper.crease import CreaseMonitor
from paperviz.paper.model import build_model
from paperviz.paper.spec import paper_preset
from paperviz.paper.state import SheetState
from paperviz.sim.stages.creases import CreaseStage


@pytest.fixture(scope="module")
def model():
    return build_model(paper_preset("paper-sim", bending_model="physical", iterations=1, substeps=0))


def folded(model, angle_rad: float, at_ix: int = 6) -> np.ndarray:
    """Rest positions folded sharply along the grid line x = x(at_ix), wings raised."""
    q = model.particle_q_rest.copy()
    x0 = q[model.index(at_ix, 0), 0]
    for side in (-1, 1):
        sel = (q[:, 0] - x0) * side > 0
        d = np.abs(q[sel, 0] - x0)
        q[sel, 0] = x0 + side * d * np.cos(angle_rad / 2)
        q[sel, 2] = d * np.sin(angle_rad / 2)
    return q


def test_a_hinge_folded_past_the_threshold_is_reported_as_a_crease_event_once(model):
    events = []
    stage = CreaseStage(CreaseMonitor(model), events)
    state = SheetState.rest(model)
    state.particle_q[:] = folded(model, 1.6)
    state.step, state.time_s = 120, 0.12
    new = stage.update(state)
    assert new and stage.creased and stage.events == new
    assert [e.kind for e in events] == ["crease"] * len(new)
    x_fold = model.particle_q_rest[model.index(6, 0), 0]
    for e in events:
        assert e.time_s == pytest.approx(0.12) and e.detail["x_m"] == pytest.approx(x_fold)
        assert "crease at" in e.message
    assert state.hinge_creased.any()  # plastic: the state now rests creased there
    assert stage.update(state) == [] and len(events) == len(new)  # a crease is reported once


def test_a_fold_below_the_threshold_is_no_crease(model):
    events = []
    stage = CreaseStage(CreaseMonitor(model), events)
    state = SheetState.rest(model)
    state.particle_q[:] = folded(model, 0.6)  # ≈ 34°, under the ≈ 57° a crease takes
    assert stage.update(state) == [] and events == [] and not stage.creased
