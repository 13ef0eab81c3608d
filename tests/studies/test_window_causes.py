"""Why the one-handed switching window was wide, and what narrowed it (docs/window.md):
each candidate the issue named, with what it changes.

- The swing ended before the trigger came: the old program ramped to −0.35 rad in 0.12 s
  and held, the camera fired 0.19 s in, and a push 100 ms later still gave A. Swinging
  until the trigger stops the arm where the sheet is flat, and the same late push fails.
- The return swing does not make A by itself: without the push the sheet ends in D.
- The push's size does not decide: half of it still locks A at the trigger.
- A push on a still-curved sheet was absorbed by stretching the gripped edge (3.4 %); the
  corner pads now draw the sheet inward (tests/hand/test_grip.py).
- Examined, not yet the default (docs/window.md): the seed's linear drag holds the flung
  free end in E far longer than the air would; and at the default substeps the sheet's
  stretching has not converged, so an arched sheet droops where a developable one stands.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest

from paperviz.control import operations
from paperviz.control.program import Program
from paperviz.hand.grip import OneHandFingers
from paperviz.paper.pinned import GripControl, Keyframes
from paperviz.paper.model import build_model
from paperviz.paper.solver import step
from paperviz.paper.spec import PLATE_DRAG_COEFFICIENT
from paperviz.paper.state import SheetState
from paperviz.sim.config import TrialConfig
from paperviz.sim.run import run_trial
from paperviz.studies.window import forced_program

VISION = TrialConfig("one-handed", "vision", "A4")


def _old_swing(program: Program) -> Program:
    """The swing-down as it was: a ramp to −0.35 rad over 0.12 s, then held until the trigger."""
    down = program.phase("swing-down")
    old = replace(down, targets={"pitch_rad": -0.35}, ramp_s=0.12,
                  exit=replace(down.exit, seconds=0.3))
    return program.with_phases(old)


def _forced(program: Program, late_s: float) -> tuple[Program, float]:
    """program with the swing-down's switch forced late_s after the vision trigger's moment."""
    r = run_trial(VISION, program=program)
    assert r.success, r.to_dict()
    times = {s.phase: s.time_s for s in r.switches}
    elapsed = times["swing-down"] - times["stop"]
    return forced_program(program, {"swing-down": elapsed}, "swing-down", late_s), elapsed


def test_a_swing_that_ends_before_the_trigger_lets_a_push_100_ms_late_succeed():
    spec = VISION.spec()
    old, old_elapsed = _forced(_old_swing(operations.one_handed(spec)), 0.1)
    new, new_elapsed = _forced(operations.one_handed(spec), 0.1)
    assert old_elapsed > 0.12  # the camera fired after the ramp had ended: the swing was over
    late_old = run_trial(replace(VISION, trigger="open-loop"), program=old)
    late_new = run_trial(replace(VISION, trigger="open-loop"), program=new)
    assert late_old.success, late_old.to_dict()  # the arm had stopped long before: the push still finds E
    assert not late_new.success and late_new.failure in ("late", "crease"), late_new.to_dict()


def test_the_return_swing_alone_does_not_make_a():
    program = operations.one_handed(VISION.spec())
    none = replace(program.phase("push"), targets={"push_m": 0.0})
    r = run_trial(VISION, program=program.with_phases(none))
    assert not r.success and r.shape_sequence[-1] == "D", r.shape_sequence


@pytest.mark.parametrize("share", [0.5, 1.0])
def test_half_the_push_still_locks_a_at_the_trigger(share):
    program = operations.one_handed(VISION.spec())
    push = program.phase("push")
    smaller = replace(push, targets={"push_m": push.targets["push_m"] * share})
    r = run_trial(VISION, program=program.with_phases(smaller))
    assert r.success and r.shape_sequence[-1] == "A", r.to_dict()


@dataclass(frozen=True)
class _InTheAir(TrialConfig):
    """A trial whose sheet feels the air as a pressure normal to it (½·ρ·C_d·v_n²) instead of
    the seed's linear drag on every velocity component."""

    def spec(self):
        return super().spec().with_(drag_kg_s=0.0, air_drag_coefficient=PLATE_DRAG_COEFFICIENT)


def _e_after_the_stop_s(config: TrialConfig) -> float:
    """How long the free end stays in E after the old swing (no push): the time a push has."""
    program = _old_swing(operations.one_handed(config.spec()))
    down = program.phase("swing-down")
    long_down = replace(down, exit=replace(down.exit, fallback_s=0.8))
    no_push = replace(program.phase("push"), targets={"push_m": 0.0})
    r = run_trial(config, program=program.with_phases(long_down, no_push))
    changes = r.shape_changes
    i = next(k for k, (shape, t) in enumerate(changes) if shape == "E" and t > 1.2)
    return changes[i + 1][1] - changes[i][1]


def test_the_seeds_linear_drag_holds_e_three_times_longer_than_the_air_would():
    """The linear drag (38.6 1/s on the real sizes, in-plane too) lets the flung free end creep
    back: E lasts ≈ 160 ms, a long time for a push to find it. The air as a pressure normal
    to the sheet brings it back within ≈ 60 ms (an option, not yet the default:
    docs/window.md)."""
    linear = _e_after_the_stop_s(TrialConfig("one-handed", "open-loop", "A4"))
    air = _e_after_the_stop_s(_InTheAir("one-handed", "open-loop", "A4"))
    assert linear > 0.12 and air < 0.09 and linear > 2.0 * air, (linear, air)


def test_stretching_that_has_not_converged_lets_an_arched_sheet_droop():
    """A developable sheet cannot curve along β where α curves: held level with its edge
    arched (the 39 mm push) it stands out. At the default 6 substeps × 1 iteration the
    sheet stretches by over 1 % and its free end droops ≈ 6 cm; converged (48 substeps) it
    stretches 0.1 % and stands out within 1.5 cm of level."""
    def held(substeps: int) -> tuple[float, float]:
        model = build_model(TrialConfig("one-handed").spec().with_(substeps=substeps))
        fingers = OneHandFingers.on(model)
        control = GripControl(fingers.ids, Keyframes(np.zeros(1), fingers.targets(0.0, 0.0195, 0.0195)[None]))
        state = SheetState.rest(model)
        for _ in range(1200):
            step(model, state, state, control)
        q = state.particle_q
        pairs = model.distance_ids
        strain = np.linalg.norm(q[pairs[:, 0]] - q[pairs[:, 1]], axis=1) / model.distance_rest_len - 1.0
        return float(q[model.index(model.nx // 2, -1), 2]), float(np.abs(strain).max())

    soft_tip, soft_strain = held(6)
    tip, strain = held(48)
    assert soft_tip < -0.04 and soft_strain > 0.01, (soft_tip, soft_strain)
    assert tip > -0.015 and strain < 0.002, (tip, strain)
