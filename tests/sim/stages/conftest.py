"""The stages as a trial assembles them, on the seed's small sheet (paper-sim, 13 × 13)."""

from __future__ import annotations

import numpy as np
import pytest

from paperviz.control.program import Exit, Phase, Program
from paperviz.sim.assembly import TrialParts, assemble
from paperviz.sim.config import TrialConfig
from paperviz.sim.setup import describe


@pytest.fixture
def assembled():
    """assembled(config, program=None): the TrialParts of a new trial of config."""
    def make(config: TrialConfig, program: Program | None = None) -> TrialParts:
        return assemble(describe(config, program))
    return make


def bend_program(edge: str = "beta", timeout_s: float = 1.0) -> Program:
    """One phase that ends when edge goes straight (or at its timeout), then a hold."""
    return Program("bend", (
        Phase("bend", {}, Exit.on_straight(edge, timeout_s, fallback_s=0.3)),
        Phase("hold", {}, Exit.after(0.2)),
    ), initial={"pitch_rad": 0.0, "push_m": 0.0})


def rolled(model, bend_rad: float, edge: str = "beta") -> np.ndarray:
    """(N, 3) the rest sheet rolled onto a cylinder so that `edge` turns by about bend_rad."""
    q = model.particle_q_rest.copy()
    if bend_rad == 0.0:
        return q
    k = 1 if edge == "beta" else 0  # the coordinate along the bent edge
    length = np.ptp(q[:, k])
    radius = length / bend_rad
    s = q[:, k] - q[:, k].mean()
    q[:, k] = radius * np.sin(s / radius)
    q[:, 2] = radius * (1.0 - np.cos(s / radius))
    return q
