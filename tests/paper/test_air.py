"""The air as a pressure normal to the sheet (an option of PaperSpec: air_drag_coefficient)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from paperviz.paper.pinned import GripControl, Keyframes
from paperviz.paper.kernels import air_load_kernel
from paperviz.paper.model import build_model
from paperviz.paper.reference import air_load_reference
from paperviz.paper.solver import step
from paperviz.paper.spec import AIR_DENSITY_KG_M3, PLATE_DRAG_COEFFICIENT, paper_preset
from paperviz.paper.state import SheetState


def _air_sheet(**changes):
    spec = paper_preset("A5").with_(drag_kg_s=0.0, air_drag_coefficient=PLATE_DRAG_COEFFICIENT, **changes)
    return build_model(spec)


def _free() -> GripControl:
    return GripControl(np.zeros(0, dtype=np.int32), Keyframes(np.zeros(1), np.zeros((1, 0, 3))))


def test_the_kernel_matches_the_numpy_reference_on_a_moving_curved_sheet():
    model = _air_sheet()
    rng = np.random.default_rng(1)
    q = model.particle_q_rest.copy()
    q[:, 2] = 0.05 * np.sin(q[:, 0] * 20.0) + 0.02 * q[:, 1] ** 2
    qd = rng.normal(0.0, 1.5, q.shape)
    a, b = qd.copy(), qd.copy()
    air_load_kernel(q, a, model.nx, model.ny, model.air_k_1_m, 1e-3)
    air_load_reference(q, b, model.nx, model.ny, model.air_k_1_m, 1e-3)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-13)
    assert np.abs(a - qd).max() > 1e-3  # it did slow the sheet


def test_a_flat_sheet_falls_at_the_terminal_speed_of_a_plate():
    """Weight σ·g against ½·ρ·C_d·v²: v = √(2σg / (ρ·C_d)) ≈ 1.04 m/s for 80 g/m² paper (the
    seed's linear drag per area gives 0.25 m/s)."""
    model = _air_sheet()
    state = SheetState.rest(model)
    for _ in range(1500):
        step(model, state, state, _free())
    sigma = model.spec.mass_kg / model.spec.area_m2
    terminal = math.sqrt(2.0 * sigma * model.spec.gravity_m_s2 / (AIR_DENSITY_KG_M3 * PLATE_DRAG_COEFFICIENT))
    assert -state.particle_qd[:, 2].mean() == pytest.approx(terminal, rel=0.02)


def test_it_does_not_slow_a_sheet_moving_along_itself_and_is_off_by_default():
    model = _air_sheet(gravity_m_s2=0.0)
    state = SheetState.rest(model)
    state.particle_qd[:, 0] = 2.0  # edge-on: the air's pressure has no grip on it
    for _ in range(100):
        step(model, state, state, _free())
    assert state.particle_qd[:, 0].mean() == pytest.approx(2.0, rel=1e-6)
    assert build_model(paper_preset("A5")).air_k_1_m == 0.0
