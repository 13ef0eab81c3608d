"""The fit itself: a coarse scan of each parameter, then scipy.optimize.least_squares in
scaled coordinates from its best point, the trials of each step run together on an Executor;
the uncertainty from the Jacobian at the optimum; the outcome as a FitResult."""

from __future__ import annotations

import contextlib
import math
import time
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, field, replace
from typing import Callable, Sequence

import numpy as np

from paperviz.errors import InvalidParameter
from paperviz.studies.executors import open_executor
from paperviz.studies.fit.objective import Residual, Simulated, candidate_for, residuals, simulate
from paperviz.studies.fit.parameters import DEFAULT_PARAMS, PARAMETERS, parse_params
from paperviz.studies.fit.target import FitError, Switch, Target

DIFF_STEP = 0.25  # the Jacobian's forward step, in parameter scales
SCAN_STEPS = (-3.0, -2.0, -1.0, 1.0, 2.0, 3.0)  # the coarse scan's points, in scales from the best so far
MAX_ITERATIONS = 12  # least_squares' evaluations of the objective (each also a Jacobian when accepted)
Progress = Callable[[int, int], None]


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


def fit(target: Target, params: str | Sequence[str] = DEFAULT_PARAMS, *,
        executor: Executor | None = None, workers: int | None = None, cluster: str | None = None,
        progress: Progress | None = None, max_iterations: int = MAX_ITERATIONS, scan: bool = True) -> FitResult:
    """Fit params (names of PARAMETERS) of the simulator to target (a recording's, from
    paperviz.replay.fit_target.target_of), from the simulator's defaults: a coarse scan of
    each parameter in turn (scan; SCAN_STEPS scales either side, the best point kept), then
    least_squares from the best point.
    executor: where the trials run (else paperviz.studies.executors.open_executor(cluster, workers):
    local processes by default, Ray tasks for a cluster); progress(done, total) after every
    trial (total an estimate that grows). Raises FitError (nothing to fit),
    InvalidParameter (params)."""
    from scipy.optimize import least_squares

    names = parse_params(params)
    if not (isinstance(max_iterations, int) and max_iterations >= 1):
        raise InvalidParameter("max_iterations", max_iterations, "an integer ≥ 1")
    t0 = time.perf_counter()
    start = np.array([PARAMETERS[n].default for n in names])
    scales = np.array([PARAMETERS[n].scale for n in names])
    lower = (np.array([PARAMETERS[n].lower for n in names]) - start) / scales
    upper = (np.array([PARAMETERS[n].upper for n in names]) - start) / scales
    with contextlib.ExitStack() as stack:
        if executor is None:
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
