"""Paper presets, custom sheets and the errors bad values give."""

from __future__ import annotations

import numpy as np

import math

import pytest

from paperviz.errors import InvalidParameter, PaperVizError
from paperviz.paper import PRESETS, paper_preset
from paperviz.paper.spec import bending_rigidity_from_grammage, custom_paper


def test_every_named_preset_builds():
    assert set(PRESETS) == {"paper-sim", "A4", "A5", "B5", "Letter"}
    for name in PRESETS:
        assert paper_preset(name).name == name


def test_paper_sim_is_the_seed_papers_sheet():
    spec = paper_preset("paper-sim")
    assert (spec.nx, spec.ny) == (13, 13)
    assert spec.spacing_x_m == pytest.approx(0.015)
    assert spec.spacing_y_m == pytest.approx(0.015)
    assert spec.mass_kg == pytest.approx(0.005)
    assert spec.drag_kg_s == pytest.approx(0.1)
    assert spec.dt_s == pytest.approx(0.001)
    assert spec.iterations == 100
    assert spec.bending_model == "faithful"


@pytest.mark.parametrize(
    "name, size_m",
    [("A4", (0.210, 0.297)), ("A5", (0.148, 0.210)), ("B5", (0.182, 0.257)), ("Letter", (0.216, 0.279))],
)
def test_real_sizes_have_short_edge_along_x(name, size_m):
    spec = paper_preset(name)
    assert (spec.size_x_m, spec.size_y_m) == pytest.approx(size_m)
    # Cells close to square, so bending is alike along both edges.
    assert spec.spacing_x_m == pytest.approx(spec.spacing_y_m, rel=0.1)


def test_a4_weighs_five_grams_at_80_gsm():
    spec = paper_preset("A4")
    assert spec.grammage_g_m2 == 80.0
    assert spec.mass_kg == pytest.approx(0.210 * 0.297 * 0.080)  # 4.99 g
    assert spec.mass_kg * 1e3 == pytest.approx(4.99, abs=0.005)


def test_grammage_sets_mass_and_stiffness():
    light = paper_preset("A4", grammage_g_m2=60.0)
    heavy = paper_preset("A4", grammage_g_m2=120.0)
    assert heavy.mass_kg == pytest.approx(2 * light.mass_kg)
    assert heavy.mass_kg == pytest.approx(0.210 * 0.297 * 0.120)
    # D = E·t³/12 with t proportional to grammage.
    assert heavy.bending_rigidity_nm == pytest.approx(8 * light.bending_rigidity_nm)
    assert heavy.stretch_stiffness_n_m == pytest.approx(2 * light.stretch_stiffness_n_m)


def test_custom_size_sets_mass_and_grid():
    spec = custom_paper(0.10, 0.20, grammage_g_m2=100.0)
    assert spec.mass_kg == pytest.approx(0.10 * 0.20 * 0.100)
    assert spec.bending_rigidity_nm == pytest.approx(bending_rigidity_from_grammage(100.0))
    assert spec.ny > spec.nx >= 3
    wide = custom_paper(0.20, 0.20, grammage_g_m2=100.0)
    assert wide.mass_kg == pytest.approx(2 * spec.mass_kg)


def test_with_changes_are_validated_again():
    spec = paper_preset("paper-sim")
    assert spec.with_(nx=25).nx == 25
    with pytest.raises(InvalidParameter):
        spec.with_(nx=1)


@pytest.mark.parametrize(
    "make, name, allowed",
    [
        (lambda: custom_paper(0.0, 0.2), "size_x_m", "> 0 m"),
        (lambda: custom_paper(0.2, -0.1), "size_y_m", "> 0 m"),
        (lambda: paper_preset("paper-sim", size_x_m=math.inf), "size_x_m", "finite"),
        (lambda: paper_preset("paper-sim", mass_kg=0.0), "mass_kg", "> 0 kg"),
        (lambda: paper_preset("paper-sim", mass_kg=-0.005), "mass_kg", "> 0 kg"),
        (lambda: paper_preset("paper-sim", mass_kg=math.nan), "mass_kg", "finite"),
        (lambda: paper_preset("A4", grammage_g_m2=-80.0), "grammage_g_m2", "> 0"),
        (lambda: paper_preset("paper-sim", dt_s=math.nan), "dt_s", "> 0 s"),
        (lambda: paper_preset("paper-sim", drag_kg_s=math.inf), "drag_kg_s", "finite"),
        (lambda: paper_preset("paper-sim", nx=2), "nx", "3 to 512"),
        (lambda: paper_preset("A4", ny=2), "ny", "3 to 512"),
        (lambda: paper_preset("paper-sim", nx=True), "nx", "integer"),
        (lambda: paper_preset("paper-sim", nx=13.0), "nx", "integer"),
        (lambda: paper_preset("paper-sim", iterations=True), "iterations", "integer from 1 to 10000"),
        (lambda: paper_preset("paper-sim", iterations=0), "iterations", "integer from 1 to 10000"),
        (lambda: paper_preset("paper-sim", substeps=-1), "substeps", "integer from 0 to 10000"),
        (lambda: paper_preset("paper-sim", mass_kg=True), "mass_kg", "> 0 kg"),
        (lambda: paper_preset("paper-sim", bending_model="rigid"), "bending_model", "'physical' or 'faithful'"),
        (lambda: paper_preset("A3"), "paper", "one of paper-sim, A4, A5, B5, Letter"),
    ],
)
def test_invalid_values_name_the_parameter_and_allowed_range(make, name, allowed):
    with pytest.raises(InvalidParameter) as err:
        make()
    assert err.value.name == name
    assert name in str(err.value)
    assert allowed in str(err.value)
    # One error tree, still a ValueError for callers that expect one.
    assert isinstance(err.value, PaperVizError)
    assert isinstance(err.value, ValueError)


def test_real_size_preset_takes_any_field_as_override():
    # paper_preset's docstring: overrides may be any PaperSpec field.
    assert paper_preset("A4", mass_kg=0.006).mass_kg == 0.006
    assert paper_preset("A4", drag_kg_s=0.5).drag_kg_s == 0.5
    assert paper_preset("A4", name="mine").name == "mine"


def test_numpy_integers_are_accepted_for_grid_sizes():
    assert paper_preset("paper-sim", nx=np.int64(25)).nx == 25
