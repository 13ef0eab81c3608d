"""Fit the simulator to a recording: the trial parameters whose simulation matches it best.

A recording (a paperviz log, or a robot's ROS 2 bag converted by `paperviz.log.ros2`) holds
the bend of each tracked edge at every camera frame and when its hand switched. A
*candidate* is a trial with the recording's set-up (operation, paper, camera, noise, seed)
and trial values for the fitted parameters (`PARAMETERS`: bending, drag, grip_offset,
servo_latency, swing_time, curl). The fit finds the values that make the candidate's traces
and trigger times match the recording's (docs/fit.md):

- **Same commands.** A candidate's hand switches when the recording's did: each straight-
  edge phase ends at the recorded switch (the program run open loop with that phase length),
  so both sheets are driven alike for the whole trial and the traces differ only by the
  sheet's (and the hand's) response. Its camera still runs, and its own trigger fires when
  its camera sees the edge straighten: that time is compared with the recording's trigger.
- **Residuals.** Per tracked edge, the candidate's bend on the recording's frame times
  (`paperviz.replay.compare.resample`) minus the recorded bend, both clipped to ±BEND_CLIP_RAD;
  where the recording measured a bend and the candidate's camera did not, MISSING_RAD. Each
  over √K (K: the recording's measured samples), so their sum of squares is the mean square
  bend difference. Per switch the recording's vision trigger decided, TRIGGER_RAD_PER_S × the
  trigger-time difference, clipped to ±TRIGGER_REACH_S: one frame (2 ms) off weighs like
  0.01 rad of RMS bend over the whole trial, a trigger that jumps by a tracking loss at
  most like 0.25 rad.
- **Method.** `scipy.optimize.least_squares` (trust-region reflective, within each
  parameter's bounds) in scaled coordinates (each parameter over its `scale`), with a
  forward-difference Jacobian of step DIFF_STEP scales (far above the frame-level roughness
  of the objective), whose trials run in parallel on an Executor (local processes, or Ray
  tasks: `paperviz.cluster.open_executor`).
- **Uncertainty.** cov = s²·(JᵀJ)⁻¹ at the optimum, s² = Σr²/(m − n), inflated by the
  residuals' integrated autocorrelation (neighbouring frames are not independent): one
  standard error per parameter, given the model; it says nothing of the model's own error.

Deterministic: trials are seeded and the optimiser is deterministic, so the same recording
gives the same fit on any number of workers or a cluster. The library never prints;
progress(done, total) is called after every trial.
"""

from __future__ import annotations

import contextlib
import math
import time
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from paperviz.control.operations import operation
from paperviz.control.program import Program, ProgramRunner
from paperviz.errors import InvalidParameter, PaperVizError
from paperviz.paper.spec import PRESETS
from paperviz.replay.compare import resample
from paperviz.trial_setup import DRAG_FACTOR_RANGE, MAX_CURL_1_M, MAX_LATENCY_S, TRIGGER_LEAD_S, TrialConfig
from paperviz.vision.trigger import StraightnessTrigger, TriggerSettings

BEND_VALID_RAD = 3.0  # a larger 3D bend is the camera's estimate running off (±15 rad edge-on): not measured
FOLLOW_S = 0.1  # traces are compared until this long after the last straight-edge switch
MISSING_RAD = 0.1  # the residual of a frame the recording measured and the candidate's camera did not
TRIGGER_RAD_PER_S = 0.2  # a trigger-time difference weighs like this bend difference per s over the trial
TRIGGER_REACH_S = 0.05  # trigger differences are clipped here; a candidate's trigger is looked for until then
DIFF_STEP = 0.25  # the Jacobian's forward step, in parameter scales
SCAN_STEPS = (-3.0, -2.0, -1.0, 1.0, 2.0, 3.0)  # the coarse scan's points, in scales from the best so far
UNTIL_MARGIN_S = 0.02  # a candidate runs this long past the recording's last frame
MAX_ITERATIONS = 12  # least_squares' evaluations of the objective (each also a Jacobian when accepted)
Progress = Callable[[int, int], None]


class FitError(PaperVizError):
    """A recording that cannot be fitted (no curvature, an unknown operation, no switch to
    replay), or a fit that could not be carried out."""

    def __init__(self, what: str, why: str) -> None:
        self.what = what
        self.why = why
        super().__init__(f"{what}: {why}")


@dataclass(frozen=True)
class Parameter:
    """A fittable parameter: its name on the command line, the TrialConfig field it sets, its
    bounds, scale (a typical deviation; the optimiser works in these units) and unit."""

    name: str
    field: str
    lower: float
    upper: float
    scale: float
    unit: str
    description: str

    @property
    def default(self) -> float:
        return float(TrialConfig.__dataclass_fields__[self.field].default)


PARAMETERS: dict[str, Parameter] = {p.name: p for p in (
    Parameter("bending", "stiffness_factor", 0.3, 3.0, 0.1, "", "bending rigidity × the preset's"),
    Parameter("drag", "drag_factor", *DRAG_FACTOR_RANGE, 0.25, "", "linear air drag × the preset's"),
    Parameter("grip_offset", "grip_offset_m", -0.05, 0.05, 0.005, "m", "grip shift along the gripped edge"),
    Parameter("servo_latency", "servo_latency_s", 0.0, MAX_LATENCY_S, 0.005, "s", "the hand's command delay"),
    Parameter("swing_time", "swing_time_factor", 0.5, 2.0, 0.05, "", "ramp of the moves to a straight edge ×"),
    Parameter("curl", "curl_per_m", -MAX_CURL_1_M, MAX_CURL_1_M, 0.5, "1/m", "the sheet's natural curl"),
)}
DEFAULT_PARAMS = ("bending", "drag")
_BY_FIELD = {p.field: p.name for p in PARAMETERS.values()}


def parse_params(names: str | Sequence[str]) -> tuple[str, ...]:
    """Parameter names from a comma list ("bending,drag") or a sequence; a TrialConfig field
    name (stiffness_factor) is taken for its short name. InvalidParameter for an unknown or
    repeated name, or none, listing the valid ones."""
    items = [n.strip() for n in (names.split(",") if isinstance(names, str) else names)]
    valid = "a comma list of " + ", ".join(PARAMETERS)
    out: list[str] = []
    for n in items:
        name = _BY_FIELD.get(n, n)
        if name not in PARAMETERS:
            raise InvalidParameter("params", n, valid)
        if name in out:
            raise InvalidParameter("params", n, valid + ", each once")
        out.append(name)
    if not out or not all(items):
        raise InvalidParameter("params", names if isinstance(names, str) else ",".join(names), valid)
    return tuple(out)


# ----------------------------------------------------------------------------- the target


@dataclass(frozen=True)
class Switch:
    """A straight-edge switch of the recording: the phase it ended, its edge and name (t, t1,
    t2), when the phase began and when the hand switched (s), and when the recording's vision
    trigger fired for it (None when its trigger did not decide it: open loop, a timeout)."""

    phase: str
    edge: str
    name: str
    start_s: float
    switch_s: float
    trigger_s: float | None


@dataclass(frozen=True)
class Target:
    """What a fit matches: the recording's traces on its frame times time_s (K,), bends
    edge → (K,) rad (NaN where not measured), quantity "seen" (the camera's 3D bend) or
    "true" (the simulator's, a recording without vision), its switches, and the set-up every
    candidate shares (base: the recording's TrialConfig, the fitted fields aside)."""

    path: Path
    label: str
    source: str
    base: TrialConfig
    quantity: str
    time_s: np.ndarray
    bends: dict[str, np.ndarray]
    switches: tuple[Switch, ...]
    end_s: float

    @property
    def edges(self) -> tuple[str, ...]:
        return tuple(self.bends)

    @property
    def until_s(self) -> float:
        """The end of the compared span: FOLLOW_S after the last straight-edge switch (the
        whole recording without one)."""
        return self.switches[-1].switch_s + FOLLOW_S if self.switches else self.end_s

    @cached_property
    def compared(self) -> dict[str, np.ndarray]:
        """edge → (K,) the bends the fit compares: measured (|bend| ≤ BEND_VALID_RAD) and
        within the compared span; NaN elsewhere."""
        inside = self.time_s <= self.until_s + 1e-9
        return {e: np.where(inside, measured(b), np.nan) for e, b in self.bends.items()}

    @cached_property
    def samples(self) -> int:
        """K: the compared samples over every edge."""
        return int(sum(np.isfinite(b).sum() for b in self.compared.values()))


def measured(bend: np.ndarray) -> np.ndarray:
    """bend (rad) with every value past ±BEND_VALID_RAD (or not finite) as NaN: not measured."""
    b = np.asarray(bend, dtype=np.float64)
    return np.where(np.abs(b) <= BEND_VALID_RAD, b, np.nan)


def target_of(recording: "str | Path | Recording") -> Target:  # noqa: F821
    """The fit's target from a recording: a paperviz log, a robot's raw ROS 2 bag (converted
    first, as the replay page converts it), or an open paperviz.replay.recording.Recording.
    LogError for a file that cannot be read; FitError for one that cannot be fitted."""
    from paperviz.replay.recording import Recording

    if isinstance(recording, Recording):
        return _target(recording, recording.path)
    from paperviz.log.reader import LogReader

    path = Path(recording)
    if LogReader(path, cache_bytes=0).summary().profile != "ros2":
        return _target(Recording(path), path)
    import tempfile

    from paperviz.log.ros2 import convert_for_replay

    with tempfile.TemporaryDirectory(prefix="paperviz-fit-") as folder:
        converted = Path(folder) / (path.stem + ".mcap")
        convert_for_replay(path, converted)
        return _target(Recording(converted), path)


def _target(rec, path: Path) -> Target:
    from paperviz.replay.display import trial_config

    what = str(path)
    if rec.config:
        try:
            base = trial_config(rec.config)
        except (InvalidParameter, TypeError) as err:
            raise FitError(what, f"its config cannot be simulated: {err}") from None
    else:  # a robot's recording: the set-up its metadata names, the rest the simulator's
        op, paper = rec.summary.operation, rec.summary.paper
        if op not in ("one-handed", "two-handed"):
            raise FitError(what, "it does not say which operation it recorded (one-handed or two-handed); convert "
                                 "its bag with `paperviz convert BAG OUT --scenario … --paper …`")
        if paper not in PRESETS:
            raise FitError(what, f"its paper {paper!r} is not a preset ({', '.join(PRESETS)})")
        base = TrialConfig(scenario=op, trigger="vision", paper=paper)
    tr = rec.traces
    seen = {e: tr.seen[e] for e in tr.watched}
    if seen:
        quantity, bends = "seen", seen
    else:
        bends = {e: tr.true[e] for e in ("alpha", "beta") if np.isfinite(tr.true[e]).any()}
        quantity = "true"
    if not bends:
        raise FitError(what, "it holds no curvature to fit (no /vision/curvature with a measured bend)")
    t = np.asarray(tr.time_s, dtype=np.float64)
    switches = _switches(rec, base, t, bends, quantity, what)
    return Target(Path(path), rec.label, rec.summary.source or "simulator", base, quantity, t,
                  {e: np.asarray(b, dtype=np.float64) for e, b in bends.items()}, switches,
                  float(t[-1]) if len(t) else float(rec.end_s))


def _program(config: TrialConfig) -> Program:
    return config.timed(operation(config.scenario, config.spec()))


def _phase_start(program: Program, phase: str, forced: Mapping[str, float], dt: float, until_s: float) -> float | None:
    """When `phase` begins in a trial whose earlier straight phases end at forced (phase →
    elapsed s), stepping as a trial does: its clock adds dt per physics step (as the solver's
    does, rounding and all: a phase lasts to the first step past its length) and the program
    is updated at each; None if not by until_s."""
    runner = ProgramRunner(_forced(program, forced), "open-loop")
    if runner.phase is not None and runner.phase.name == phase:
        return 0.0
    t = 0.0
    while t <= until_s and not runner.done:
        t = t + dt
        if runner.update(t) is not None and runner.phase is not None and runner.phase.name == phase:
            return t
    return None


def _forced(program: Program, elapsed_s: Mapping[str, float]) -> Program:
    """program with each named straight phase ending after its elapsed time (s) in open loop
    (callers pass half a physics step less than they mean, so the step at that time switches
    whatever the rounding)."""
    changed = [replace(p, exit=replace(p.exit, fallback_s=max(0.0, elapsed_s[p.name])))
               for p in program.straight_phases if p.name in elapsed_s]
    return program.with_phases(*changed) if changed else program


def _switches(rec, base: TrialConfig, t: np.ndarray, bends: dict[str, np.ndarray], quantity: str,
              what: str) -> tuple[Switch, ...]:
    """The recording's straight-edge switches, in program order: a simulated recording's from
    its events; a robot's found by running the trial's trigger over its measured bends within
    each phase (its hand switched when its camera's trigger fired)."""
    program = _program(base)
    dt = base.spec().dt_s
    logged = {m.phase: m for m in rec.marks if m.kind == "switch" and m.phase}
    vision_decides = quantity == "seen" and base.trigger == "vision"
    settings = TriggerSettings(lead_s=TRIGGER_LEAD_S[base.scenario])
    out: list[Switch] = []
    forced: dict[str, float] = {}
    end = float(t[-1]) if len(t) else 0.0
    for p in program.straight_phases:
        start = _phase_start(program, p.name, forced, dt, end)
        if start is None:
            break
        if rec.config is not None:
            mark = logged.get(p.name)
            if mark is None:  # the recording ended in this phase
                break
            switch_s = mark.time_s
            trigger_s = switch_s if (vision_decides and mark.reason == "trigger") else None
        else:
            bend = bends.get(p.exit.edge)
            last = start + p.exit.seconds
            fired = None if bend is None else first_firing(t, bend, start, last, settings)
            if fired is None and end < last:  # the recording ended in this phase
                break
            if fired is None:
                raise FitError(what, f"its camera's bends of the {p.exit.edge} edge never go straight in the "
                                     f"{p.name} phase ({start:.3f}–{last:.3f} s), so when its hand switched "
                                     f"({p.switch_name}) is not known")
            switch_s = trigger_s = fired
        out.append(Switch(p.name, p.exit.edge, p.switch_name or p.name, start, switch_s, trigger_s))
        forced[p.name] = switch_s - start - 0.5 * dt
    return tuple(out)


def first_firing(time_s: np.ndarray, bend: np.ndarray, start_s: float, end_s: float,
                 settings: TriggerSettings) -> float | None:
    """The first time in [start_s, end_s] the straightness trigger fires on this trace (run
    from the trace's first frame, NaN as an unmeasured frame), or None."""
    trig = StraightnessTrigger(settings)
    for t, b in zip(time_s, bend):
        t = float(t)
        if t > end_s + 1e-9:
            break
        ev = trig.update(t, float(b) if np.isfinite(b) else None)
        if ev is not None and t >= start_s - 1e-9:
            return t
    return None


# ----------------------------------------------------------------------------- a candidate


@dataclass(frozen=True)
class Candidate:
    """One candidate trial to run: its config, each straight phase's forced elapsed time
    (s), how long to run, whether to render (vision) and the edges to record."""

    config: TrialConfig
    elapsed_s: tuple[tuple[str, float], ...]
    until_s: float
    vision: bool
    edges: tuple[str, ...]
    watch: tuple[tuple[str, float, float], ...]  # (edge, phase start, last time) for each trigger


@dataclass(frozen=True)
class Simulated:
    """A candidate's traces: time_s (F,) its frame times, bends edge → (F,) rad (NaN where its
    camera did not measure), triggers: its trigger's first firing per switch (None: none
    within reach), diverged: the simulation blew up (the traces end there)."""

    time_s: np.ndarray
    bends: dict[str, np.ndarray]
    triggers: tuple[float | None, ...]
    diverged: bool = False


def simulate(candidate: Candidate) -> Simulated:
    """Run one candidate (a top-level function: it runs in a worker process or a Ray task)."""
    from paperviz.trial import Trial, TrialNotFinished

    config = candidate.config
    program = _forced(_program(config), dict(candidate.elapsed_s))
    trial = Trial(replace(config, trigger="open-loop"), program)
    times: list[float] = []
    bends: dict[str, list[float]] = {e: [] for e in candidate.edges}
    firings: dict[str, list[float]] = {e: [] for e in candidate.edges}
    for f in trial.frames(keep_frames=candidate.vision):
        if not f.camera:
            continue
        if f.time_s > candidate.until_s:
            break
        times.append(f.time_s)
        if candidate.vision:
            seen = {o.name: o.bend_3d for o in f.vision.edges} if f.vision is not None else {}
            for e in candidate.edges:
                b = seen.get(e)
                bends[e].append(math.nan if b is None else float(b))
            for e, _ev in (f.vision.triggers if f.vision is not None else ()):
                if e in firings:
                    firings[e].append(f.time_s)
        else:
            c = f.curvatures
            for e in candidate.edges:
                bends[e].append(float(c.alpha_bend if e == "alpha" else c.beta_bend))
    try:
        diverged = trial.result.failure == "diverged"
    except TrialNotFinished:  # stopped at until_s, as meant
        diverged = False
    triggers = tuple(next((t for t in firings.get(edge, []) if start - 1e-9 <= t <= last + 1e-9), None)
                     for edge, start, last in candidate.watch)
    return Simulated(np.array(times), {e: np.array(v, dtype=np.float64) for e, v in bends.items()}, triggers,
                     diverged)


def candidate_for(target: Target, values: Mapping[str, float], whole: bool = False) -> Candidate:
    """The candidate of target with these parameter values (name → value), run over the
    compared span (whole: over the whole recording, for the figure)."""
    config = replace(target.base, **{PARAMETERS[n].field: float(v) for n, v in values.items()})
    dt = config.spec().dt_s
    elapsed = tuple((s.phase, s.switch_s - s.start_s - 0.5 * dt) for s in target.switches)
    # A straight phase the recording did not leave: not left before the recording's end either.
    done = {s.phase for s in target.switches}
    elapsed += tuple((p.name, target.end_s + 1.0) for p in _program(config).straight_phases if p.name not in done)
    watch = tuple((s.edge, s.start_s, s.switch_s + TRIGGER_REACH_S) for s in target.switches)
    until = (target.end_s if whole else min(target.end_s, target.until_s)) + UNTIL_MARGIN_S
    return Candidate(config, elapsed, until, target.quantity == "seen", target.edges, watch)


@dataclass(frozen=True)
class Residual:
    """How far a candidate is from the recording: rms_rad the RMS bend difference over the
    recording's measured frames (a frame the candidate did not measure counts MISSING_RAD),
    per edge; trigger_ms each decided switch's trigger difference (candidate − recording, ms;
    None when the candidate's trigger did not fire within reach); cost the objective (Σr²)."""

    rms_rad: float
    rms_by_edge: dict[str, float]
    trigger_ms: dict[str, float | None]
    cost: float
    missing: int

    def to_dict(self) -> dict:
        return {"rms_rad": round(self.rms_rad, 6), "rms_by_edge": {e: round(v, 6) for e, v in self.rms_by_edge.items()},
                "trigger_ms": {k: (None if v is None else round(v, 3)) for k, v in self.trigger_ms.items()},
                "cost": round(self.cost, 8), "missing_frames": self.missing}


def residuals(target: Target, sim: Simulated) -> tuple[np.ndarray, Residual]:
    """The residual vector (see the module docstring) and its summary."""
    k_total = max(1, target.samples)
    parts, by_edge, missing = [], {}, 0
    for e, rec in target.compared.items():
        have = np.isfinite(rec)
        b = measured(resample(sim.time_s, sim.bends.get(e, np.full(len(sim.time_s), np.nan)), target.time_s))
        lost = have & ~np.isfinite(b)
        d = np.where(lost, MISSING_RAD, b - rec)[have]
        missing += int(lost.sum())
        by_edge[e] = float(np.sqrt(np.mean(d * d))) if len(d) else math.nan
        parts.append(d / math.sqrt(k_total))
    trace = np.concatenate(parts) if parts else np.zeros(0)
    trig, trig_ms = [], {}
    for s, got in zip(target.switches, sim.triggers):
        if s.trigger_s is None:
            continue
        diff = TRIGGER_REACH_S if got is None else float(np.clip(got - s.trigger_s, -TRIGGER_REACH_S, TRIGGER_REACH_S))
        trig.append(TRIGGER_RAD_PER_S * diff)
        trig_ms[s.name] = None if got is None else (got - s.trigger_s) * 1e3
    r = np.concatenate([trace, np.array(trig, dtype=np.float64)])
    rms = float(math.sqrt(float(np.sum(trace * trace)))) if len(trace) else math.nan
    return r, Residual(rms, by_edge, trig_ms, float(np.sum(r * r)), missing)


# ----------------------------------------------------------------------------- the fit


@dataclass(frozen=True)
class FitResult:
    """A fit's outcome: params the fitted names; start, scanned and values name → value (the
    simulator's default, the best point of the coarse scan where least_squares began, the
    fit); uncertainty name → one standard error (None where the Jacobian
    cannot give one); before/after the residual at the start and at the fit; evaluations:
    trials run; iterations: least_squares' evaluations of the objective; status and message
    least_squares'; config the fitted TrialConfig (what "simulate with fitted parameters"
    runs); traces for the plot (the recording's, the start's and the fit's simulation)."""

    recording: str
    label: str
    source: str
    quantity: str
    params: tuple[str, ...]
    start: dict[str, float]
    scanned: dict[str, float]
    values: dict[str, float]
    uncertainty: dict[str, float | None]
    before: Residual
    after: Residual
    evaluations: int
    iterations: int
    status: int
    message: str
    wall_s: float
    config: TrialConfig
    switches: tuple[Switch, ...]
    target: Target = field(repr=False)
    start_sim: Simulated = field(repr=False)
    fitted_sim: Simulated = field(repr=False)

    @property
    def converged(self) -> bool:
        return self.status > 0

    def to_dict(self) -> dict:
        return {
            "recording": self.recording, "label": self.label, "source": self.source, "quantity": self.quantity,
            "params": list(self.params),
            "fields": {n: PARAMETERS[n].field for n in self.params},
            "units": {n: PARAMETERS[n].unit for n in self.params},
            "start": {n: _r(v) for n, v in self.start.items()},
            "scanned": {n: _r(v) for n, v in self.scanned.items()},
            "values": {n: _r(v) for n, v in self.values.items()},
            "uncertainty": {n: (None if v is None else _r(v)) for n, v in self.uncertainty.items()},
            "before": self.before.to_dict(), "after": self.after.to_dict(),
            "evaluations": self.evaluations, "iterations": self.iterations, "converged": self.converged,
            "status": self.status, "message": self.message, "wall_s": round(self.wall_s, 3),
            "config": asdict(self.config),
            "switches": [{"name": s.name, "phase": s.phase, "edge": s.edge, "switch_s": round(s.switch_s, 6),
                          "trigger_s": None if s.trigger_s is None else round(s.trigger_s, 6)} for s in self.switches],
        }


def _r(x: float) -> float:
    return float(f"{x:.6g}")


class _Objective:
    """Runs candidates through the executor, caches them by point, counts trials."""

    def __init__(self, target: Target, params: tuple[str, ...], start: np.ndarray, executor: Executor,
                 progress: Progress | None, total: int) -> None:
        self.target, self.params, self.start = target, params, start
        self.scales = np.array([PARAMETERS[n].scale for n in params])
        self.executor, self.progress = executor, progress
        self.cache: dict[tuple, tuple[np.ndarray, Residual, Simulated]] = {}
        self.trials = 0
        self.total = total
        self.calls = 0

    def values(self, u: np.ndarray) -> dict[str, float]:
        x = self.start + np.asarray(u, dtype=np.float64) * self.scales
        return {n: float(v) for n, v in zip(self.params, x)}

    def _key(self, u: np.ndarray) -> tuple:
        return tuple(np.round(np.asarray(u, dtype=np.float64), 12))

    def evaluate(self, points: list[np.ndarray]) -> list[tuple[np.ndarray, Residual, Simulated]]:
        todo = [u for u in points if self._key(u) not in self.cache]
        unique: dict[tuple, np.ndarray] = {}
        for u in todo:
            unique.setdefault(self._key(u), u)
        if unique:
            jobs = [candidate_for(self.target, self.values(u)) for u in unique.values()]
            futures = [self.executor.submit(simulate, j) for j in jobs]
            for key, fut in zip(unique, futures):
                sim = fut.result()
                r, summary = residuals(self.target, sim)
                self.cache[key] = (r, summary, sim)
                self.trials += 1
                self.total = max(self.total, self.trials)
                if self.progress:
                    self.progress(self.trials, self.total)
        return [self.cache[self._key(u)] for u in points]

    def fun(self, u: np.ndarray) -> np.ndarray:
        self.calls += 1
        return self.evaluate([u])[0][0]

    def steps(self, u: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """The forward step per coordinate, backward where the forward one leaves the bounds."""
        h = np.full(len(u), DIFF_STEP)
        return np.where(u + h > upper, -h, h)

    def jac(self, u: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        h = self.steps(u, lower, upper)
        points = [u] + [u + h[i] * np.eye(len(u))[i] for i in range(len(u))]
        got = self.evaluate(points)
        f0 = got[0][0]
        return np.stack([(g[0] - f0) / h[i] for i, g in enumerate(got[1:])], axis=1)


def fit(recording: "str | Path | Target", params: str | Sequence[str] = DEFAULT_PARAMS, *,
        executor: Executor | None = None, workers: int | None = None, cluster: str | None = None,
        progress: Progress | None = None, max_iterations: int = MAX_ITERATIONS, scan: bool = True) -> FitResult:
    """Fit params (names of PARAMETERS) of the simulator to recording (a path, or a Target),
    from the simulator's defaults: a coarse scan of each parameter in turn (scan; SCAN_STEPS
    scales either side, the best point kept), then least_squares from the best point.
    executor: where the trials run (else paperviz.cluster.open_executor(cluster, workers):
    local processes by default, Ray tasks for a cluster); progress(done, total) after every
    trial (total an estimate that grows). Raises LogError (unreadable file), FitError
    (nothing to fit), InvalidParameter (params)."""
    from scipy.optimize import least_squares

    names = parse_params(params)
    if not (isinstance(max_iterations, int) and max_iterations >= 1):
        raise InvalidParameter("max_iterations", max_iterations, "an integer ≥ 1")
    target = recording if isinstance(recording, Target) else target_of(recording)
    t0 = time.perf_counter()
    start = np.array([PARAMETERS[n].default for n in names])
    scales = np.array([PARAMETERS[n].scale for n in names])
    lower = (np.array([PARAMETERS[n].lower for n in names]) - start) / scales
    upper = (np.array([PARAMETERS[n].upper for n in names]) - start) / scales
    with contextlib.ExitStack() as stack:
        if executor is None:
            from paperviz.cluster import open_executor

            executor = stack.enter_context(open_executor(cluster, workers))
        scan_trials = len(SCAN_STEPS) * len(names) if scan else 0
        obj = _Objective(target, names, start, executor, progress,
                         1 + scan_trials + max_iterations * (1 + len(names)) + 2)
        u0 = np.zeros(len(names))
        if obj.evaluate([u0])[0][0].size <= len(names):
            raise FitError(str(target.path), "it has fewer measured frames than parameters to fit")
        began = _scanned(obj, u0, lower, upper) if scan else u0
        res = least_squares(obj.fun, began, jac=lambda u: obj.jac(u, lower, upper), bounds=(lower, upper),
                            method="trf", x_scale=1.0, ftol=1e-3, xtol=1e-3, gtol=1e-6, max_nfev=max_iterations)
        # The optimum's Jacobian for the uncertainty (least_squares' may belong to an earlier point).
        u = res.x
        jac = obj.jac(u, lower, upper)
        (r_end, after, _), (_, before, _) = obj.evaluate([u, u0])
        # The start and the fit over the whole recording, for the figure and the page.
        whole = [executor.submit(simulate, candidate_for(target, obj.values(x), whole=True)) for x in (u0, u)]
        sim_start, sim_end = (f.result() for f in whole)
        obj.trials += 2
        if progress:
            progress(obj.trials, obj.trials)
    values = obj.values(u)
    sigma = _uncertainty(jac, r_end, len(names), target) * scales
    config = replace(target.base, **{PARAMETERS[n].field: v for n, v in values.items()})
    return FitResult(
        recording=str(target.path), label=target.label, source=target.source, quantity=target.quantity,
        params=names, start=dict(zip(names, map(float, start))), scanned=obj.values(began), values=values,
        uncertainty={n: (None if not math.isfinite(s) else float(s)) for n, s in zip(names, sigma)},
        before=before, after=after, evaluations=obj.trials, iterations=int(res.nfev), status=int(res.status),
        message=str(res.message), wall_s=time.perf_counter() - t0, config=config, switches=target.switches,
        target=target, start_sim=sim_start, fitted_sim=sim_end)


def _scanned(obj: _Objective, u: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The best point of a coarse scan: each coordinate in turn at SCAN_STEPS from the best so
    far (within the bounds; the others held), the trials of one coordinate run together. The
    objective is rough between its basins (a tracking loss, a transient whose phase turns
    with the parameter), so least_squares alone finds the nearest minimum, not the best."""
    best = np.array(u, dtype=np.float64)
    best_cost = obj.evaluate([best])[0][1].cost
    for i in range(len(best)):
        points = []
        for k in SCAN_STEPS:
            p = best.copy()
            p[i] = best[i] + k
            if lower[i] <= p[i] <= upper[i]:
                points.append(p)
        for p, (_, summary, _) in zip(points, obj.evaluate(points)):
            if summary.cost < best_cost:
                best, best_cost = p, summary.cost
    return best


def _uncertainty(jac: np.ndarray, r: np.ndarray, n: int, target: Target) -> np.ndarray:
    """One standard error per coordinate: s²·(JᵀJ)⁻¹, s² = Σr²/(m − n), times the residual
    trace's integrated autocorrelation time (frames next to each other are not independent);
    NaN for a coordinate the data do not determine (a singular JᵀJ)."""
    m = target.samples + sum(1 for s in target.switches if s.trigger_s is not None)
    dof = max(1, m - n)
    s2 = float(np.sum(r * r)) / dof
    jtj = jac.T @ jac
    try:
        cov = np.linalg.inv(jtj) * s2
    except np.linalg.LinAlgError:
        return np.full(n, math.nan)
    var = np.diag(cov) * _correlation_time(r[: target.samples])
    return np.where(var >= 0, np.sqrt(np.abs(var)), math.nan)


def _correlation_time(r: np.ndarray) -> float:
    """1 + 2·Σρ(k) over the lags before the autocorrelation ρ first drops below 0 (≥ 1)."""
    r = r - r.mean() if len(r) else r
    v = float(np.dot(r, r))
    if len(r) < 4 or v <= 0:
        return 1.0
    tau = 1.0
    for k in range(1, len(r) // 2):
        rho = float(np.dot(r[:-k], r[k:])) / v
        if rho <= 0:
            break
        tau += 2.0 * rho
    return tau


# ----------------------------------------------------------------------------- the figure


def plot_fit(result: FitResult, path: str | Path) -> None:
    """Both traces per tracked edge over the whole recording: the recording's, the simulation
    at the start and with the fitted parameters (same switches); the span not compared
    shaded, the recording's switch and the fit's trigger marked; the values and the residual
    before and after in the title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    target = result.target
    edges = target.edges
    fig, axes = plt.subplots(len(edges), 1, figsize=(10, 2.0 + 3.2 * len(edges)), squeeze=False, sharex=True)
    lo, hi = float(target.time_s[0]), float(target.time_s[-1])
    for ax, e in zip(axes[:, 0], edges):
        ax.plot(target.time_s, measured(target.bends[e]), color="#1f77b4", lw=2.4, label="recording")
        for sim, colour, name, res in ((result.start_sim, "#999999", "start (defaults)", result.before),
                                       (result.fitted_sim, "#d62728", "fitted", result.after)):
            b = measured(resample(sim.time_s, sim.bends[e], target.time_s))
            ax.plot(target.time_s, b, color=colour, lw=1.2, label=f"{name}: RMS {res.rms_by_edge[e]:.3f} rad")
        if target.until_s < hi:
            ax.axvspan(target.until_s, hi, color="#eeeeee", zorder=0)
            ax.text(target.until_s, -BEND_VALID_RAD * 0.95, "  not compared", fontsize=8, color="#777777")
        for s, t_fit in zip(target.switches, result.fitted_sim.triggers):
            if s.edge != e:
                continue
            ax.axvline(s.switch_s, color="#1f77b4", ls="--", lw=1)
            ax.text(s.switch_s, BEND_VALID_RAD * 0.95, f" {s.name}: switch {s.switch_s:.3f} s", color="#1f77b4",
                    fontsize=8, va="top")
            if t_fit is not None:
                ax.axvline(t_fit, color="#d62728", ls=":", lw=1.3)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_ylim(-BEND_VALID_RAD * 1.05, BEND_VALID_RAD * 1.05)
        what = "camera's 3D bend" if target.quantity == "seen" else "simulated bend"
        ax.set_ylabel(f"{e} edge: {what} (rad)")
        ax.grid(alpha=0.3)
        ax.legend(loc="lower left", fontsize=8)
    axes[-1, 0].set_xlim(lo, hi)
    axes[-1, 0].set_xlabel("trial time (s) · dashed: the recording's switch (replayed) · dotted: the fit's trigger")
    values = ", ".join(_value_text(result, n) for n in result.params)
    trig = "; ".join(f"trigger {k} {_ms(result.before.trigger_ms.get(k))} → {_ms(v)}"
                     for k, v in result.after.trigger_ms.items())
    fig.suptitle(f"fit of {target.label}\n{values}\n"
                 f"RMS bend {result.before.rms_rad:.3f} → {result.after.rms_rad:.3f} rad"
                 + (f"; {trig}" if trig else "") + f" ({result.evaluations} trials, {result.wall_s:.0f} s)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _ms(v: float | None) -> str:
    return "none" if v is None else f"{v:+.0f} ms"


def _value_text(result: FitResult, name: str) -> str:
    p = PARAMETERS[name]
    v, s = result.values[name], result.uncertainty.get(name)
    k, unit = (1000.0, "mm") if p.unit == "m" else (1000.0, "ms") if p.unit == "s" else (1.0, p.unit)
    err = f" ± {s * k:.2g}" if s is not None else ""
    return f"{name} {v * k:.4g}{err}{(' ' + unit) if unit else ''}"
