"""Shared sheets for the paper tests: the seed paper's sheet in both bending models."""

from __future__ import annotations

import numpy as np
import pytest

from paperviz.paper import GripControl, Keyframes, SheetModel, build_model, paper_preset


@pytest.fixture(scope="session")
def faithful_model() -> SheetModel:
    """The seed paper's sheet and solver settings (13×13, 1 ms × 100 iterations, PBD)."""
    return build_model(paper_preset("paper-sim"))


@pytest.fixture(scope="session")
def physical_model() -> SheetModel:
    """The same sheet with the physical model at its default (XPBD, automatic substeps)."""
    return build_model(paper_preset("paper-sim", bending_model="physical", iterations=1, substeps=0))


@pytest.fixture(params=["faithful", "physical"])
def model(request) -> SheetModel:
    return request.getfixturevalue(f"{request.param}_model")


def hold_edge(model: SheetModel) -> GripControl:
    """The α edge at y min held still at its rest positions."""
    ids = model.edge_alpha(0)
    return GripControl(ids, Keyframes(np.zeros(1), model.particle_q_rest[ids][None]))


@pytest.fixture(scope="session")
def edge_grip():
    """hold_edge, for tests (a fixture, as tests/ is not a package)."""
    return hold_edge
