"""Trial speed: the runner's real-time factor with vision on, and the 30×2 experiment's wall time.

    .venv/bin/python bench/trial.py          # readable lines
    .venv/bin/python bench/trial.py --json   # one JSON object, last line of stdout
    .venv/bin/python bench/trial.py --quick  # skip the experiment

Each trial runs `--repeats` times (default 3), the scenarios taking turns, and reports the
median real-time factor: other work on the machine slows single runs by tens of percent.
`rtf_vision_lines_*`: the same vision trials with the converging physics (the line solver and
the air's pressure, docs/physics.md "Stretching"), not yet the default; `rtf_vision_cg_*` with
every distance solved together, the air's pressure, the yield rule and (one hand) pads of a
width (docs/physics.md "Every distance at once").
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

from paperviz.studies.experiment import MODES, run_experiment, summarise
from paperviz.sim.config import TrialConfig
from paperviz.sim.run import run_trial

TARGET_EXPERIMENT_S = 120.0
TARGET_RTF = 2.0  # a trial with vision, one core, both operations


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    parser.add_argument("--quick", action="store_true", help="only the trial runner, not the experiment")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each trial; the median is reported")
    args = parser.parse_args()

    run_trial(TrialConfig("one-handed", "vision", "A4"))  # compile
    for scenario in ("one-handed", "two-handed"):  # the predictive mode's sheet-model templates, built once
        run_trial(TrialConfig(scenario, "predictive", "A4"))  # type: ignore[arg-type]
    runs: dict[str, list[float]] = {}
    for _ in range(max(1, args.repeats)):
        for scenario in ("one-handed", "two-handed"):
            for mode in ("vision", "predictive", "open-loop"):
                r = run_trial(TrialConfig(scenario, mode, "A4"))  # type: ignore[arg-type]
                runs.setdefault(f"{scenario}/{mode}", []).append(r.rtf)
            # The converging physics (docs/physics.md "Stretching"), not yet the default.
            r = run_trial(TrialConfig(scenario, "vision", "A4", sheet_solver="lines", air="pressure"))  # type: ignore[arg-type]
            runs.setdefault(f"{scenario}/vision/lines", []).append(r.rtf)
            r = run_trial(TrialConfig(scenario, "vision", "A4", sheet_solver="cg", air="pressure",  # type: ignore[arg-type]
                                      crease_rule="yield", fingers="pads"))
            runs.setdefault(f"{scenario}/vision/cg", []).append(r.rtf)
    rtf = {k: round(statistics.median(v), 3) for k, v in runs.items()}
    out = {
        "rtf_vision": rtf["one-handed/vision"],
        "rtf_vision_two_handed": rtf["two-handed/vision"],
        "rtf_vision_one_handed": rtf["one-handed/vision"],
        "rtf_vision_lines_one_handed": rtf["one-handed/vision/lines"],
        "rtf_vision_lines_two_handed": rtf["two-handed/vision/lines"],
        "rtf_vision_cg_one_handed": rtf["one-handed/vision/cg"],
        "rtf_vision_cg_two_handed": rtf["two-handed/vision/cg"],
        "target_rtf": TARGET_RTF,
        "rtf": rtf,
        "repeats": max(1, args.repeats),
    }
    if not args.quick:
        # `paperviz experiment --trials 30 --seed 0`: 30 one-handed draws in both modes, every core.
        t0 = time.perf_counter()
        summary = summarise(run_experiment(30, 0))
        out["experiment_s"] = round(time.perf_counter() - t0, 1)
        out["experiment_target_s"] = TARGET_EXPERIMENT_S
        out["experiment_trials"] = 2 * 30
        out["experiment_workers"] = os.cpu_count() or 1
        out["experiment_success"] = {mode: round(summary[mode]["success_rate"], 4) for mode in MODES}
    if args.json:
        print(json.dumps(out))
        return
    for k, v in rtf.items():
        print(f"  trial {k:<22} {v:5.2f}× real time (median of {out['repeats']})")
    print(f"  target with vision, both operations: ≥ {TARGET_RTF:.1f}×")
    if "experiment_s" in out:
        rates = ", ".join(f"{m} {r:.1%}" for m, r in out["experiment_success"].items())
        print(f"  experiment 30×2 trials, {out['experiment_workers']} cores: {out['experiment_s']:.1f} s "
              f"(target < {TARGET_EXPERIMENT_S:.0f} s; {rates})")


if __name__ == "__main__":
    main()
