"""Advance a sheet by one time step: stateless, model + state + control in, state out.

Backends: "numba" (the fast path), "numpy" (the reference it is tested against) and
"numba-scalar" (step_kernel, one constraint at a time: the fast path before batching, kept
for comparison). The fast path batches each colour of constraints through vectorised
projections (kernels.batched_step_kernel) for the physical model, and runs step_kernel for
the faithful one (rigid PBD distances, 100 iterations).
"""

from __future__ import annotations

import threading
import weakref
from typing import Literal

import numpy as np

from paperviz.errors import InvalidParameter, SimulationDiverged
from paperviz.paper.pinned import GripControl
from paperviz.paper.kernels import air_load_kernel, batched_step_kernel, batched_work_size, colour_batches, state_bounds, step_kernel
from paperviz.paper.model import SheetModel
from paperviz.paper.reference import air_load_reference, substep_reference
from paperviz.paper.state import SheetState

Backend = Literal["numba", "numpy", "numba-scalar"]

# Paper in a hand never moves this fast or this far; past it the solver has blown up.
MAX_SPEED_M_S = 200.0
MAX_DISTANCE_M = 100.0


def effective_inv_mass(model: SheetModel, control: GripControl) -> np.ndarray:
    """(N,) inverse masses with the gripped particles pinned (0)."""
    w = model.particle_inv_mass.copy()
    w[control.particle_ids] = 0.0
    return w


class _Work:
    """A model's batches and the batched kernel's scratch (one per model and thread)."""

    def __init__(self, model: SheetModel) -> None:
        self.distance_batches = colour_batches(np.asarray(model.distance_colour_starts, dtype=np.int64))
        self.hinge_batches = colour_batches(np.asarray(model.hinge_colour_starts, dtype=np.int64))
        self.work = np.zeros(batched_work_size(model.particle_count, len(self.distance_batches), len(self.hinge_batches)))


_local = threading.local()
_WORK_SLOTS = 2  # models stepped in turn (two trials side by side) keep their scratch


def _work(model: SheetModel) -> _Work:
    """The scratch of the last models stepped on this thread: a few (~100 KB each), released
    as soon as other models step, not whenever the garbage collector gets to a dead model."""
    slots = getattr(_local, "work", None)
    if slots is None:
        slots = _local.work = []
    for i, (ref, w) in enumerate(slots):
        if ref() is model:
            if i:
                slots.insert(0, slots.pop(i))
            return w
    w = _Work(model)
    slots.insert(0, (weakref.ref(model), w))
    del slots[_WORK_SLOTS:]
    return w


def step(
    model: SheetModel,
    state_in: SheetState,
    state_out: SheetState,
    control: GripControl,
    *,
    backend: Backend = "numba",
) -> SheetState:
    """Advance state_in by model.spec.dt_s into state_out (which may be state_in).

    Raises SimulationDiverged (with the step number) if the result is not finite or runs
    away; the state is then left as it was computed, for inspection.
    """
    spec = model.spec
    check_compatible(model, state_in, control, ids_checked=backend == "numba")
    if state_out is not state_in:
        check_compatible(model, state_out, control, ids_checked=True)
        state_out.particle_q[:] = state_in.particle_q
        state_out.particle_qd[:] = state_in.particle_qd
        state_out.hinge_rest_angle[:] = state_in.hinge_rest_angle
        state_out.hinge_stiffness[:] = state_in.hinge_stiffness
        state_out.hinge_creased[:] = state_in.hinge_creased
    q, qd = state_out.particle_q, state_out.particle_qd
    t0 = state_in.time_s
    t1 = t0 + spec.dt_s
    ids = control.particle_ids
    grip_from = np.ascontiguousarray(control.targets(t0))
    grip_to = np.ascontiguousarray(control.targets(t1))
    if model.air_k_1_m > 0.0:  # the air's pressure on the sheet, from the step's starting shape
        if backend == "numpy":
            air_load_reference(q, qd, model.nx, model.ny, model.air_k_1_m, spec.dt_s)
        else:
            air_load_kernel(q, qd, model.nx, model.ny, model.air_k_1_m, spec.dt_s)

    if backend == "numba" and not model.rigid_distances:
        work = _work(model)
        if not batched_step_kernel(
            q, qd, model.particle_inv_mass, ids, grip_from, grip_to,
            model.distance_ids, model.distance_rest_len, model.distance_compliance, work.distance_batches,
            model.hinge_ids, state_out.hinge_rest_angle, state_out.hinge_stiffness, work.hinge_batches,
            model.solve_hinges, spec.gravity_m_s2, model.drag_rate_1_s, spec.dt_s, model.substeps, spec.iterations,
            work.work,
        ):
            _check_ids(model, control)  # raises: an id is out of range
    elif backend in ("numba", "numba-scalar"):
        if backend == "numba":
            _check_ids(model, control)
        w = effective_inv_mass(model, control)
        step_kernel(
            q, qd, w, ids, grip_from, grip_to,
            model.distance_ids, model.distance_rest_len, model.distance_compliance,
            model.rigid_distances, model.hinge_ids, state_out.hinge_rest_angle, state_out.hinge_stiffness, model.solve_hinges,
            spec.gravity_m_s2, model.drag_rate_1_s, spec.dt_s, model.substeps, spec.iterations,
            np.empty_like(q), np.empty(len(model.distance_ids)), np.empty(len(model.hinge_ids)),
        )
    elif backend == "numpy":
        w = effective_inv_mass(model, control)
        h = spec.dt_s / model.substeps
        for s in range(model.substeps):
            u = (s + 1.0) / model.substeps
            substep_reference(
                model, q, qd, w, ids, grip_from + u * (grip_to - grip_from),
                state_out.hinge_rest_angle, state_out.hinge_stiffness, h,
            )
    else:
        raise InvalidParameter("backend", backend, "'numba' or 'numpy' (or 'numba-scalar')")

    state_out.step = state_in.step + 1
    state_out.time_s = t1
    finite, v2, reach = state_bounds(q, qd)
    # Well inside the limits the numpy check cannot fail; near them it decides, as before.
    if not finite or v2 > (0.99 * MAX_SPEED_M_S) ** 2 or reach > 0.99 * MAX_DISTANCE_M:
        check_finite(state_out)
    return state_out


def check_compatible(model: SheetModel, state: SheetState, control: GripControl, *, ids_checked: bool = False) -> None:
    """Raise InvalidParameter unless state and control fit the model (kernels trust them).

    ids_checked: the caller checks the grip's particle ids itself (the batched kernel does,
    before it touches anything)."""
    n, h = model.particle_count, len(model.hinge_ids)
    for name, arr, shape in (
        ("state.particle_q", state.particle_q, (n, 3)),
        ("state.particle_qd", state.particle_qd, (n, 3)),
        ("state.hinge_rest_angle", state.hinge_rest_angle, (h,)),
        ("state.hinge_stiffness", state.hinge_stiffness, (h,)),
    ):
        if arr.shape != shape or arr.dtype != np.float64 or not arr.flags.c_contiguous:
            raise InvalidParameter(name, f"{arr.dtype}{arr.shape}", f"a C-contiguous float64 array of shape {shape}")
    if not ids_checked:
        _check_ids(model, control)


def _check_ids(model: SheetModel, control: GripControl) -> None:
    n = model.particle_count
    ids = control.particle_ids
    if len(ids) and (ids.min() < 0 or ids.max() >= n):
        raise InvalidParameter("control.particle_ids", f"[{ids.min()}..{ids.max()}]", f"particle ids in 0..{n - 1}")


def check_finite(state: SheetState) -> None:
    """Raise SimulationDiverged if the state is non-finite or has run away."""
    q, qd = state.particle_q, state.particle_qd
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
        raise SimulationDiverged(state.step, "positions or velocities are not finite (NaN or inf)")
    speed = float(np.sqrt(np.max(np.sum(qd * qd, axis=1)))) if len(qd) else 0.0
    if speed > MAX_SPEED_M_S:
        raise SimulationDiverged(state.step, f"a particle moves at {speed:.3g} m/s (limit {MAX_SPEED_M_S} m/s)")
    reach = float(np.max(np.abs(q))) if len(q) else 0.0
    if reach > MAX_DISTANCE_M:
        raise SimulationDiverged(state.step, f"a particle is {reach:.3g} m from the origin (limit {MAX_DISTANCE_M} m)")
