"""The solver: fast path against the reference, how a held or free sheet moves, divergence."""

from __future__ import annotations

import numpy as np
import pytest

from paperviz.errors import InvalidParameter, SimulationDiverged
from paperviz.paper import GripControl, Keyframes, SheetState
from paperviz.paper.solver import step

G = 9.81


def run(model, control, steps, state=None, backend="numba"):
    state = SheetState.rest(model) if state is None else state
    for _ in range(steps):
        step(model, state, state, control, backend=backend)
    return state


def moving_grip(model) -> GripControl:
    """The α edge at y min lifted and swung over 20 ms, then held."""
    ids = model.edge_alpha(0)
    rest = model.particle_q_rest[ids]
    positions = np.stack([rest, rest + [0.0, 0.01, 0.02], rest + [0.005, 0.03, 0.0]])
    return GripControl(ids, Keyframes(np.array([0.0, 0.01, 0.02]), positions))


def test_numba_matches_numpy_reference(model):
    control = moving_grip(model)
    fast = run(model, control, 20)
    slow = run(model, control, 20, backend="numpy")
    assert np.max(np.abs(fast.particle_q - model.particle_q_rest)) > 0.01  # it did move
    assert np.max(np.abs(fast.particle_q - slow.particle_q)) < 1e-9
    assert np.max(np.abs(fast.particle_qd - slow.particle_qd)) < 1e-6
    assert fast.step == slow.step == 20


def test_step_into_another_state_leaves_the_input_alone(physical_model, edge_grip):
    state_in = SheetState.rest(physical_model)
    state_out = SheetState.rest(physical_model)
    step(physical_model, state_in, state_out, edge_grip(physical_model))
    np.testing.assert_array_equal(state_in.particle_q, physical_model.particle_q_rest)
    assert state_in.step == 0 and state_out.step == 1
    assert state_out.time_s == pytest.approx(physical_model.spec.dt_s)
    assert np.all(state_out.particle_q[:, 2] <= 0.0)


def test_sheet_held_by_one_edge_falls_and_does_not_stretch(model, edge_grip):
    control = edge_grip(model)
    far = model.edge_alpha(1)
    a, b = model.distance_ids[:, 0], model.distance_ids[:, 1]
    grid_edge = np.isclose(model.distance_rest_len, model.spec.spacing_x_m)
    state = SheetState.rest(model)
    heights, worst_strain = [0.0], 0.0
    for _ in range(4):
        run(model, control, 50, state)
        heights.append(state.particle_q[far, 2].mean())
        length = np.linalg.norm(state.particle_q[a] - state.particle_q[b], axis=1)
        strain = np.abs(length / model.distance_rest_len - 1.0)
        worst_strain = max(worst_strain, float(np.max(strain[grid_edge])))
    assert np.all(np.diff(heights) < 0), heights
    assert heights[-1] < -0.05  # 18 cm of paper is far from stiff enough to stay flat
    if model.spec.bending_model == "physical":
        assert worst_strain < 0.01


def test_gripped_particles_follow_their_trajectory(model):
    control = moving_grip(model)
    state = SheetState.rest(model)
    for _ in range(30):
        step(model, state, state, control)
        np.testing.assert_allclose(state.particle_q[control.particle_ids], control.targets(state.time_s), rtol=0, atol=1e-12)


@pytest.mark.parametrize("array", ["particle_q", "particle_qd"])
def test_nan_in_state_raises_with_the_step_number(model, edge_grip, array):
    control = edge_grip(model)
    state = run(model, control, 10)
    getattr(state, array)[model.index(6, -1), 2] = np.nan
    with pytest.raises(SimulationDiverged) as err:
        step(model, state, state, control)
    assert err.value.step == 11
    assert "step 11" in str(err.value)
    assert "not finite" in str(err.value)


def test_absurd_velocity_raises(model, edge_grip):
    control = edge_grip(model)
    state = run(model, control, 10)
    state.particle_qd[model.index(6, -1)] = [0.0, 0.0, 1e6]
    with pytest.raises(SimulationDiverged) as err:
        step(model, state, state, control)
    assert "step 11" in str(err.value)


def test_unknown_backend_is_refused(faithful_model, edge_grip):
    state = SheetState.rest(faithful_model)
    with pytest.raises(InvalidParameter) as err:
        step(faithful_model, state, state, edge_grip(faithful_model), backend="bogus")  # type: ignore[arg-type]
    assert "backend" in str(err.value) and "'numba' or 'numpy'" in str(err.value)


def centre_of_mass_vz(model, state) -> float:
    m = model.particle_mass
    return float(m @ state.particle_qd[:, 2] / m.sum())


def test_free_sheet_falls_at_g_then_at_the_whole_sheet_terminal_speed(model):
    spec = model.spec
    free = GripControl.free()
    state = run(model, free, 2)
    initial_acceleration = -centre_of_mass_vz(model, state) / state.time_s
    assert initial_acceleration == pytest.approx(G, rel=0.05)

    # Drag c on the whole sheet of mass M: v∞ = g·M/c ≈ 0.49 m/s (per particle: ≈ 3 mm/s).
    terminal = G / (spec.drag_kg_s / spec.mass_kg)
    assert terminal == pytest.approx(0.49, rel=0.01)
    run(model, free, 498, state)  # 0.5 s, ten time constants M/c
    v_half_s = -centre_of_mass_vz(model, state)
    run(model, free, 300, state)
    v_later = -centre_of_mass_vz(model, state)
    assert v_half_s == pytest.approx(terminal, rel=0.10)
    assert v_later == pytest.approx(v_half_s, rel=0.01)  # no longer speeding up
    # Falling flat, it stays flat.
    assert np.ptp(state.particle_q[:, 2]) < 1e-6


def test_a_state_from_another_model_is_refused_not_run(physical_model, edge_grip):
    from paperviz.paper import build_model, paper_preset

    other = build_model(paper_preset("paper-sim", nx=25, ny=25))
    state = SheetState.rest(other)
    with pytest.raises(InvalidParameter, match="state.particle_q"):
        step(physical_model, state, state, edge_grip(physical_model))


def test_grip_ids_outside_the_sheet_are_refused(physical_model):
    n = physical_model.particle_count
    ids = np.array([0, n + 5], dtype=np.int32)
    control = GripControl(ids, Keyframes(np.zeros(1), np.zeros((1, 2, 3))))
    state = SheetState.rest(physical_model)
    with pytest.raises(InvalidParameter, match="particle_ids"):
        step(physical_model, state, state, control)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_a_hinge_with_no_stiffness_is_skipped_not_a_crash(physical_model, edge_grip, backend):
    state = SheetState.rest(physical_model)
    state.hinge_stiffness[:10] = 0.0
    run(physical_model, edge_grip(physical_model), 5, state=state, backend=backend)
    assert np.all(np.isfinite(state.particle_q))


def test_the_batched_kernel_matches_the_scalar_one_with_creases_weak_hinges_and_iterations(physical_model):
    """The vectorised colour batches are step_kernel's algorithm: the same sheet to rounding."""
    from paperviz.paper import paper_preset, build_model

    rng = np.random.default_rng(5)
    for model in (physical_model, build_model(paper_preset("A4", iterations=3, substeps=2))):
        assert model.solve_hinges and not model.rigid_distances
        fast, slow = SheetState.rest(model), SheetState.rest(model)
        bumps = rng.normal(0.0, 1e-3, model.particle_count)
        for s in (fast, slow):
            s.particle_q[:, 2] += bumps
        h = len(model.hinge_ids)
        for s in (fast, slow):
            s.hinge_rest_angle[: h // 3] = 0.6  # creased: folded at rest
            s.hinge_stiffness[h // 3: h // 3 + 7] = 0.0  # no stiffness: skipped
        control = moving_grip(model)
        for k in range(30):
            if k == 12:  # a crease forms mid-run: the kernel's kept constants must follow
                for s in (fast, slow):
                    s.hinge_rest_angle[h // 2: h // 2 + 5] += 0.3
                    s.hinge_stiffness[h // 2: h // 2 + 5] *= 0.1
            if k == 20:  # half the grip lets go
                ids = control.particle_ids[: len(control.particle_ids) // 2]
                control = GripControl(ids, Keyframes(np.zeros(1), model.particle_q_rest[ids][None]))
            step(model, fast, fast, control)
            step(model, slow, slow, control, backend="numba-scalar")
        assert np.max(np.abs(fast.particle_q - model.particle_q_rest)) > 0.01  # it did move
        assert np.max(np.abs(fast.particle_q - slow.particle_q)) < 1e-11
        assert np.max(np.abs(fast.particle_qd - slow.particle_qd)) < 1e-8


def test_the_polynomial_arctangent_is_within_two_ulp_everywhere():
    import math

    from paperviz.paper.kernels import atan2_poly

    rng = np.random.default_rng(0)
    ys = np.concatenate([rng.normal(size=20000), rng.normal(size=2000) * 1e-9, [0.0, -0.0, 1.0, -1.0]])
    xs = np.concatenate([rng.normal(size=20000), np.abs(rng.normal(size=2000)), [1.0, -1.0, 0.0, 0.0]])
    for y, x in zip(ys, xs):
        ref = math.atan2(y, x)
        assert abs(atan2_poly(y, x) - ref) <= 2 * np.spacing(abs(ref)) + 1e-300, (y, x)


def test_the_vector_ir_projections_match_their_numba_reference():
    """The batched kernel projects through explicit <8 x double> IR; the numba loops are the
    readable statement of the same arithmetic (bar where the fused multiply–adds fall)."""
    import numba

    from paperviz.paper import kernels as k

    @numba.njit
    def ir(g, cst, lam, dq_h, dq_d, n):
        for j0 in range(0, n, k.LANES):
            k._hinge_lanes(g, cst, lam, 0, 0, j0, dq_h, True)
            k._distance_lanes(g, cst, lam, 0, 0, j0, dq_d, True)

    rng = np.random.default_rng(2)
    b = k.BATCH
    g = rng.normal(0.0, 0.01, k.G_ROWS * b)
    g[6 * b: 9 * b] += 0.005  # wings off the edge
    cst = np.abs(rng.normal(1.0, 0.5, k.H_ROWS * b))
    cst[k.H_REST * b: (k.H_REST + 1) * b] = rng.uniform(-1.0, 1.0, b)
    cst[k.H_ACTIVE * b: k.H_ACTIVE * b + 5] = 0.0  # a few with no stiffness
    lam = rng.normal(0.0, 1e-3, b)
    want_h, want_d = np.zeros(k.DQ_ROWS * b), np.zeros(k.DQ_ROWS * b)
    k._project_hinges(g, cst, lam, 0, 0, b, want_h, True)
    k._project_distances(g, cst, lam, 0, 0, b, want_d, True)
    got_h, got_d = np.zeros(k.DQ_ROWS * b), np.zeros(k.DQ_ROWS * b)
    ir(g, cst, lam, got_h, got_d, b)
    np.testing.assert_allclose(got_h, want_h, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(got_d[: 7 * b], want_d[: 7 * b], rtol=1e-12, atol=1e-18)
    assert np.all(got_h[: 5] == 0.0)  # the ones with no stiffness do not move
