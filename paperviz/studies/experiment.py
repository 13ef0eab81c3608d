"""Monte Carlo success-rate study: the vision trigger against fixed timing, as the seed paper's.

Each draw is one sheet on one rig, as a real rig varies them from trial to trial: the paper
size and which edge is gripped, the bending stiffness (humidity), where the sheet sits in
the grip, its curl, the camera noise, now and then a finger hiding a dot, the hand's latency
and how fast it repeats its move into the straight edge. Every draw runs once per trigger
mode on the same sheet, so the modes differ only in how they switch. The fixed timing is the
program's: tuned once, on the nominal A4 trial, as the seed paper's would have been.

Every magnitude below comes with its source; the table in docs/experiment.md collects them.
Deterministic: a seed gives the draws (the two operations' from their own streams), and each
trial's own seed comes from them; the result does not depend on how many workers run it,
nor on whether they are local processes or Ray tasks on a cluster (paperviz.studies.executors).
"""

from __future__ import annotations

import contextlib
import math
from concurrent.futures import Executor
from dataclasses import dataclass, field, replace
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np

from paperviz.errors import InvalidParameter
from paperviz.sim.config import TrialConfig
from paperviz.sim.result import TrialResult
from paperviz.sim.run import run_trial
from paperviz.studies.converge import resolution_config
from paperviz.studies.executors import local_executor

# vision: the seed's camera trigger; predictive: the same, seeing through a lost dot with the
# sheet model (paperviz/vision/predictor.py); open-loop: fixed timing.
MODES = ("vision", "predictive", "open-loop")
OPERATIONS = ("one-handed", "two-handed")
PAPERS = ("A4", "A5", "B5", "Letter")
COLOURS = {"vision": "tab:blue", "predictive": "tab:orange", "open-loop": "tab:gray"}

# The seed paper's result (its "Experiment" section): 30 trials of the one-handed swing-down,
# 90 % success with the vision trigger, 63.3 % without image processing (fixed timing).
SEED_TRIALS = 30
SEED_SUCCESSES = {"vision": 27, "open-loop": 19}
SEED_OPERATION = "one-handed"

# -- The sources of variation (docs/experiment.md has the table and the sources).
# Paper and grip: the seed shows the swing-down on other sizes and with the sheet turned
# (its Fig. 20); one hand holds the long edge in the seed's trials, the turned grip is the
# exception (a quarter of the draws). Two hands hold A4's long sides as in its Fig. 14.
LONG_EDGE_GRIPPED = 0.75
# Humidity: paper's elastic modulus, and with it D = E·t³/12, falls about 8 % per percent of
# moisture content (the STFI figure of 8.3 %/% for liner board, compression strength, which
# Back 1985 finds no more moisture-sensitive than tensile stiffness), and 1 % of moisture is
# about 10 % of relative humidity; a lab without climate control spans 30–70 % RH over a
# year: ±2 % moisture, ±16 % stiffness.
STIFFNESS_RANGE = (0.84, 1.16)
# The sheet is put into the grip by hand (the seed: "manually grasp the paper"), with no stop
# along the edge: centred by eye to within a centimetre (an estimate; no figure found).
GRIP_OFFSET_M = 0.01
# Camera noise: shot noise on the paper's grey (≈ 215 of 255) with 8-bit conversion factors
# measured on a comparable global-shutter CMOS (≈ 10 e⁻/grey level at 0 dB gain, 4.4 at
# 24 dB: σ = √(215 / K) = 4.6 to 7.0 grey levels); the seed does not say its gain.
NOISE_SIGMA_RANGE = (4.6, 7.0)
# A finger hiding a dot: the seed's only stated cause of failure with vision, a lost marker,
# in 3 of its 30 trials (10 %); the hand hides it once its move toward the straight edge is
# under way, 50–200 ms into that phase, for 50–200 ms (half to twice the seed's ≈ 0.1 s swing).
OCCLUSION_CHANCE = 3 / 30
OCCLUSION_START_S = (0.05, 0.2)
OCCLUSION_DURATION_S = (0.05, 0.2)
# The hand's latency: the seed's controller runs the PD loop every 1 ms (dSPACE); a switch the
# camera asks for waits for the next period, anywhere in it. The constant part of the path
# (transfer, processing, UDP) is what the trigger's lead was tuned with on the nominal trial.
LATENCY_RANGE_S = (0.0, 1.0e-3)
# A fast move repeats within a few %: its motors' torque constant drifts with the magnets'
# temperature (NdFeB remanence −0.09 to −0.12 %/K; a motor warming by ~20 K over a session:
# ±1 %), and the gears' friction with it; taken as ±2 % on the move's duration (an estimate).
SWING_TIME_RANGE = (0.98, 1.02)
# Curl: a sheet from an opened ream, laid on a table, lifts its edges a few mm (HP's and
# ASTM D4825's way of measuring curl, as a height); up to 5 mm over the curled length L is a
# curvature up to 8·h/L² (A4 across its width: 0.9 1/m), either way up, about either axis.
CURL_LIFT_M = 0.005
# Exposure: the seed's camera (Basler acA800-510uc, a pipelined global-shutter sensor, 511
# frames/s) can expose for up to a frame period (1.96 ms); the seed does not say how long it
# did. A rig setting, the same in every trial: half the frame period, 1 ms.
EXPOSURE_S = 1.0e-3


@dataclass(frozen=True)
class Draw:
    """One randomised trial's conditions (operation, sheet, rig); config(mode) is its trial."""

    index: int
    paper: str
    orientation: str
    stiffness_factor: float
    grip_offset_m: float
    noise_sigma: float
    occlusion: tuple[float, float] | None
    seed: int
    operation: str = "one-handed"
    servo_latency_s: float = 0.0
    swing_time_factor: float = 1.0
    curl_per_m: float = 0.0
    curl_axis: str = "beta"
    exposure_s: float = 0.0

    def config(self, mode: str) -> TrialConfig:
        return TrialConfig(
            scenario=self.operation, trigger=mode, paper=self.paper, seed=self.seed,  # type: ignore[arg-type]
            noise_sigma=self.noise_sigma, stiffness_factor=self.stiffness_factor,
            orientation=self.orientation, grip_offset_m=self.grip_offset_m,  # type: ignore[arg-type]
            occlusion=self.occlusion,
            servo_latency_s=self.servo_latency_s, swing_time_factor=self.swing_time_factor,
            curl_per_m=self.curl_per_m, curl_axis=self.curl_axis, exposure_s=self.exposure_s,  # type: ignore[arg-type]
        )


def occlusion_windows(operation: str) -> list[float]:
    """Nominal start times (s) of the phases of an operation whose straight edge a finger can
    hide: those that wait for the first tracked edge (the one the trial's occlusion hides a dot of),
    at their fixed open-loop times."""
    from paperviz.control.operations import operation as program_of
    from paperviz.sim.config import TrialConfig as Config
    from paperviz.vision.markers import MARKER_PRESETS

    hidden_edge = MARKER_PRESETS[operation][0].edge
    program = program_of(operation, Config(scenario=operation, paper="A4").spec())  # type: ignore[arg-type]
    t, out = 0.0, []
    for phase in program.phases:
        if phase.exit.kind == "straight" and phase.exit.edge == hidden_edge:
            out.append(t)
        if phase.exit.kind == "duration":
            t += phase.exit.seconds
        elif phase.exit.kind == "time":
            t = phase.exit.seconds
        else:
            t += phase.exit.fallback_s if phase.exit.fallback_s is not None else phase.exit.seconds
    return out


def _rng(seed: int, operation: str) -> np.random.Generator:
    """The draws' stream: the one-handed operation's is the seed's own (as before two-handed
    draws existed), the two-handed one's is another."""
    if operation == "one-handed":
        return np.random.default_rng(seed)
    return np.random.default_rng([seed, OPERATIONS.index(operation)])


def draws(trials: int, seed: int, operation: str = "one-handed") -> list[Draw]:
    """The randomised conditions of `trials` trials of an operation (the sources above)."""
    if operation not in OPERATIONS:
        raise InvalidParameter("operation", operation, "one of " + ", ".join(OPERATIONS))
    rng = _rng(seed, operation)
    starts = occlusion_windows(operation)
    out = []
    for i in range(trials):
        occluded = rng.random() < OCCLUSION_CHANCE
        paper = str(rng.choice(PAPERS))
        long_edge = rng.random() < LONG_EDGE_GRIPPED
        orientation = ("long" if long_edge else "short") if operation == "one-handed" else "short"
        stiffness = float(rng.uniform(*STIFFNESS_RANGE))
        offset = float(rng.uniform(-GRIP_OFFSET_M, GRIP_OFFSET_M))
        noise = float(rng.uniform(*NOISE_SIGMA_RANGE))
        start = float(rng.choice(starts)) if starts else 0.0
        occlusion = (start + float(rng.uniform(*OCCLUSION_START_S)), float(rng.uniform(*OCCLUSION_DURATION_S)))
        trial_seed = int(rng.integers(0, 2**31 - 1))
        latency = float(rng.uniform(*LATENCY_RANGE_S))
        swing = float(rng.uniform(*SWING_TIME_RANGE))
        axis = "beta" if rng.random() < 0.5 else "alpha"
        spec = TrialConfig(scenario=operation, paper=paper, orientation=orientation).spec()  # type: ignore[arg-type]
        length = spec.size_y_m if axis == "beta" else spec.size_x_m  # the sheet's extent along the curvature
        curl = float(rng.uniform(0.0, 8.0 * CURL_LIFT_M / length ** 2)) * (1.0 if rng.random() < 0.5 else -1.0)
        out.append(Draw(
            index=i, paper=paper, orientation=orientation, stiffness_factor=stiffness, grip_offset_m=offset,
            noise_sigma=noise, occlusion=occlusion if occluded and starts else None, seed=trial_seed,
            operation=operation, servo_latency_s=latency, swing_time_factor=swing, curl_per_m=curl,
            curl_axis=axis, exposure_s=EXPOSURE_S,
        ))
    return out


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval of a success proportion."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def seed_figures() -> dict:
    """The seed paper's result beside ours: per mode its successes of 30, rate and Wilson 95 %."""
    out: dict = {"operation": SEED_OPERATION, "trials": SEED_TRIALS}
    for mode in SEED_SUCCESSES:
        k = SEED_SUCCESSES[mode]
        out[mode] = {"successes": k, "success_rate": k / SEED_TRIALS, "ci95": list(wilson_interval(k, SEED_TRIALS))}
    return out


@dataclass(frozen=True)
class Outcome:
    """One trial of a draw: success, failure kind, and each named switch's timing error (s)
    and verdict against its on-time window ("early", "on time", "late", None)."""

    draw: Draw
    mode: str
    success: bool
    failure: str | None
    switch_errors_s: dict = field(default_factory=dict)
    switch_timing: dict = field(default_factory=dict)
    predicted_frames: int = 0
    refined: bool = False  # run again at the finer grid, its fold unresolved on the preset's


def _run_one(args: tuple[Draw, str, dict, bool]) -> Outcome:
    """One draw in one mode; with `refine`, a trial whose fold the preset's grid cannot resolve
    (crease_verdict "unresolved") is run again at paperviz converge's "fine" resolution, half
    the spacing and twice the substeps, and that run's outcome counts."""
    draw, mode, physics, refine = args
    config = replace(draw.config(mode), **physics)
    r: TrialResult = run_trial(config)
    refined = refine and r.crease_verdict == "unresolved"
    if refined:
        r = run_trial(resolution_config(config, "fine"))
    return Outcome(draw, mode, r.success, r.failure, dict(r.switch_errors_s), dict(r.switch_timing),
                   r.predicted_frames, refined)


def operations_of(name: str) -> tuple[str, ...]:
    """The operations `--operation` names: one of OPERATIONS, or "both"."""
    if name == "both":
        return OPERATIONS
    if name not in OPERATIONS:
        raise InvalidParameter("operation", name, "'one-handed', 'two-handed' or 'both'")
    return (name,)


def run_experiment(
    trials: int, seed: int, *, workers: int | None = None, progress: Callable[[int, int], None] | None = None,
    operations: Sequence[str] = ("one-handed",), executor: Executor | None = None,
    physics: Mapping[str, str] | None = None, refine_unresolved: bool = False,
) -> list[Outcome]:
    """Run every draw of each operation in every mode on executor (from
    paperviz.studies.executors.open_executor: local processes or a Ray cluster), or else on `workers`
    local processes (default: every core; 1: in this process); the outcomes in a fixed order
    (operation, draw, mode), whatever runs them. physics: TrialConfig's air, sheet_solver,
    crease_rule and fingers for every trial (default: the trials' own). refine_unresolved: a
    trial whose fold the grid cannot resolve is run again on the finer grid (_run_one)."""
    chosen = dict(physics or {})
    jobs = [(d, m, chosen, refine_unresolved) for op in operations for d in draws(trials, seed, op) for m in MODES]
    # The longest first keeps every core busy to the end; the order of the results is kept.
    order = sorted(range(len(jobs)), key=lambda k: (jobs[k][1] == "open-loop", k))
    results: list[Outcome | None] = [None] * len(jobs)
    with contextlib.ExitStack() as stack:
        pool = executor if executor is not None else stack.enter_context(local_executor(workers))
        for done, (k, out) in enumerate(zip(order, pool.map(_run_one, [jobs[k] for k in order]))):
            results[k] = out
            if progress:
                progress(done + 1, len(jobs))
    return [r for r in results if r is not None]


def _mode_summary(mine: list[Outcome]) -> dict:
    wins = sum(o.success for o in mine)
    failures: dict[str, int] = {}
    timing: dict[str, int] = {}
    for o in mine:
        if not o.success:
            failures[o.failure or "unknown"] = failures.get(o.failure or "unknown", 0) + 1
            # Failures whose switch came off its moment, whatever the sheet then did.
            off = next((v for v in o.switch_timing.values() if v in ("early", "late")), None)
            if off is not None:
                timing[off] = timing.get(off, 0) + 1
    by_paper = {}
    for paper in PAPERS:
        sel = [o for o in mine if o.draw.paper == paper]
        if sel:
            by_paper[paper] = sum(o.success for o in sel) / len(sel)
    errors: dict[str, list[float]] = {}
    hidden = [o for o in mine if o.draw.occlusion is not None]
    seen = [o for o in mine if o.draw.occlusion is None]
    for o in mine:
        for name, e in o.switch_errors_s.items():
            if e is not None:
                errors.setdefault(name, []).append(1e3 * e)
    return {
        "success_rate": wins / len(mine) if mine else 0.0,
        "ci95": list(wilson_interval(wins, len(mine))),
        "trials": len(mine),
        "successes": wins,
        "failures": failures,
        "failures_off_time": timing,
        "by_paper": by_paper,
        # Per named switch: the 5th percentile, median and 95th percentile of switch − truth (ms).
        "switch_error_ms": {name: [round(float(np.percentile(v, q)), 1) for q in (5, 50, 95)]
                            for name, v in sorted(errors.items())},
        # The draws on which a finger hid a dot, and the others (the predictive mode's target).
        "occluded": {"trials": len(hidden), "successes": sum(o.success for o in hidden)},
        "unoccluded": {"trials": len(seen), "successes": sum(o.success for o in seen)},
        # Camera frames with a hidden dot's position predicted, over all the mode's trials.
        "predicted_frames": sum(o.predicted_frames for o in mine),
        # The trials run again on the finer grid, their fold unresolved on the preset's.
        "refined": {"trials": sum(o.refined for o in mine), "successes": sum(o.success for o in mine if o.refined)},
    }


def summarise(outcomes: Iterable[Outcome]) -> dict:
    """Per mode (of the first operation that ran, the seed's one-handed when it did):
    success_rate, ci95, trials, successes, failures (kind → count), failures_off_time
    (failures whose switch came early or late → count), by_paper (preset → rate),
    switch_error_ms; "operations": the same per operation; "seed": the seed paper's figures."""
    outcomes = list(outcomes)
    ran = [op for op in OPERATIONS if any(o.draw.operation == op for o in outcomes)] or [SEED_OPERATION]
    per_op = {op: {mode: _mode_summary([o for o in outcomes if o.draw.operation == op and o.mode == mode])
                   for mode in MODES} for op in ran}
    first = SEED_OPERATION if SEED_OPERATION in per_op else ran[0]
    return {**per_op[first], "operation": first, "operations": per_op, "seed": seed_figures()}
