"""Physical validation: a clamped paper strip drooping under its own weight.

The simulated tip deflection is compared with Euler–Bernoulli (small deflection,
δ = q·L⁴/(8·D) per unit width) and with the elastica (large deflection), solved with
scipy's solve_bvp. The strip is clamped by holding its first two grid columns. A hinge on a grid line stands
for the curvature of the half cells on both its sides; at the clamp only the free half can
bend, so the root hinges are made twice as stiff (the clamp holds the other half).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.integrate import solve_bvp

from paperviz.errors import PaperVizError
from paperviz.paper.pinned import GripControl, Keyframes
from paperviz.paper.model import build_model
from paperviz.paper.solver import step
from paperviz.paper.spec import PaperSpec, custom_paper
from paperviz.paper.state import SheetState

STRIP_WIDTH_M = 0.02
SETTLE_S = 2.0


@dataclass(frozen=True)
class ValidationCase:
    """One comparison of a simulated value with its reference (both in metres)."""

    name: str
    simulated: float
    reference: float
    relative_error: float
    grid: str
    reference_model: str

    def to_dict(self) -> dict:
        return asdict(self)


def euler_bernoulli_tip_deflection(load_n_m2: float, length_m: float, rigidity_nm: float) -> float:
    """Tip deflection (m) of a clamped plate strip under uniform load: q·L⁴/(8·D)."""
    return load_n_m2 * length_m**4 / (8.0 * rigidity_nm)


def elastica_tip_deflection(load_n_m2: float, length_m: float, rigidity_nm: float) -> float:
    """Vertical tip deflection (m) of a clamped inextensible strip under its own weight.

    With φ(s) the downward slope angle along the arc s: D·φ'' = −q·(L − s)·cos φ,
    φ(0) = 0 (clamped), φ'(L) = 0 (free end carries no moment), z' = sin φ.
    """
    q_over_d = load_n_m2 / rigidity_nm
    length = length_m

    def rhs(s, y):
        phi, dphi, _z = y
        return np.vstack([dphi, -q_over_d * (length - s) * np.cos(phi), np.sin(phi)])

    def bc(ya, yb):
        return np.array([ya[0], yb[1], ya[2]])

    s = np.linspace(0.0, length, 201)
    # Start from the small-deflection slope, capped below vertical.
    phi0 = np.minimum(q_over_d * (length**3 - (length - s) ** 3) / 6.0, 1.4)
    y0 = np.vstack([phi0, np.gradient(phi0, s), np.cumsum(np.sin(phi0)) * (s[1] - s[0])])
    sol = solve_bvp(rhs, bc, s, y0, tol=1e-8, max_nodes=100_000)
    if not sol.success:
        raise PaperVizError(f"elastica did not converge for L={length_m} m, q/D={q_over_d:.3g}: {sol.message}")
    return float(sol.sol(length)[2])


def simulate_cantilever(spec: PaperSpec, settle_s: float = SETTLE_S) -> float:
    """Settled tip deflection (m, downward) of a strip held along its first two columns."""
    model = build_model(spec)
    held = np.concatenate([np.arange(model.ny) * model.nx + col for col in (0, 1)]).astype(np.int32)
    control = GripControl(held, Keyframes(np.zeros(1), model.particle_q_rest[held][None]))
    state = SheetState.rest(model)
    root_hinges = model.fold_hinges[np.abs(model.fold_mid_rest[:, 0] - model.particle_q_rest[held[-1], 0]) < 1e-9]
    state.hinge_stiffness[root_hinges.ravel()] *= 2.0
    for _ in range(int(round(settle_s / spec.dt_s))):
        step(model, state, state, control)
    root = model.particle_q_rest[model.index(1, 0), 2]
    tip = state.particle_q[model.edge_beta(1), 2].mean()
    return float(root - tip)


def strip_spec(free_length_m: float, cells: int, grammage_g_m2: float = 80.0) -> PaperSpec:
    """A strip whose free part (beyond the clamped column) is `cells` cells long."""
    h = free_length_m / cells
    return custom_paper(
        free_length_m + h, STRIP_WIDTH_M, grammage_g_m2=grammage_g_m2, nx=cells + 2, ny=3, name="strip"
    )


def run_validation(resolutions: tuple[int, ...] = (8, 16)) -> list[ValidationCase]:
    """The cantilever cases: small deflection (5 cm) and large deflection (15 cm), per grid."""
    cases = []
    for label, length, reference_name in (
        ("cantilever small deflection 5 cm", 0.05, "euler-bernoulli"),
        ("cantilever large deflection 15 cm", 0.15, "elastica"),
    ):
        for cells in resolutions:
            spec = strip_spec(length, cells)
            load = spec.mass_kg / spec.area_m2 * spec.gravity_m_s2
            if reference_name == "euler-bernoulli":
                ref = euler_bernoulli_tip_deflection(load, length, spec.bending_rigidity_nm)
            else:
                ref = elastica_tip_deflection(load, length, spec.bending_rigidity_nm)
            sim = simulate_cantilever(spec)
            cases.append(
                ValidationCase(
                    name=f"{label}, {cells} cells",
                    simulated=sim,
                    reference=ref,
                    relative_error=abs(sim - ref) / abs(ref),
                    grid=f"{spec.nx}x{spec.ny}",
                    reference_model=reference_name,
                )
            )
    return cases
