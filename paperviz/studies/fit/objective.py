"""The fit's objective: a candidate trial (the recording's set-up and switches, trial values
of the fitted parameters), its simulation (`simulate`, a top-level function that runs in a
worker process or a Ray task), and its residuals against the target (the package docstring
says how they are weighed)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Mapping

import numpy as np

from paperviz.sim.config import TrialConfig
from paperviz.sim.trial import Trial, TrialNotFinished
from paperviz.studies.fit.parameters import PARAMETERS
from paperviz.studies.fit.target import Target, measured, trial_program, with_forced_switches
from paperviz.studies.traces import resample

MISSING_RAD = 0.1  # the residual of a frame the recording measured and the candidate's camera did not
TRIGGER_RAD_PER_S = 0.2  # a trigger-time difference weighs like this bend difference per s over the trial
TRIGGER_REACH_S = 0.05  # trigger differences are clipped here; a candidate's trigger is looked for until then
UNTIL_MARGIN_S = 0.02  # a candidate runs this long past the recording's last frame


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
    config = candidate.config
    program = with_forced_switches(trial_program(config), dict(candidate.elapsed_s))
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
    elapsed += tuple((p.name, target.end_s + 1.0) for p in trial_program(config).straight_phases if p.name not in done)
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
