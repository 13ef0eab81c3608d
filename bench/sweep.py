"""Sweep throughput: trials per second on local processes and on a local 2-CPU Ray instance.

    .venv/bin/python bench/sweep.py              # readable lines
    .venv/bin/python bench/sweep.py --json       # one JSON object, last line of stdout
    .venv/bin/python bench/sweep.py --trials 4   # draws per operation (default 2)

The sweep is the experiment's (`run_experiment`: draws of both operations, each in every
trigger mode, one trial per task, results in a fixed order), run twice on the same
seed: on `workers` local processes (a ProcessPoolExecutor), then as Ray tasks on a fresh
local Ray instance with as many CPUs (`paperviz.studies.executors.open_executor("local:N")`). Each
pool first runs an untimed warm-up sweep (its workers import paperviz and load the numba
kernels), so the figures are a warm cluster's steady state; starting Ray (`ray.init`,
about 4 s here) is reported on its own, as `ray_start_s`.

- `local_trials_per_s`, `cluster_trials_per_s`: trials of the timed sweep / its wall time;
- `overhead_ms_per_trial`: what Ray adds to each trial, measured on trivial tasks
  (`copy.copy`) that carry a trial's arguments (the draw and its mode, pickled as a real
  task's are) and return them (about a trial's result in size): `--trivial` such tasks
  submitted at once and gathered in order, as a sweep does; wall time / tasks on the Ray
  instance (target ≤ 50 ms). A real trial's cost is its own plus this;
- `local_overhead_ms_per_trial`: the same trivial tasks on the local processes;
- `round_trip_ms`: one trivial Ray task at a time, submit to result (latency, not throughput);
- `trial_core_s`: the local sweep's wall time × workers / trials, a worker's time per trial
  (other work on the machine inflates it);
- `same_results`: the two timed sweeps gave the same outcomes, field by field.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import time

from paperviz.studies.executors import open_executor
from paperviz.studies.experiment import MODES, draws, run_experiment

TARGET_OVERHEAD_MS = 50.0
OPERATIONS = ("one-handed", "two-handed")


def sweep(pool, trials: int, seed: int) -> tuple[float, list]:
    t0 = time.perf_counter()
    outcomes = run_experiment(trials, seed, operations=OPERATIONS, executor=pool)
    return time.perf_counter() - t0, outcomes


def trivial_ms(pool, n: int) -> float:
    """Wall time per trivial task (copy.copy of a trial's arguments), n at once, in order."""
    payloads = [(d, m) for d in draws(max(1, n // len(MODES)), 0, "one-handed") for m in MODES][:n]
    t0 = time.perf_counter()
    out = list(pool.map(copy.copy, payloads))
    assert out == payloads
    return (time.perf_counter() - t0) / len(payloads) * 1000.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    parser.add_argument("--trials", type=int, default=2, help="draws per operation in the timed sweep")
    parser.add_argument("--workers", type=int, default=2, help="local processes, and the Ray instance's CPUs")
    parser.add_argument("--trivial", type=int, default=300, help="trivial tasks for the overhead")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    n_trials = args.trials * len(OPERATIONS) * len(MODES)

    with open_executor("", workers=args.workers) as pool:
        sweep(pool, 1, args.seed + 1)  # warm-up: every worker up, kernels loaded
        local_s, local = sweep(pool, args.trials, args.seed)
        local_trivial = trivial_ms(pool, args.trivial)
    t0 = time.perf_counter()
    with open_executor(f"local:{args.workers}") as pool:
        ray_start_s = time.perf_counter() - t0
        sweep(pool, 1, args.seed + 1)
        cluster_s, on_ray = sweep(pool, args.trials, args.seed)
        overhead = trivial_ms(pool, args.trivial)
        trips = []
        for _ in range(20):
            t1 = time.perf_counter()
            pool.submit(copy.copy, (0, "vision")).result()
            trips.append((time.perf_counter() - t1) * 1000.0)
    out = {
        "local_trials_per_s": round(n_trials / local_s, 3),
        "cluster_trials_per_s": round(n_trials / cluster_s, 3),
        "overhead_ms_per_trial": round(overhead, 3),
        "target_overhead_ms_per_trial": TARGET_OVERHEAD_MS,
        "local_overhead_ms_per_trial": round(local_trivial, 3),
        "round_trip_ms": round(sorted(trips)[len(trips) // 2], 3),
        "trial_core_s": round(local_s * args.workers / n_trials, 3),
        "trials": n_trials,
        "workers": args.workers,
        "ray_start_s": round(ray_start_s, 2),
        "same_results": [dataclasses.asdict(o) for o in local] == [dataclasses.asdict(o) for o in on_ray],
    }
    if args.json:
        print(json.dumps(out))
        return
    print(f"  {n_trials} experiment trials, {args.workers} workers, after a warm-up sweep each:")
    print(f"  local processes   {out['local_trials_per_s']:6.3f} trials/s  ({out['trial_core_s']:.2f} core-s a trial)")
    print(f"  Ray, local:{args.workers}      {out['cluster_trials_per_s']:6.3f} trials/s  "
          f"(ray.init {out['ray_start_s']:.1f} s, not counted)")
    print(f"  Ray's overhead    {out['overhead_ms_per_trial']:6.2f} ms a trial (target ≤ {TARGET_OVERHEAD_MS:.0f} ms; "
          f"local processes {out['local_overhead_ms_per_trial']:.2f} ms; one at a time {out['round_trip_ms']:.2f} ms)")
    print(f"  same outcomes on both: {out['same_results']}")


if __name__ == "__main__":
    main()
