"""Every distance solved together (paperviz.paper.stretch_cg): its edges, one Gauss–Newton step
against a dense solve of the same system, the backends alike, runs that do not depend on what
ran before, and the arched sheet held level without stretching."""

from __future__ import annotations

import numpy as np
import pytest

from paperviz.errors import InvalidParameter
from paperviz.paper.model import build_model
from paperviz.paper.pinned import GripControl, Keyframes
from paperviz.paper.solver import step
from paperviz.paper.spec import CG_SOLVER, LINE_SOLVER, paper_preset
from paperviz.paper.state import SheetState
from paperviz.paper.stretch_cg import NEWTON_SLACK, NEWTON_STEPS, line_table, project_all
from tests.paper.test_stretch import _held_arch  # the same arched sheet, held level


def _edges(table):
    for first, stride, count in table:
        for k in range(count - 1):
            yield int(first + k * stride), int(first + (k + 1) * stride)


def test_the_line_table_is_every_edge_once_with_its_rest_length():
    model = build_model(paper_preset("A5"))
    spec = model.spec
    table, rest = line_table(model.nx, model.ny, spec.spacing_x_m, spec.spacing_y_m)
    edges = [tuple(sorted(e)) for e in _edges(table)]
    assert len(edges) == len(set(edges)) == len(model.distance_ids)
    assert set(edges) == {tuple(sorted(map(int, p))) for p in model.distance_ids}
    lengths = np.repeat(rest, table[:, 2] - 1)
    q = model.particle_q_rest
    np.testing.assert_allclose([np.linalg.norm(q[b] - q[a]) for a, b in _edges(table)], lengths, rtol=1e-12)


def test_one_gauss_newton_step_is_the_dense_solve_of_every_distance_together():
    """(J W Jᵀ + α̃) Δλ = −C, Δx = W Jᵀ Δλ over every edge whose ends are not both held, solved
    densely with numpy: the conjugate gradients, run to a tight tolerance, move every
    particle to the same place."""
    model = build_model(paper_preset("A5"))
    spec = model.spec
    table, rest = line_table(model.nx, model.ny, spec.spacing_x_m, spec.spacing_y_m)
    w = model.particle_inv_mass.copy()
    w[model.edge_alpha(0)] = 0.0
    q = model.particle_q_rest + np.random.default_rng(5).normal(0.0, 2e-4, model.particle_q_rest.shape)
    alpha = 50.0
    pairs = [e for e in _edges(table) if w[e[0]] + w[e[1]] > 0]
    n = len(q)
    jac = np.zeros((len(pairs), 3 * n))
    c = np.zeros(len(pairs))
    rest_of = {e: r for e, r in zip(_edges(table), np.repeat(rest, table[:, 2] - 1))}
    for k, (a, b) in enumerate(pairs):
        d = q[b] - q[a]
        length = np.linalg.norm(d)
        jac[k, 3 * a:3 * a + 3], jac[k, 3 * b:3 * b + 3] = -d / length, d / length
        c[k] = length - rest_of[(a, b)]
    wm = np.repeat(w, 3)
    lam = np.linalg.solve(jac * wm @ jac.T + alpha * np.eye(len(pairs)), -c)
    expected = q + (wm * (jac.T @ lam)).reshape(n, 3)
    got = q.copy()
    edges = int(np.sum(table[:, 2] - 1))
    iterations = project_all(got, w, table, rest, alpha, 1e-12, 5000, 1, np.zeros((11, edges)), np.zeros((n, 3)),
                             np.zeros(edges))
    assert iterations > 5  # it iterated, and converged
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-10)
    np.testing.assert_array_equal(got[model.edge_alpha(0)], q[model.edge_alpha(0)])  # the held stay


def _edge_grip(model):
    grip = model.edge_alpha(0)
    return GripControl(grip, Keyframes(np.zeros(1), model.particle_q_rest[grip][None]))


def test_the_backends_step_alike_and_the_numpy_reference_says_it_has_no_cg():
    model = build_model(paper_preset("A5", **CG_SOLVER))
    control = _edge_grip(model)
    finals = []
    for backend in ("numba", "numba-scalar"):
        state = SheetState.rest(model)
        for _ in range(20):
            step(model, state, state, control, backend=backend)
        finals.append(state.particle_q.copy())
    assert np.abs(finals[0] - model.particle_q_rest).max() > 1e-3  # it did sag
    np.testing.assert_allclose(finals[0], finals[1], rtol=0, atol=1e-12)
    with pytest.raises(InvalidParameter, match="cg"):
        step(model, SheetState.rest(model), SheetState.rest(model), control, backend="numpy")


def test_a_run_does_not_depend_on_what_the_model_stepped_before():
    """The solve starts each substep from the last one's multipliers, each step from none: a
    run repeated on the same model, after another, is the same run."""
    model = build_model(paper_preset("A5", **CG_SOLVER))
    control = _edge_grip(model)

    def run(steps):
        state = SheetState.rest(model)
        for _ in range(steps):
            step(model, state, state, control)
        return state.particle_q.copy()

    first = run(30)
    run(17)  # another run in between leaves its multipliers behind
    np.testing.assert_array_equal(run(30), first)


def test_every_distance_together_holds_the_arched_sheet_as_the_converged_sweeps_do():
    """At its 5 substeps the sheet stretches by under 0.1 % (the line solver at its 10: 0.57 %)
    and stands where the line solver converged at 48 substeps does."""
    tip, strain = _held_arch(**CG_SOLVER)
    reference_tip, reference_strain = _held_arch(**LINE_SOLVER, substeps=48)
    assert strain < 1e-3 and reference_strain < 1e-3, (strain, reference_strain)
    assert abs(tip - reference_tip) < 0.01, (tip, reference_tip)


def _strains(q, table, rest, w):
    lengths = np.repeat(rest, table[:, 2] - 1)
    return np.array([abs(np.linalg.norm(q[b] - q[a]) / length - 1.0)
                     for (a, b), length in zip(_edges(table), lengths) if w[a] + w[b] > 0])


def _turned_and_solved(theta, newton):
    """The A5 sheet held by its α edge and predicted turned about it by theta along the turn's
    tangent (as a substep of the swing's whip predicts an edge turning fast: every edge
    stretched by about theta²/2), then solved with up to `newton` Gauss–Newton steps; the
    largest strain left."""
    model = build_model(paper_preset("A5"))
    spec = model.spec
    table, rest = line_table(model.nx, model.ny, spec.spacing_x_m, spec.spacing_y_m)
    w = model.particle_inv_mass.copy()
    held = model.edge_alpha(0)
    w[held] = 0.0
    edges, n = int(np.sum(table[:, 2] - 1)), model.particle_count
    q = model.particle_q_rest.copy()
    q[:, 2] += theta * (q[:, 1] - q[held, 1].mean())
    project_all(q, w, table, rest, 1e-9, 1e-4, 500, newton, np.zeros((11, edges)), np.zeros((n, 3)), np.zeros(edges))
    return _strains(q, table, rest, w).max()


def test_a_linearisation_too_far_from_the_sheet_is_followed_by_another_gauss_newton_step():
    """Turned by 0.24 rad in a substep (2.8 % stretch predicted), one linearised solve, its
    move capped at MAX_MOVE, leaves 0.6 %: the solver steps again, until no edge is left
    stretched past NEWTON_SLACK × the tolerance."""
    tol = 1e-4
    assert _turned_and_solved(0.24, 1) > 3 * NEWTON_SLACK * tol
    assert _turned_and_solved(0.24, NEWTON_STEPS) <= NEWTON_SLACK * tol


def test_a_further_step_that_makes_the_sheet_worse_is_undone():
    """Turned by 0.28 rad, a second linearisation from where the capped first left the sheet
    overshoots (10 % stretch): it is undone, and the sheet is where one step left it, for the
    next substep to go on from."""
    one = _turned_and_solved(0.28, 1)
    assert 0.0 < one < 0.03
    assert _turned_and_solved(0.28, NEWTON_STEPS) == one
