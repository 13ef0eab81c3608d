"""The frozen sheet model: constraint sets, colouring, masses and hinge geometry."""

from __future__ import annotations

import dataclasses
from collections import Counter

import numpy as np
import pytest

from paperviz.paper import build_model, paper_preset
from paperviz.paper.hinge import hinge_angles, hinge_angles_and_gradients


def test_faithful_sheet_has_the_seed_papers_886_distance_constraints(faithful_model):
    assert faithful_model.distance_ids.shape == (886, 2)
    assert faithful_model.rigid_distances
    h = 0.015
    lengths = Counter(np.round(faithful_model.distance_rest_len / h, 6))
    # 13×13: neighbours 2·13·12, both diagonals 2·12², skip-one 2·13·11.
    assert lengths == {1.0: 312, round(np.sqrt(2), 6): 288, 2.0: 286}
    pairs = {tuple(sorted(p)) for p in faithful_model.distance_ids.tolist()}
    assert len(pairs) == 886


def test_physical_sheet_stretch_constraints_are_grid_edges_and_both_diagonals(physical_model):
    assert not physical_model.rigid_distances
    lengths = Counter(np.round(physical_model.distance_rest_len / 0.015, 6))
    assert lengths == {1.0: 312, round(np.sqrt(2), 6): 288}


@pytest.mark.parametrize("ids_name, starts_name", [("distance_ids", "distance_colour_starts"),
                                                   ("hinge_ids", "hinge_colour_starts")])
def test_no_particle_appears_twice_within_a_colour(model, ids_name, starts_name):
    ids, starts = getattr(model, ids_name), getattr(model, starts_name)
    assert starts[0] == 0 and starts[-1] == len(ids)
    assert np.all(np.diff(starts) > 0)
    for c in range(len(starts) - 1):
        touched = ids[starts[c]:starts[c + 1]].ravel()
        assert len(np.unique(touched)) == len(touched), f"colour {c} reuses a particle"


def test_flat_rest_state_has_zero_hinge_angles(model):
    assert len(model.hinge_ids) > 0
    np.testing.assert_allclose(hinge_angles(model.particle_q_rest, model.hinge_ids), 0.0, atol=1e-12)


def test_v_fold_with_wings_up_has_positive_angle_on_the_fold_line_only(faithful_model):
    q = faithful_model.particle_q_rest.copy()
    phi = 0.3
    q[:, 2] = np.abs(q[:, 0]) * np.tan(phi)  # two planes meeting along x = 0, both rising
    theta = hinge_angles(q, faithful_model.hinge_ids)
    on_fold = np.all(np.abs(q[faithful_model.hinge_ids[:, :2], 0]) < 1e-12, axis=1)
    assert on_fold.sum() == 2 * 12  # 12 grid edges, each hinged by both triangulations
    np.testing.assert_allclose(theta[on_fold], 2 * phi, atol=1e-12)
    np.testing.assert_allclose(theta[~on_fold], 0.0, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_hinge_gradient_matches_finite_differences(faithful_model, seed):
    rng = np.random.default_rng(seed)
    h = faithful_model.spec.spacing_x_m
    q = faithful_model.particle_q_rest + rng.normal(scale=[0.1 * h, 0.1 * h, 0.3 * h], size=(faithful_model.particle_count, 3))
    # Each hinge on its own four points, so one perturbation moves one hinge's particle.
    local = q[faithful_model.hinge_ids]  # (H, 4, 3)
    n_hinges = len(local)
    ids = np.arange(4 * n_hinges, dtype=np.int32).reshape(n_hinges, 4)
    theta, grad = hinge_angles_and_gradients(local.reshape(-1, 3), ids)
    assert np.max(np.abs(theta)) > 0.3  # well away from flat
    eps = 1e-7
    numeric = np.empty_like(grad)
    for k in range(4):
        for d in range(3):
            plus, minus = local.copy(), local.copy()
            plus[:, k, d] += eps
            minus[:, k, d] -= eps
            numeric[:, k, d] = (hinge_angles(plus.reshape(-1, 3), ids) - hinge_angles(minus.reshape(-1, 3), ids)) / (2 * eps)
    scale = np.max(np.abs(grad))
    np.testing.assert_allclose(grad, numeric, atol=1e-6 * scale)
    # The gradients sum to zero: bending moves no momentum.
    np.testing.assert_allclose(grad.sum(axis=1), 0.0, atol=1e-9 * scale)


@pytest.mark.parametrize("name", ["paper-sim", "A4", "Letter"])
@pytest.mark.parametrize("bending_model", ["faithful", "physical"])
def test_masses_sum_to_the_sheets_mass(name, bending_model):
    spec = paper_preset(name, bending_model=bending_model)
    model = build_model(spec)
    assert model.particle_mass.shape == (spec.particle_count,)
    assert model.particle_mass.sum() == pytest.approx(spec.mass_kg, rel=1e-12)
    np.testing.assert_allclose(model.particle_inv_mass * model.particle_mass, 1.0)


def test_model_arrays_are_read_only(model):
    arrays = {f.name: getattr(model, f.name) for f in dataclasses.fields(model)}
    arrays = {k: v for k, v in arrays.items() if isinstance(v, np.ndarray)}
    assert {"particle_q_rest", "particle_inv_mass", "distance_ids", "hinge_stiffness"} <= set(arrays)
    for name, a in arrays.items():
        assert not a.flags.writeable, name
    with pytest.raises(ValueError):
        model.particle_q_rest[0, 2] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.substeps = 1  # type: ignore[misc]
