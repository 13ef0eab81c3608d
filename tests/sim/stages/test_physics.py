"""The physics stage: the sheet stepped in place under one step's grip."""

from __future__ import annotations

import numpy as np

from paperviz.paper.model import build_model
from paperviz.paper.pinned import GripControl, Keyframes, StepGrip
from paperviz.paper.spec import paper_preset
from paperviz.paper.state import SheetState
from paperviz.sim.stages.physics import PhysicsStage


def _sheet_held_by_one_edge():
    model = build_model(paper_preset("paper-sim", bending_model="physical", iterations=1, substeps=0))
    ids = model.edge_alpha(0)
    held = model.particle_q_rest[ids]
    ids = GripControl(ids, Keyframes(np.zeros(1), held[None])).particle_ids
    return model, ids, held


def test_a_sheet_held_by_one_edge_sags_step_by_step_while_the_grip_keeps_its_edge():
    model, ids, held = _sheet_held_by_one_edge()
    state = SheetState.rest(model)
    physics = PhysicsStage(model, state)
    for _ in range(50):
        t0 = state.time_s
        physics.step(StepGrip(ids, t0, t0 + physics.dt_s, held, held))
    assert state.step == 50 and abs(state.time_s - 50 * model.spec.dt_s) < 1e-12
    free = np.setdiff1d(np.arange(model.particle_count), ids)
    assert state.particle_q[free, 2].mean() < -1e-4  # gravity pulls the free sheet down
    np.testing.assert_allclose(state.particle_q[ids], held, atol=1e-12)
    assert len(physics.past_q) == 0  # no exposure: no positions kept, no copies each step


def test_an_exposure_keeps_the_positions_it_reaches_back_over_newest_first():
    model, ids, held = _sheet_held_by_one_edge()
    state = SheetState.rest(model)
    physics = PhysicsStage(model, state, exposure_s=2 * model.spec.dt_s)
    seen = [state.particle_q.copy()]
    for _ in range(5):
        physics.step(StepGrip(ids, state.time_s, state.time_s + physics.dt_s, held, held))
        seen.append(state.particle_q.copy())
    past = list(physics.past_q)
    assert len(past) == 3  # the present and the two steps the 2 ms exposure reaches back to
    for kept, then in zip(past, reversed(seen)):
        np.testing.assert_array_equal(kept, then)
    assert not any(np.shares_memory(p, state.particle_q) for p in past)
