"""Trial speed: the runner's real-time factor with vision on, and the 30×2 experiment's wall time.

    .venv/bin/python bench/trial.py          # readable lines
    .venv/bin/python bench/trial.py --json   # one JSON object, last line of stdout
    .venv/bin/python bench/trial.py --quick  # skip the experiment
"""

from __future__ import annotations

import argparse
import json
import time

from paperviz.experiment import run_experiment
from paperviz.trial import TrialConfig, run_trial

TARGET_EXPERIMENT_S = 120.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    parser.add_argument("--quick", action="store_true", help="only the trial runner, not the experiment")
    args = parser.parse_args()

    run_trial(TrialConfig("one-handed", "vision", "A4"))  # compile
    rtf = {}
    for scenario in ("one-handed", "two-handed"):
        for mode in ("vision", "open-loop"):
            r = run_trial(TrialConfig(scenario, mode, "A4"))  # type: ignore[arg-type]
            rtf[f"{scenario}/{mode}"] = round(r.rtf, 3)
    out = {"rtf_vision": rtf["one-handed/vision"], "rtf": rtf}
    if not args.quick:
        t0 = time.perf_counter()
        run_experiment(30, 0)
        out["experiment_s"] = round(time.perf_counter() - t0, 1)
        out["experiment_target_s"] = TARGET_EXPERIMENT_S
    if args.json:
        print(json.dumps(out))
        return
    for k, v in rtf.items():
        print(f"  trial {k:<22} {v:5.2f}× real time")
    if "experiment_s" in out:
        print(f"  experiment 30×2 trials, both cores: {out['experiment_s']:.1f} s (target < {TARGET_EXPERIMENT_S:.0f} s)")


if __name__ == "__main__":
    main()
