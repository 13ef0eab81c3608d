"""What changes as a sheet moves: positions, velocities and plastic hinge changes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from paperviz.paper.model import SheetModel


@dataclass(eq=False)
class SheetState:
    """particle_q, particle_qd: (N, 3) float64 positions (m) and velocities (m/s).

    hinge_rest_angle: (H,) float64 (rad), 0 when flat; a crease moves it.
    hinge_stiffness: (H,) float64 (N·m/rad); a crease weakens its hinge.
    hinge_creased: (H,) bool. step, time_s: steps taken and sim time since the start.
    """

    particle_q: np.ndarray
    particle_qd: np.ndarray
    hinge_rest_angle: np.ndarray
    hinge_stiffness: np.ndarray
    hinge_creased: np.ndarray
    step: int = 0
    time_s: float = 0.0

    @classmethod
    def rest(cls, model: SheetModel) -> "SheetState":
        """The sheet flat and at rest, as the model describes it."""
        h = len(model.hinge_ids)
        return cls(
            particle_q=model.particle_q_rest.copy(),
            particle_qd=np.zeros_like(model.particle_q_rest),
            hinge_rest_angle=np.zeros(h),
            hinge_stiffness=model.hinge_stiffness.copy(),
            hinge_creased=np.zeros(h, dtype=bool),
        )

    def clone(self) -> "SheetState":
        return SheetState(
            particle_q=self.particle_q.copy(),
            particle_qd=self.particle_qd.copy(),
            hinge_rest_angle=self.hinge_rest_angle.copy(),
            hinge_stiffness=self.hinge_stiffness.copy(),
            hinge_creased=self.hinge_creased.copy(),
            step=self.step,
            time_s=self.time_s,
        )

    def transformed(self, rotation: np.ndarray, translation: np.ndarray) -> "SheetState":
        """A copy with positions moved rigidly: q' = R·q + t (velocities rotated)."""
        out = self.clone()
        out.particle_q = self.particle_q @ np.asarray(rotation).T + np.asarray(translation)
        out.particle_qd = self.particle_qd @ np.asarray(rotation).T
        return out
