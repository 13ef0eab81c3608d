"""A finger over a dot on every draw: does the switch survive it? (the predictive mode's target)

The experiment hides a dot on a tenth of its draws, as the seed's trials did. Here every
draw of the experiment (`--trials`, `--seed`, `--operation`) runs twice in each trigger
mode: as drawn with nothing hidden, and with a fingertip over its second dot, placed as the
experiment places its occlusions (50–200 ms into the phase waiting for the hidden edge, for
50–200 ms; drawn from their own stream, so the draws stay the experiment's). Per mode:

- `clear`, `hidden`: successes of `trials` with nothing hidden and with the dot hidden;
- `kept_rate`: of the draws that succeed with nothing hidden, the share that still succeed
  with the dot hidden (the target: ≥ 95 % for `predictive`);
- `marker_lost`: failures with the dot hidden that were the camera losing it (target 0);
- `switch_error_ms`: with the dot hidden, the decisive switch's error against the moment
  its edge went straight (5th, 50th, 95th percentile).

    .venv/bin/python bench/occlusion.py                     # a table
    .venv/bin/python bench/occlusion.py --json              # one JSON object, last line
    .venv/bin/python bench/occlusion.py --operation two-handed --trials 10
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np

from paperviz.studies.executors import local_executor
from paperviz.studies.experiment import (OCCLUSION_DURATION_S, OCCLUSION_START_S, OPERATIONS, Draw, draws,
                                         occlusion_windows)
from paperviz.sim.run import run_trial

MODES = ("vision", "predictive")
TARGET_KEPT = 0.95


def hidden(d: Draw, rng: np.random.Generator) -> Draw:
    """d with a fingertip over its second dot, placed as the experiment places occlusions."""
    start = float(rng.choice(occlusion_windows(d.operation)))
    return replace(d, occlusion=(start + float(rng.uniform(*OCCLUSION_START_S)),
                                 float(rng.uniform(*OCCLUSION_DURATION_S))))


def _run(args: tuple[Draw, str]) -> dict:
    d, mode = args
    r = run_trial(d.config(mode))
    decisive = list(r.switch_errors_s.values())[-1] if r.switch_errors_s else None
    return {"success": r.success, "failure": r.failure, "predicted_frames": r.predicted_frames,
            "error_s": decisive}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    parser.add_argument("--trials", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--operation", choices=OPERATIONS, default="one-handed")
    parser.add_argument("--workers", type=int, default=0, help="processes (0: every core)")
    args = parser.parse_args()

    rng = np.random.default_rng([args.seed, 7])  # the occlusions' own stream
    clear = [replace(d, occlusion=None) for d in draws(args.trials, args.seed, args.operation)]
    covered = [hidden(d, rng) for d in clear]
    jobs = [(d, m) for m in MODES for d in clear + covered]
    t0 = time.perf_counter()
    with local_executor(args.workers or None) as pool:
        results = list(pool.map(_run, jobs))
    wall_s = time.perf_counter() - t0
    n = len(clear)
    out: dict = {"operation": args.operation, "trials": n, "seed": args.seed, "wall_s": round(wall_s, 1),
                 "occlusions_ms": [round(1e3 * min(d.occlusion[1] for d in covered)),
                                   round(1e3 * max(d.occlusion[1] for d in covered))],
                 "target_kept_rate": TARGET_KEPT}
    for j, mode in enumerate(MODES):
        mine = results[2 * n * j: 2 * n * (j + 1)]
        a, b = mine[:n], mine[n:]
        ok = [i for i in range(n) if a[i]["success"]]
        errors = [1e3 * r["error_s"] for r in b if r["error_s"] is not None]
        failures: dict[str, int] = {}
        for r in b:
            if not r["success"]:
                failures[r["failure"]] = failures.get(r["failure"], 0) + 1
        out[mode] = {
            "clear": len(ok), "hidden": sum(r["success"] for r in b),
            "kept_rate": round(sum(b[i]["success"] for i in ok) / len(ok), 3) if ok else None,
            "marker_lost": sum(r["failure"] == "marker-lost" for r in b),
            "hidden_failures": failures,
            "predicted_frames": sum(r["predicted_frames"] for r in b),
            "switch_error_ms": [round(float(np.percentile(errors, q)), 1) for q in (5, 50, 95)] if errors else None,
        }
    if args.json:
        print(json.dumps(out))
        return
    print(f"{args.operation}, {n} draws (seed {args.seed}), each clear and with a dot hidden for "
          f"{out['occlusions_ms'][0]}–{out['occlusions_ms'][1]} ms; {wall_s:.0f} s")
    for mode in MODES:
        m = out[mode]
        kept = "-" if m["kept_rate"] is None else f"{m['kept_rate']:.0%}"
        print(f"  {mode:10s} clear {m['clear']:2d}/{n}  hidden {m['hidden']:2d}/{n}  kept {kept:>4s}  "
              f"marker-lost {m['marker_lost']}  switch error {m['switch_error_ms']} ms  {m['hidden_failures']}")
    print(f"  target: predictive keeps ≥ {TARGET_KEPT:.0%} of its clear successes, no marker-lost")


if __name__ == "__main__":
    main()
