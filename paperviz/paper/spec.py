"""Paper sheet specification: sizes, mass, stiffness and solver settings, with presets.

All values are SI: metres, kilograms, seconds, N·m. The grid is nx particles along x (the
edge α) by ny particles along y (the edge β).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from paperviz.errors import InvalidParameter

BendingModelName = Literal["physical", "faithful"]
BendingEnergyName = Literal["hinge", "quadratic"]

# Printing paper measured at t ≈ 110 µm, E ≈ 2.9 GPa for 80 g/m² (Sci. Rep. 4:6275, table 2).
REFERENCE_GRAMMAGE_G_M2 = 80.0
REFERENCE_THICKNESS_M = 110e-6
YOUNGS_MODULUS_PA = 2.9e9
PAPER_DENSITY_KG_M3 = REFERENCE_GRAMMAGE_G_M2 * 1e-3 / REFERENCE_THICKNESS_M  # ≈ 727

# The seed paper's sheet: 0.1 kg/s of linear drag on an 18 cm square, kept per unit area: the
# air of every preset by default.
DRAG_PER_AREA_KG_S_M2 = 0.1 / (0.18 * 0.18)
# The air as a pressure normal to the sheet instead, ½·ρ·C_d·|v_n|·v_n (docs/physics.md, "Air";
# an option, not yet the default: it goes with the converging solver, which is not either), for
# air at 20 °C on a flat plate broadside to the flow.
AIR_DENSITY_KG_M3 = 1.204  # dry air, 20 °C, 1 atm
# A thin rectangular plate normal to the flow, aspect ratio 1 to 2 (A4 is √2), Re 10³–10⁵:
# 1.17–1.18 (Hoerner, Fluid-Dynamic Drag, 1965, ch. 3); NASA Glenn's shape table gives 1.28
# for a flat plate of unstated aspect ratio.
PLATE_DRAG_COEFFICIENT = 1.17


# The converging solver (docs/physics.md, "Stretching"): the quadratic bending form, whole grid
# lines in place of single distances, and extra sweeps where the grip takes the load. An
# option (PaperSpec.with_(**LINE_SOLVER), TrialConfig.sheet_solver "lines"), not yet the default.
LINE_SOLVER = {"bending_energy": "quadratic", "line_sweeps": 1, "grip_sweeps": 4}
# Every distance solved together each substep by conjugate gradients (paperviz.paper.stretch_cg).
CG_SOLVER = {"bending_energy": "quadratic", "cg_iterations": 60, "cg_tolerance": 5e-4}


def thickness_from_grammage(grammage_g_m2: float) -> float:
    """Sheet thickness (m) of paper with the reference density."""
    return grammage_g_m2 * 1e-3 / PAPER_DENSITY_KG_M3


def bending_rigidity_from_grammage(grammage_g_m2: float) -> float:
    """Bending rigidity D = E·t³/12 (N·m) for copy paper of the given grammage."""
    t = thickness_from_grammage(grammage_g_m2)
    return YOUNGS_MODULUS_PA * t**3 / 12.0


def stretch_stiffness_from_grammage(grammage_g_m2: float) -> float:
    """In-plane stiffness E·t (N/m) of the sheet."""
    return YOUNGS_MODULUS_PA * thickness_from_grammage(grammage_g_m2)


@dataclass(frozen=True)
class PaperSpec:
    """A sheet of paper and the settings its simulation runs with.

    size_x_m, size_y_m: lengths of the edges α (along x) and β (along y).
    nx, ny: particles along x and y (at least 3 each).
    mass_kg: total mass, spread evenly over the particles.
    bending_rigidity_nm: D for bending with curvature along x (N·m); along y it is
        D · bending_anisotropy (paper is stiffer across the grain, up to about 2:1).
    stretch_stiffness_n_m: in-plane stiffness E·t (N/m) of the physical model.
    drag_kg_s: linear air drag coefficient for the whole sheet, F = -c·v (kg/s): the seed
        paper's model, on every preset by default.
    air_drag_coefficient: C_d of the air pressure normal to the sheet, p = -½·ρ·C_d·|v_n|·v_n
        on every patch moving at v_n along its normal (0, the default: none;
        PLATE_DRAG_COEFFICIENT for a flat plate, with drag_kg_s = 0). The two models add up
        if both are given.
    bending_model: "physical" (XPBD, hinge bending from D) or "faithful" (the seed paper's
        PBD with distance constraints for bending).
    substeps, iterations: per time step dt_s; the physical model converges best with many
        substeps of one iteration, the faithful one uses the paper's 1 step × 100 iterations.
        substeps = 0 lets the model choose enough substeps for its stiffest hinge.
    bending_energy: the physical model's bending: "hinge" (XPBD dihedral hinges) or
        "quadratic" (paperviz.paper.bending: the plate's energy as a constant-Hessian quadratic
        form, a cheap explicit force; creased hinges are still solved as hinges).
    line_sweeps: sweeps per substep of whole grid lines in place of the physical model's
        single distance constraints (paperviz.paper.stretch: each row, column and diagonal of
        edges solved at once for its length); 0, the default, keeps the Gauss–Seidel sweep.
    grip_sweeps: extra Gauss–Seidel sweeps per substep of the distances within two edges of
        the grip, where the sheet's load gathers (0 by default).
    cg_iterations: with the quadratic bending, every distance is solved together each substep
        by conjugate gradients (paperviz.paper.stretch_cg), at most this many iterations, until
        no edge is predicted to stretch more than cg_tolerance; 0, the default, keeps the sweeps.
    """

    name: str
    size_x_m: float
    size_y_m: float
    nx: int
    ny: int
    mass_kg: float
    bending_rigidity_nm: float
    stretch_stiffness_n_m: float
    drag_kg_s: float
    bending_model: BendingModelName = "physical"
    air_drag_coefficient: float = 0.0
    bending_anisotropy: float = 1.0
    gravity_m_s2: float = 9.81
    dt_s: float = 0.001
    substeps: int = 0
    iterations: int = 1
    line_sweeps: int = 0
    grip_sweeps: int = 0
    cg_iterations: int = 0
    cg_tolerance: float = 5e-4
    bending_energy: BendingEnergyName = "hinge"
    grammage_g_m2: float = field(default=REFERENCE_GRAMMAGE_G_M2)

    def __post_init__(self) -> None:
        _positive("size_x_m", self.size_x_m, "a finite length > 0 m")
        _positive("size_y_m", self.size_y_m, "a finite length > 0 m")
        _grid("nx", self.nx)
        _grid("ny", self.ny)
        _positive("mass_kg", self.mass_kg, "a finite mass > 0 kg")
        _positive("bending_rigidity_nm", self.bending_rigidity_nm, "a finite rigidity > 0 N·m")
        _positive("stretch_stiffness_n_m", self.stretch_stiffness_n_m, "a finite stiffness > 0 N/m")
        _positive("bending_anisotropy", self.bending_anisotropy, "a finite ratio > 0")
        _positive("dt_s", self.dt_s, "a finite time step > 0 s")
        _positive("grammage_g_m2", self.grammage_g_m2, "a finite grammage > 0 g/m²")
        _non_negative("drag_kg_s", self.drag_kg_s, "a finite coefficient ≥ 0 kg/s")
        _non_negative("air_drag_coefficient", self.air_drag_coefficient, "a finite drag coefficient ≥ 0")
        _non_negative("gravity_m_s2", self.gravity_m_s2, "a finite acceleration ≥ 0 m/s²")
        _positive("cg_tolerance", self.cg_tolerance, "a finite strain > 0")
        if self.bending_model not in ("physical", "faithful"):
            raise InvalidParameter("bending_model", self.bending_model, "'physical' or 'faithful'")
        if self.bending_energy not in ("hinge", "quadratic"):
            raise InvalidParameter("bending_energy", self.bending_energy, "'hinge' or 'quadratic'")
        for name, low in (("substeps", 0), ("iterations", 1), ("line_sweeps", 0), ("grip_sweeps", 0),
                          ("cg_iterations", 0)):
            value = getattr(self, name)
            if not _is_int(value) or not low <= value <= 10_000:
                raise InvalidParameter(name, value, f"an integer from {low} to 10000")

    @property
    def area_m2(self) -> float:
        return self.size_x_m * self.size_y_m

    @property
    def spacing_x_m(self) -> float:
        return self.size_x_m / (self.nx - 1)

    @property
    def spacing_y_m(self) -> float:
        return self.size_y_m / (self.ny - 1)

    @property
    def particle_count(self) -> int:
        return self.nx * self.ny

    def with_(self, **changes: object) -> "PaperSpec":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def rotated(self) -> "PaperSpec":
        """The same sheet gripped the other way round: α and β swap."""
        return replace(
            self,
            size_x_m=self.size_y_m,
            size_y_m=self.size_x_m,
            nx=self.ny,
            ny=self.nx,
            bending_rigidity_nm=self.bending_rigidity_nm * self.bending_anisotropy,
            bending_anisotropy=1.0 / self.bending_anisotropy,
        )


def _finite(name: str, value: object, allowed: str) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)) or not math.isfinite(value):
        raise InvalidParameter(name, value, allowed)
    return float(value)


def _positive(name: str, value: object, allowed: str) -> None:
    if _finite(name, value, allowed) <= 0.0:
        raise InvalidParameter(name, value, allowed)


def _non_negative(name: str, value: object, allowed: str) -> None:
    if _finite(name, value, allowed) < 0.0:
        raise InvalidParameter(name, value, allowed)


def _is_int(value: object) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _grid(name: str, value: object) -> None:
    allowed = "an integer from 3 to 512 (grids under 3×3 cannot bend)"
    if not _is_int(value) or not 3 <= value <= 512:  # type: ignore[operator]
        raise InvalidParameter(name, value, allowed)


def custom_paper(
    size_x_m: float,
    size_y_m: float,
    *,
    grammage_g_m2: float = REFERENCE_GRAMMAGE_G_M2,
    nx: int | None = None,
    ny: int | None = None,
    target_spacing_m: float = 0.0175,
    bending_rigidity_nm: float | None = None,
    name: str = "custom",
    **settings: object,
) -> PaperSpec:
    """A sheet of a given size and grammage; mass and stiffness follow from the grammage.

    Grid sizes not given are chosen so the cells are close to target_spacing_m square. Its
    air is the seed's linear drag per area; drag_kg_s = 0 with air_drag_coefficient =
    PLATE_DRAG_COEFFICIENT gives the pressure of a flat plate instead (settings given
    explicitly win).
    """
    _positive("size_x_m", size_x_m, "a finite length > 0 m")
    _positive("size_y_m", size_y_m, "a finite length > 0 m")
    _positive("grammage_g_m2", grammage_g_m2, "a finite grammage > 0 g/m²")
    _positive("target_spacing_m", target_spacing_m, "a finite spacing > 0 m")
    if nx is None:
        nx = max(3, round(size_x_m / target_spacing_m) + 1)
    if ny is None:
        ny = max(3, round(size_y_m / size_x_m * (nx - 1)) + 1)
    area = size_x_m * size_y_m
    derived: dict[str, object] = dict(
        mass_kg=grammage_g_m2 * 1e-3 * area,
        bending_rigidity_nm=(
            bending_rigidity_from_grammage(grammage_g_m2) if bending_rigidity_nm is None else bending_rigidity_nm
        ),
        stretch_stiffness_n_m=stretch_stiffness_from_grammage(grammage_g_m2),
        drag_kg_s=DRAG_PER_AREA_KG_S_M2 * area,
    )
    derived.update(settings)  # anything given explicitly wins over what the grammage implies
    return PaperSpec(
        name=name,
        size_x_m=size_x_m,
        size_y_m=size_y_m,
        nx=nx,
        ny=ny,
        grammage_g_m2=grammage_g_m2,
        **derived,  # type: ignore[arg-type]
    )


def _paper_sim() -> PaperSpec:
    # The seed paper's own sheet: 13×13 at 0.015 m, 5 g, drag 0.1, 1 ms × 100 iterations.
    side = 0.015 * 12
    return PaperSpec(
        name="paper-sim",
        size_x_m=side,
        size_y_m=side,
        nx=13,
        ny=13,
        mass_kg=0.005,
        bending_rigidity_nm=bending_rigidity_from_grammage(REFERENCE_GRAMMAGE_G_M2),
        stretch_stiffness_n_m=stretch_stiffness_from_grammage(REFERENCE_GRAMMAGE_G_M2),
        drag_kg_s=0.1,
        bending_model="faithful",
        dt_s=0.001,
        substeps=1,
        iterations=100,
        grammage_g_m2=0.005e3 / (side * side),
    )


# ISO and US sizes, short edge along x (α) as the seed paper's A4 was gripped.
_SIZES_M = {
    "A4": (0.210, 0.297),
    "A5": (0.148, 0.210),
    "B5": (0.182, 0.257),
    "Letter": (0.216, 0.279),
}

PRESETS: tuple[str, ...] = ("paper-sim", *_SIZES_M)


def paper_preset(preset: str, /, **overrides: object) -> PaperSpec:
    """A named sheet (`paper-sim`, `A4`, `A5`, `B5`, `Letter`), optionally with changes.

    Overrides may be any PaperSpec field. For the real sizes `grammage_g_m2` also sets the
    mass and stiffness it implies (unless those are given too). `paper-sim` keeps the seed
    paper's own numbers: 5 g on an 18 cm square (154 g/m²), with the bending rigidity of
    80 g/m² copy paper, so there the grammage is only a label.
    """
    if preset == "paper-sim":
        spec = _paper_sim()
        return spec.with_(**overrides) if overrides else spec
    if preset not in _SIZES_M:
        raise InvalidParameter("paper", preset, "one of " + ", ".join(PRESETS))
    size_x, size_y = _SIZES_M[preset]
    overrides.setdefault("name", preset)
    return custom_paper(size_x, size_y, **overrides)  # type: ignore[arg-type]
