"""The seed paper's simulation section as data: control points moving linearly to targets.

Two hands hold the sheet by the middle of its β edges (the edges parallel to y, at x = ±W/2)
with pads covering `grip_columns` columns by `grip_rows` rows. A pose says, for the left
hand (the right one mirrors it), how far it has moved inward along x, how far up, and how
far its wrist is tilted: a positive tilt lifts the sheet where it leaves the pad (it will
bulge toward +z), a negative one lowers it. Poses are keyframes; between them every control
point moves linearly, as in the paper's Table 1.

One hand holds the sheet by an α edge (y = −H/2) with three fingers of two control points
each (six in all, as in the paper's Fig. 7). The arm pivots about an axis parallel to x
`arm_radius_m` behind the grip; a pose gives the arm pitch (positive swings the sheet up)
and how far the middle finger has pushed up.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from paperviz.errors import InvalidParameter
from paperviz.hand.grip import OneHandFingers, TwoHandPads
from paperviz.paper.pinned import GripControl, Keyframes
from paperviz.paper.model import SheetModel, build_model
from paperviz.paper.runner import SheetRun, perturbed_rest, simulate
from paperviz.paper.spec import PaperSpec, paper_preset

KEYFRAME_STEP_S = 0.005
PERTURBATION_M = 0.001  # σ of the random z offsets of a flat start
BOW_M = 0.004  # σ of the height of its random bow along x (2 % of the sheet's span)  # rotations are sampled this finely so pads turn, not cut chords


@dataclass(frozen=True)
class TwoHandPose:
    time_s: float
    inward_m: float
    lift_m: float
    tilt_rad: float


@dataclass(frozen=True)
class OneHandPose:
    time_s: float
    pitch_rad: float
    push_m: float


@dataclass(frozen=True)
class TwoHandScript:
    name: str
    description: str
    poses: tuple[TwoHandPose, ...]
    grip_columns: int = 2
    grip_rows: int = 3
    settle_s: float = 0.5  # flat start, then it sags into D before the hands act


@dataclass(frozen=True)
class OneHandScript:
    name: str
    description: str
    poses: tuple[OneHandPose, ...]
    arm_radius_m: float = 0.25
    finger_rows: int = 2
    settle_s: float = 0.5


def _two(name: str, description: str, rows: list[tuple[float, float, float, float]], **kw) -> TwoHandScript:
    return TwoHandScript(name, description, tuple(TwoHandPose(*r) for r in rows), **kw)


def _one(name: str, description: str, rows: list[tuple[float, float, float]], **kw) -> OneHandScript:
    return OneHandScript(name, description, tuple(OneHandPose(*r) for r in rows), **kw)


# time s, inward m, lift m, tilt rad (left hand; the right one mirrors it). The paper's own
# Table 1 is not in its text; these targets reproduce its Figs. 5 and 6 and its Fig. 1 staging.
TWO_HAND_SCRIPTS: dict[str, TwoHandScript] = {
    s.name: s
    for s in [
        _two("straight", "one control column per side, grips brought straight together from flat",
             [(0.0, 0, 0, 0), (0.1, 0.03, 0, 0), (0.4, 0.03, 0, 0)], grip_columns=1, settle_s=0.0),
        _two("precurve-up", "two control columns per side from flat: tilt up, then bring the grips together",
             [(0.0, 0, 0, 0), (0.1, 0, 0, 0.4), (0.3, 0.03, 0, 0.4), (0.6, 0.03, 0, 0.4)], settle_s=0.0),
        _two("precurve-down", "two control columns per side from flat: tilt down, then bring the grips together",
             [(0.0, 0, 0, 0), (0.1, 0, 0, -0.4), (0.3, 0.03, 0, -0.4), (0.6, 0.03, 0, -0.4)], settle_s=0.0),
        _two("direct", "from the sagging D straight to the final A pose in one linear move",
             [(0.0, 0, 0, 0), (0.5, 0, 0, 0), (0.8, 0.03, 0, 0.4), (1.3, 0.03, 0, 0.4)]),
        _two("staged", "D→B→C→A: tilt down and push (B), pull until α is straight (C), tilt up and push (A)",
             [(0.0, 0, 0, 0), (0.5, 0, 0, 0), (1.0, 0.02, 0, -0.4), (1.3, 0.03, 0, -0.4),
              (1.45, 0.0, 0, -0.3), (1.55, 0.005, 0, 0.4), (1.85, 0.03, 0, 0.4), (2.35, 0.03, 0, 0.4)]),
    ]
}

# time s, arm pitch rad, middle-finger push m (the seed paper's Fig. 7 is the swing alone;
# the middle-finger push that locks shape A belongs to the robot operation)
ONE_HAND_SCRIPTS: dict[str, OneHandScript] = {
    s.name: s
    for s in [
        _one("swing-fast", "swing up, stop, swing down in 0.1 s: inertia bends the free end through C to E",
             [(0.0, 0, 0), (0.5, 0, 0), (0.9, 0.4, 0), (1.2, 0.4, 0), (1.3, -0.2, 0), (1.8, -0.2, 0)]),
        _one("swing-slow", "the same swing, down in 0.7 s: gravity wins and the sheet stays in D",
             [(0.0, 0, 0), (0.5, 0, 0), (0.9, 0.4, 0), (1.2, 0.4, 0), (1.9, -0.2, 0), (2.4, -0.2, 0)]),
    ]
}


def scenario_spec(bending_model: str = "physical") -> PaperSpec:
    """The paper's simulated sheet (13×13, 0.015 m, 5 g), in the requested bending model."""
    spec = paper_preset("paper-sim")
    if bending_model == "physical":
        return spec.with_(bending_model="physical", iterations=1, substeps=0)
    return spec


def _interp(poses, t: float, fields: tuple[str, ...]) -> list[float]:
    times = [p.time_s for p in poses]
    if t <= times[0]:
        return [getattr(poses[0], f) for f in fields]
    if t >= times[-1]:
        return [getattr(poses[-1], f) for f in fields]
    k = int(np.searchsorted(times, t, side="right")) - 1
    u = (t - times[k]) / (times[k + 1] - times[k])
    return [(1 - u) * getattr(poses[k], f) + u * getattr(poses[k + 1], f) for f in fields]


def two_hand_control(model: SheetModel, script: TwoHandScript) -> GripControl:
    """Grip control for a two-handed script: pads on the middle rows of both β edges."""
    pads = TwoHandPads.on(model, script.grip_columns, script.grip_rows)

    def targets(t: float) -> np.ndarray:
        return pads.targets(*_interp(script.poses, t, ("inward_m", "lift_m", "tilt_rad")))

    times = np.arange(0.0, script.poses[-1].time_s + KEYFRAME_STEP_S, KEYFRAME_STEP_S)
    return GripControl(pads.ids, Keyframes.sample(times, targets))


def one_hand_control(model: SheetModel, script: OneHandScript) -> GripControl:
    """Grip control for a one-handed script: three fingers on the α edge at y min."""
    fingers = OneHandFingers.on(model, script.finger_rows, script.arm_radius_m)

    def targets(t: float) -> np.ndarray:
        return fingers.targets(*_interp(script.poses, t, ("pitch_rad", "push_m")))

    times = np.arange(0.0, script.poses[-1].time_s + KEYFRAME_STEP_S, KEYFRAME_STEP_S)
    return GripControl(fingers.ids, Keyframes.sample(times, targets))


@dataclass
class ScenarioResult:
    """A scripted scenario's outcome: the shapes seen after the sheet settled, and creases."""

    name: str
    run: SheetRun
    settle_s: float
    model: SheetModel = field(repr=False)

    @property
    def shape_sequence(self) -> list[str]:
        return self.run.shape_sequence(since_s=self.settle_s)

    @property
    def first_bend(self) -> str | None:
        """The first of A or B the sheet bent into (which way α buckled), if any."""
        return next((s for s in self.shape_sequence if s in "AB"), None)

    @property
    def creased(self) -> bool:
        return self.run.creased

    @property
    def final_shape(self) -> str:
        return self.run.final_shape

    def to_dict(self) -> dict:
        return {
            "scenario": self.name,
            "shape_sequence": self.shape_sequence,
            "shape_changes": [{"shape": s, "time_s": round(t, 4)} for s, t in self.run.shape_changes(self.settle_s)],
            "first_bend": self.first_bend,
            "final_shape": self.final_shape,
            "crease": self.creased,
            "creases": [e.to_dict() for e in self.run.creases],
        }


def run_two_hand(
    name: str, seed: int = 0, *, perturbation_m: float = PERTURBATION_M, bow_m: float = BOW_M,
    spec: PaperSpec | None = None,
) -> ScenarioResult:
    """Run one two-handed script from a flat start with random imperfections (see perturbed_rest)."""
    return _run(_lookup(TWO_HAND_SCRIPTS, name), two_hand_control, seed, perturbation_m, bow_m, spec)


def run_one_hand(
    name: str, seed: int = 0, *, perturbation_m: float = PERTURBATION_M, bow_m: float = BOW_M,
    spec: PaperSpec | None = None,
) -> ScenarioResult:
    """Run one one-handed script from a flat start with random imperfections (see perturbed_rest)."""
    return _run(_lookup(ONE_HAND_SCRIPTS, name), one_hand_control, seed, perturbation_m, bow_m, spec)


def _run(script, make_control, seed: int, perturbation_m: float, bow_m: float, spec: PaperSpec | None) -> ScenarioResult:
    model = build_model(spec or scenario_spec())
    control = make_control(model, script)
    state = perturbed_rest(model, np.random.default_rng(seed), perturbation_m, bow_m)
    run = simulate(model, state, control, script.poses[-1].time_s)
    return ScenarioResult(script.name, run, script.settle_s, model)


def _lookup(table: dict, name: str):
    if name not in table:
        raise InvalidParameter("scenario", name, "one of " + ", ".join(table))
    return table[name]
