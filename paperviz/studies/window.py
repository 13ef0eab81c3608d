"""The switching window: how early or late a straight-edge switch may come and still succeed.

The seed paper's claim is that *when* the hand switches decides the outcome. For a trial
(scenario, paper, orientation, the other TrialConfig defaults) this module measures it:

1. The trial runs once with the vision trigger. Each straight-edge phase (its exit names
   the trigger: "t" for one hand, "t1"/"t2" for two) ends at the camera's trigger; its
   *vision elapsed* is that switch's time minus the previous switch's time.
2. For each trigger in turn and each offset of a grid, the same trial runs in open-loop
   mode with the switch forced at vision elapsed + offset: the program's straight exits
   get `fallback_s` = their vision elapsed (the scanned one + offset), so the other
   switches come when vision put them. Open-loop physics is the vision trial's physics
   (only the frames are not rendered), so offset 0 repeats the vision trial. A switch can
   only happen at a physics step (`spec.dt_s`, 1 ms): offsets are snapped to it. Offsets
   that would end the phase before it has lasted one step (vision elapsed + offset < 1 ms)
   are not run but listed in `skipped_offsets_s`; the earliest switch possible (one step
   into the phase, offset 1 ms − vision elapsed) is run in their place, so the scan still
   reaches the phase's start. Later phases keep their own elapsed times, so shifting an
   earlier switch shifts the later ones with it.
3. The outcome at an offset is "success" or the trial's failure kind ("crease", "slip",
   "wrong-final-shape", …). The window is the contiguous run of succeeding offsets that
   contains 0; from each of its edges the scan walks outward in steps of `resolution_s`
   (default 1 ms) until the first failure (or the grid's failure beyond it), the walked
   points joining the offsets: the window is exact to resolution_s even where outcomes
   alternate between grid points. A run reaching the end of the grid is *open* on that side (`open_ends`): the
   window extends at least that far and its width is a lower bound (a run reaching the
   phase's first step is closed there: the switch can come no earlier). If offset 0 fails
   there is no window (`window_s` None, `window_ms` 0).

Offsets run on a process pool (default: every core; `workers=1` inline); which points are
tested depends only on the outcomes, so the result is the same for any worker count. The
trial runner is a parameter (`runner(config, program) -> TrialResult`), so the window logic
can be tested without physics.
"""

from __future__ import annotations

import math
import os
import time
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Callable, Sequence

from paperviz.control.operations import operation
from paperviz.control.program import Program
from paperviz.errors import InvalidParameter, PaperVizError
from paperviz.sim.config import TrialConfig
from paperviz.sim.result import TrialResult
from paperviz.sim.run import run_trial

MAX_OFFSETS = 401  # grid points per trigger
RESOLUTION_S = 0.001  # the default refinement of the window's edges
SWITCH_EPS_S = 1e-9  # the forced fallback sits just below the wanted elapsed time, against rounding

Runner = Callable[[TrialConfig, "Program | None"], TrialResult]
Progress = Callable[[int, int], None]


class NoVisionTrigger(PaperVizError):
    """The vision trial never fired one of its straight-edge triggers (it timed out, or the
    trial ended before the phase): there is no vision moment to scan around."""

    def __init__(self, config: TrialConfig, trigger: str, phase: str, edge: str, reason: str) -> None:
        self.trigger, self.phase, self.edge, self.reason = trigger, phase, edge, reason
        what = "timed out" if reason == "timeout" else "was never reached"
        super().__init__(
            f"the vision trial ({config.scenario}, {config.paper}, {config.grip_orientation} orientation) never "
            f"triggered {trigger}: phase {phase!r} waiting for the {edge} edge to go straight {what}, so there is "
            "no vision moment to measure a window around")


@dataclass(frozen=True)
class Grid:
    """Offsets (s) from the vision moment: from_s to to_s (inclusive) every step_s; 0 must
    lie within [from_s, to_s] and is always scanned."""

    from_s: float
    to_s: float
    step_s: float

    def __post_init__(self) -> None:
        for name, value in (("from", self.from_s), ("to", self.to_s), ("step", self.step_s)):
            if not math.isfinite(value):
                raise InvalidParameter(name, value, "a finite number of seconds")
        if not self.step_s > 0:
            raise InvalidParameter("step", self.step_s, "a number of seconds > 0")
        if not self.from_s < self.to_s:
            raise InvalidParameter("from", self.from_s, f"less than --to ({self.to_s:g} s)")
        if self.from_s > 0:
            raise InvalidParameter("from", self.from_s, "≤ 0 (the grid must contain 0, the vision moment)")
        if self.to_s < 0:
            raise InvalidParameter("to", self.to_s, "≥ 0 (the grid must contain 0, the vision moment)")
        if self.count > MAX_OFFSETS:
            raise InvalidParameter("step", self.step_s, f"large enough for at most {MAX_OFFSETS} offsets from "
                                   f"{self.from_s:g} s to {self.to_s:g} s (this gives {self.count})")

    @property
    def count(self) -> int:
        """How many points the grid has (before snapping to the physics step)."""
        return int(math.floor((self.to_s - self.from_s) / self.step_s + 1e-9)) + 1

    def steps(self, dt_s: float) -> list[int]:
        """The grid as whole physics steps from the vision moment, sorted, distinct, with 0."""
        ks = {int(round((self.from_s + i * self.step_s) / dt_s)) for i in range(self.count)}
        return sorted(ks | {0})

    def to_dict(self) -> dict:
        return {"from_s": self.from_s, "to_s": self.to_s, "step_s": self.step_s}


# The default grids: the one-handed swing-down has a wide window (tens of ms), the
# two-handed pull one of a few ms (docs/window.md).
DEFAULT_GRIDS = {"one-handed": Grid(-0.20, 0.40, 0.02), "two-handed": Grid(-0.05, 0.05, 0.005)}


def default_grid(scenario: str) -> Grid:
    if scenario not in DEFAULT_GRIDS:
        raise InvalidParameter("scenario", scenario, "one of " + ", ".join(DEFAULT_GRIDS))
    return DEFAULT_GRIDS[scenario]


def grid_for(scenario: str, from_s: float | None = None, to_s: float | None = None,
             step_s: float | None = None) -> Grid:
    """The scenario's default grid with any of its bounds replaced (None: the default's)."""
    d = default_grid(scenario)
    return Grid(d.from_s if from_s is None else from_s, d.to_s if to_s is None else to_s,
                d.step_s if step_s is None else step_s)


@dataclass(frozen=True)
class Point:
    """One tested offset: outcome "success" or the failure kind; shapes: the shape
    sequence; switch_s: when the scanned phase really ended (absolute sim time, s), None if
    the trial never got there."""

    outcome: str
    shapes: tuple[str, ...]
    switch_s: float | None


@dataclass(frozen=True)
class Edges:
    """The window among tested steps: lo, hi (steps, inclusive) or None when 0 fails;
    open_lo/open_hi: the run reaches the lowest/highest tested step; fail_lo/fail_hi: the
    tested failure next to each edge (None if open)."""

    lo: int | None
    hi: int | None
    open_lo: bool = False
    open_hi: bool = False
    fail_lo: int | None = None
    fail_hi: int | None = None


def window_edges(outcomes: dict[int, str]) -> Edges:
    """The contiguous run of "success" around step 0 in outcomes (step → outcome)."""
    ks = sorted(outcomes)
    if outcomes.get(0) != "success":
        return Edges(None, None)
    i = j = ks.index(0)
    while i > 0 and outcomes[ks[i - 1]] == "success":
        i -= 1
    while j < len(ks) - 1 and outcomes[ks[j + 1]] == "success":
        j += 1
    return Edges(ks[i], ks[j], i == 0, j == len(ks) - 1,
                 None if i == 0 else ks[i - 1], None if j == len(ks) - 1 else ks[j + 1])


WALK_AHEAD = 2  # steps tried at once on each side as the walk goes outward
WALK_S = 0.1  # every step this far from 0 is tested; beyond it, the grid and the edges only


def refinements(outcomes: dict[int, str], res_steps: int, walk_steps: int | None = None) -> list[int]:
    """The next points (steps) of the walk outward from 0, WALK_AHEAD a side: every step of
    res_steps within walk_steps of 0 (default WALK_S), and from the window's edge on to the
    first failure, is tested, so the window is the run of successes around 0 at that
    resolution. Grid points alone could not say it: outcomes between two successes of the
    grid, or between a success and a failure, need not stay the same (on A4 one hand
    switches 4–10 ms late fail while 20 ms late succeeds)."""
    e = window_edges(outcomes)
    if e.lo is None:
        return []
    reach = walk_steps if walk_steps is not None else int(round(WALK_S / RESOLUTION_S))  # steps of 1 ms
    out = []
    for direction, edge, fail in ((-1, e.lo, e.fail_lo), (1, e.hi, e.fail_hi)):
        k, picked = 0, []
        while len(picked) < WALK_AHEAD:
            k += direction * res_steps
            if abs(k) > reach and direction * (edge - k) > 0:
                k = edge  # past the stretch walked in full: on from the run's edge
                continue
            if direction * (k - edge) > 0 and (fail is None or direction * (fail - k) <= 0):
                break  # past the run: at its failure, or at the grid's end (open)
            if k not in outcomes:
                picked.append(k)
            elif outcomes[k] != "success":
                break
        out += picked
    return out


def _walk_left(outcomes: dict[int, str], res_steps: int) -> int:
    """An estimate of the walk's trials still to come (for the progress total): the untested
    steps between the failures (or grid ends) around the window."""
    e = window_edges(outcomes)
    if e.lo is None:
        return 0
    lo = e.fail_lo if e.fail_lo is not None else e.lo
    hi = e.fail_hi if e.fail_hi is not None else e.hi
    return sum(1 for k in range(lo + res_steps, hi, res_steps) if k not in outcomes)


@dataclass
class TriggerScan:
    """One trigger's scan. trigger_s: the vision switch (absolute sim time, s); elapsed_s:
    its time into the phase; offsets_s (sorted), outcomes, shapes, switched_s: per tested
    offset; window_s: [start, end] s around the vision moment (None: offset 0 fails);
    window_ms: its width; open_ends: [below, above] the run reached the grid's end there
    (the window goes on past it: window_ms is a lower bound);
    refined_s: the offsets added by the walk; skipped_offsets_s: grid offsets that would
    end the phase before it lasted one step, not run (the earliest switch possible is run
    instead, and is among offsets_s); elsewhere_s: offsets that succeed
    outside the window (islands past a failure)."""

    trigger: str
    phase: str
    edge: str
    trigger_s: float
    elapsed_s: float
    offsets_s: list[float]
    outcomes: list[str]
    shapes: list[list[str]]
    switched_s: list[float | None]
    window_s: list[float] | None
    window_ms: float
    open_ends: list[bool]
    refined_s: list[float] = field(default_factory=list)
    skipped_offsets_s: list[float] = field(default_factory=list)
    # The lowest offset is the earliest switch possible (one step into the phase): a window
    # reaching it is closed there (open_ends[0] False), by the phase's start.
    phase_start: bool = False

    @property
    def elsewhere_s(self) -> list[float]:
        lo, hi = self.window_s if self.window_s is not None else (0.0, -1.0)
        return [o for o, r in zip(self.offsets_s, self.outcomes) if r == "success" and not lo <= o <= hi]

    def to_dict(self) -> dict:
        return {
            "trigger": self.trigger, "phase": self.phase, "edge": self.edge,
            "trigger_s": round(self.trigger_s, 6), "elapsed_s": round(self.elapsed_s, 6),
            "offsets_s": self.offsets_s, "outcomes": self.outcomes, "shapes": self.shapes,
            "switched_s": [None if s is None else round(s, 6) for s in self.switched_s],
            "window_s": self.window_s, "window_ms": self.window_ms, "open_ends": self.open_ends,
            "refined_s": self.refined_s, "skipped_offsets_s": self.skipped_offsets_s,
            "elsewhere_s": self.elsewhere_s, "phase_start": self.phase_start,
        }


@dataclass
class WindowScan:
    """Every trigger's scan (in program order) for one trial; the last trigger is the
    decisive one (t for one hand, t2 for two)."""

    scenario: str
    paper: str
    orientation: str
    grid: Grid
    resolution_s: float
    vision: dict  # the reference trial: success, failure, shape_sequence, trigger (its mode)
    switches: dict[str, TriggerScan]
    trials: int
    wall_s: float

    @property
    def decisive(self) -> TriggerScan:
        return list(self.switches.values())[-1]

    def to_dict(self) -> dict:
        last = self.decisive
        return {
            "scenario": self.scenario, "paper": self.paper, "orientation": self.orientation,
            "trigger": last.trigger, "offsets_s": last.offsets_s, "outcomes": last.outcomes,
            "window_s": last.window_s, "window_ms": last.window_ms, "open_ends": last.open_ends,
            "trigger_s": round(last.trigger_s, 6),
            "switches": {name: s.to_dict() for name, s in self.switches.items()},
            "grid": self.grid.to_dict(), "resolution_s": self.resolution_s, "vision": self.vision,
            "trials": self.trials, "wall_s": round(self.wall_s, 3),
        }


def _run(config: TrialConfig, program: Program | None) -> TrialResult:
    return run_trial(config, program=program)


def _outcome(result: TrialResult) -> str:
    return "success" if result.success else (result.failure or "unknown")


def _job(args: tuple[Runner, TrialConfig, Program | None, str]) -> Point:
    runner, config, program, phase = args
    result = runner(config, program)
    switched = next((s.time_s for s in result.switches if s.phase == phase), None)
    return Point(_outcome(result), tuple(result.shape_sequence), switched)


def forced_program(program: Program, elapsed_s: dict[str, float], phase: str | None = None,
                   offset_s: float = 0.0) -> Program:
    """program with every straight exit's fallback_s at its vision elapsed time (elapsed_s:
    phase name → s), the phase `phase` offset by offset_s (clipped at 0)."""
    phases = []
    for p in program.phases:
        if p.exit.kind == "straight":
            at = elapsed_s[p.name] + (offset_s if p.name == phase else 0.0)
            p = replace(p, exit=replace(p.exit, fallback_s=max(0.0, at - SWITCH_EPS_S)))
        phases.append(p)
    return replace(program, phases=tuple(phases))


class _Jobs:
    """Runs batches of trials inline or on a pool, in order, counting them for progress."""

    def __init__(self, runner: Runner, pool: Executor | None, progress: Progress | None) -> None:
        self.runner, self.pool, self.progress = runner, pool, progress
        self.done = 0
        self.total = 0

    def run(self, jobs: list[tuple[TrialConfig, Program | None, str]], more: int = 0) -> list[Point]:
        self.total = max(self.total, self.done + len(jobs) + more)
        args = [(self.runner, c, p, ph) for c, p, ph in jobs]
        results = map(_job, args) if self.pool is None else self.pool.map(_job, args)
        out = []
        for point in results:
            out.append(point)
            self.done += 1
            self.total = max(self.total, self.done)
            if self.progress:
                self.progress(self.done, self.total)
        return out


def _s6(x: float) -> float:
    return round(x, 6)


def scan_window(config: TrialConfig, grid: Grid | None = None, *, resolution_s: float = RESOLUTION_S,
                workers: int | None = None, progress: Progress | None = None, runner: Runner = _run,
                executor: Executor | None = None, triggers: Sequence[str] | None = None,
                program: Program | None = None) -> WindowScan:
    """Measure the switching window of every straight trigger of config's trial (see the
    module docstring). The moments come from a trial in config's trigger mode (vision,
    predictive or oracle; open-loop: vision), the forced switches run in open loop; grid:
    default_grid(config.scenario); workers: processes (default every core, 1 inline);
    executor: an existing pool to use instead; progress(done, total) after every trial
    (the total grows as the refinement goes); triggers: only these (default all);
    program: the phases (default: the operation's for config.scenario)."""
    if not resolution_s > 0:
        raise InvalidParameter("resolution", resolution_s, "a number of seconds > 0")
    grid = grid or default_grid(config.scenario)
    wall0 = time.perf_counter()
    spec = config.spec()
    dt = spec.dt_s
    res_steps = max(1, int(round(resolution_s / dt)))
    walk_steps = int(round(WALK_S / dt))
    program = program if program is not None else operation(config.scenario, spec)
    vision_config = replace(config, trigger="vision" if config.trigger == "open-loop" else config.trigger)
    open_config = replace(config, trigger="open-loop")
    workers = workers or os.cpu_count() or 1
    own_pool = executor is None and workers > 1
    pool = executor if executor is not None else (ProcessPoolExecutor(max_workers=workers) if own_pool else None)
    try:
        jobs = _Jobs(runner, pool, progress)
        steps = grid.steps(dt)
        names = [p.switch_name for p in program.straight_phases]
        if not names:
            raise InvalidParameter("program", program.name, "a program with a phase that waits for a straight edge")
        unknown = [n for n in (triggers or ()) if n not in names]
        if unknown:
            raise InvalidParameter("triggers", unknown, "among " + ", ".join(names))
        wanted = [n for n in names if triggers is None or n in triggers]
        # Grid trials to come, for a first progress total (the vision trial must run first).
        jobs.total = 1 + len(steps) * len(wanted)
        vision_result = runner(vision_config, program) if pool is None else pool.submit(_run_vision, runner,
                                                                                          vision_config,
                                                                                          program).result()
        jobs.done = 1
        if progress:
            progress(jobs.done, jobs.total)
        elapsed, moments = _vision_moments(vision_config, program, vision_result)

        # Per trigger: its phase, and the tested steps → Point.
        scanned = {}
        for p in program.straight_phases:
            name = p.switch_name
            if name in wanted:
                scanned[name] = p
        tested: dict[str, dict[int, Point]] = {n: {} for n in scanned}
        skipped: dict[str, list[int]] = {}
        first = []
        for name, p in scanned.items():
            min_k = 1 - int(round(elapsed[p.name] / dt))  # a phase lasts at least one step
            skipped[name] = [k for k in steps if k < min_k]
            # offsets before the phase's first step: the earliest switch possible is run instead
            first += [(name, k) for k in ([min_k] if skipped[name] else []) + [k for k in steps if k >= min_k]]

        def batch(points: list[tuple[str, int]], more: int = 0) -> None:
            work = [(open_config, forced_program(program, elapsed, scanned[n].name, k * dt), scanned[n].name)
                    for n, k in points]
            for (n, k), point in zip(points, jobs.run(work, more)):
                tested[n][k] = point

        batch(first)
        initial = {n: set(t) for n, t in tested.items()}
        while True:
            todo = [(n, k) for n in scanned for k in refinements(_outcomes(tested[n]), res_steps, walk_steps)]
            if not todo:
                break
            later = sum(_walk_left(_outcomes(tested[n]), res_steps) for n in scanned) - len(todo)
            batch(todo, max(0, later))
        if progress and jobs.total != jobs.done:  # the refinement took fewer trials than estimated
            progress(jobs.done, jobs.done)
    finally:
        if own_pool and pool is not None:
            pool.shutdown()
    out = {}
    for name, p in scanned.items():
        points = tested[name]
        ks = sorted(points)
        e = window_edges(_outcomes(points))
        start = bool(skipped[name])  # the lowest offset run is the phase's first step
        out[name] = TriggerScan(
            trigger=name, phase=p.name, edge=p.exit.edge, trigger_s=moments[p.name], elapsed_s=elapsed[p.name],
            offsets_s=[_s6(k * dt) for k in ks], outcomes=[points[k].outcome for k in ks],
            shapes=[list(points[k].shapes) for k in ks], switched_s=[points[k].switch_s for k in ks],
            window_s=None if e.lo is None else [_s6(e.lo * dt), _s6(e.hi * dt)],
            window_ms=0.0 if e.lo is None else round((e.hi - e.lo) * dt * 1000.0, 3),
            open_ends=[e.open_lo and not start, e.open_hi],
            refined_s=[_s6(k * dt) for k in ks if k not in initial[name]],
            phase_start=start,
            skipped_offsets_s=[_s6(k * dt) for k in skipped[name]],
        )
    return WindowScan(
        scenario=config.scenario, paper=config.paper, orientation=config.grip_orientation, grid=grid,
        resolution_s=res_steps * dt,
        vision={"success": vision_result.success, "failure": vision_result.failure,
                "shape_sequence": list(vision_result.shape_sequence), "trigger": vision_config.trigger},
        switches=out, trials=jobs.done, wall_s=time.perf_counter() - wall0)


def _run_vision(runner: Runner, config: TrialConfig, program: Program) -> TrialResult:
    return runner(config, program)


def _outcomes(points: dict[int, Point]) -> dict[int, str]:
    return {k: p.outcome for k, p in points.items()}


def _vision_moments(config: TrialConfig, program: Program, result: TrialResult) -> tuple[dict, dict]:
    """Each straight phase's vision elapsed time and absolute switch time (phase → s)."""
    elapsed, moments = {}, {}
    previous = 0.0
    by_phase = {s.phase: s for s in result.switches}
    for p in program.phases:
        s = by_phase.get(p.name)
        if p.exit.kind == "straight":
            if s is None or s.reason != "trigger":
                raise NoVisionTrigger(config, p.switch_name, p.name, p.exit.edge,
                                      "never reached" if s is None else s.reason)
            elapsed[p.name] = s.time_s - previous
            moments[p.name] = s.time_s
        if s is None:
            break
        previous = s.time_s
    return elapsed, moments


def describe_window(scan: TriggerScan) -> str:
    """One line for a person: `t: window −12 ms … +38 ms (50 ms wide) around the vision
    trigger at 1.392 s` (≤/≥ and "at least" on an open side)."""
    at = f"the vision trigger at {scan.trigger_s:.3f} s"
    if scan.window_s is None:
        zero = scan.outcomes[scan.offsets_s.index(0.0)] if 0.0 in scan.offsets_s else "not run"
        return f"{scan.trigger}: no window: switching at {at} itself fails ({zero})"
    lo, hi = (f"{x * 1000:+.0f} ms".replace("-", "−") for x in scan.window_s)
    lo = ("≤ " if scan.open_ends[0] else "") + lo
    hi = ("≥ " if scan.open_ends[1] else "") + hi
    wide = f"{'≥ ' if any(scan.open_ends) else ''}{scan.window_ms:.0f} ms wide"
    sides = [s for s, o in zip(("below", "above"), scan.open_ends) if o]
    note = f"; open {' and '.join(sides)}: the scan ends there" if sides else ""
    if scan.phase_start and scan.window_s[0] == scan.offsets_s[0]:
        note += f"; from the phase's first step ({scan.phase} can end no earlier)"
    return f"{scan.trigger}: window {lo} … {hi} ({wide}{note}) around {at}"


OUTCOME_COLOURS = {
    "success": "#2ca02c", "crease": "#d62728", "slip": "#ff7f0e", "wrong-final-shape": "#9467bd",
    "marker-lost": "#8c564b", "diverged": "#111111", "early": "#1f77b4", "late": "#bcbd22",
}


def outcome_colour(outcome: str) -> str:
    return OUTCOME_COLOURS.get(outcome, "#7f7f7f")
