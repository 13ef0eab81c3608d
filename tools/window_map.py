"""The docs figure: the switching window of both operations on every paper and orientation.

    .venv/bin/python tools/window_map.py                      # docs/window_map.png and .json
    .venv/bin/python tools/window_map.py --papers A4 --out /tmp/map   # a quick look

For each operation (one-handed, two-handed), paper (A4, A5, B5, Letter) and orientation
(short, long) it runs `paperviz.studies.window.scan_window` with the operation's default grid and
1 ms refinement, all on one process pool (every core unless --workers), or as Ray tasks on a
cluster (--cluster ray://HOST:PORT or auto, or PAPERVIZ_CLUSTER; docs/cluster.md), where
--scans-at-once runs that many scans side by side (default: all of them on a cluster, one
locally), so the cluster's CPUs are not left waiting for one scan's batch. The PNG has a row
per operation and trigger (one-handed t; two-handed t1 if the program has it, then t2) and
a bar per paper×orientation: each tested offset coloured by its outcome (a failure kind its
own colour) across to half-way to its neighbours, the window outlined and its width written
beside it; the vision moment is 0. The JSON has every scan (`paperviz window --json`'s
object, or the error of a vision trial that never triggered) and the commit it ran on.
Progress goes to stderr. About 16 × 20 s on two cores.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import Executor, ThreadPoolExecutor
from pathlib import Path

from paperviz.studies.executors import RayExecutor, open_executor
from paperviz.errors import PaperVizError
from paperviz.paper.spec import PRESETS
from paperviz.sim.config import TrialConfig
from paperviz.studies.figures import plot_window_map, window_width
from paperviz.studies.window import DEFAULT_GRIDS, RESOLUTION_S, NoVisionTrigger, scan_window

REPO = Path(__file__).resolve().parents[1]
PAPERS = tuple(p for p in ("A4", "A5", "B5", "Letter") if p in PRESETS)
ORIENTATIONS = ("short", "long")
SCENARIOS = ("one-handed", "two-handed")


def commit() -> str:
    """The commit the scans ran on (with -dirty when the working tree had changes)."""
    try:
        return subprocess.run(["git", "describe", "--always", "--dirty"], cwd=REPO, capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def scan_all(scenarios, papers, orientations, pool: Executor, at_once: int = 1) -> list[dict]:
    """Every scan on pool, at_once of them side by side; the entries in the jobs' order."""
    jobs = [(s, p, o) for s in scenarios for p in papers for o in orientations]

    def one(i: int, scenario: str, paper: str, orientation: str) -> dict:
        label = f"[{i}/{len(jobs)}] {scenario} {paper} {orientation}"
        t0 = time.perf_counter()

        def progress(done: int, total: int, label: str = label) -> None:
            if sys.stderr.isatty():
                print(f"\r{label}: {done}/{total} trials", end="", file=sys.stderr, flush=True)

        config = TrialConfig(scenario=scenario, paper=paper, orientation=orientation)  # type: ignore[arg-type]
        entry = {"scenario": scenario, "paper": paper, "orientation": orientation}
        try:
            scan = scan_window(config, executor=pool, progress=progress)
        except NoVisionTrigger as err:
            entry["error"] = str(err)
            entry["no_trigger"] = {"trigger": err.trigger, "phase": err.phase, "reason": err.reason}
            said = f"error: {err}"
        except PaperVizError as err:
            entry["error"] = str(err)
            said = f"error: {err}"
        else:
            entry.update(scan.to_dict())
            said = "; ".join(f"{name} {window_width(s)}" for name, s in entry["switches"].items())
        end = "\r" if sys.stderr.isatty() else ""
        print(f"{end}{label}: {said} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
        return entry

    with ThreadPoolExecutor(max_workers=max(1, at_once)) as scans:
        return list(scans.map(lambda a: one(*a), [(i, *job) for i, job in enumerate(jobs, 1)]))


def dumps(doc: dict) -> str:
    """The JSON with a line per scan (diffable when the figure is regenerated)."""
    head = {k: v for k, v in doc.items() if k != "scans"}
    lines = ",\n".join(" " + json.dumps(s) for s in doc["scans"])
    return json.dumps(head)[:-1] + ', "scans": [\n' + lines + "\n]}\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(REPO / "docs" / "window_map"), help="path without extension "
                        "(default docs/window_map): writes OUT.png and OUT.json")
    parser.add_argument("--workers", type=int, default=0, help="processes (0: every core)")
    parser.add_argument("--cluster", default=None, help="ray://HOST:PORT, auto or local[:N]: the trials as Ray tasks "
                        "there (default: $PAPERVIZ_CLUSTER, else local processes)")
    parser.add_argument("--scans-at-once", type=int, default=0, help="scans side by side (0: all on a cluster, "
                        "1 locally)")
    parser.add_argument("--papers", nargs="+", default=list(PAPERS), choices=list(PAPERS))
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=list(SCENARIOS))
    parser.add_argument("--orientations", nargs="+", default=list(ORIENTATIONS), choices=list(ORIENTATIONS))
    parser.add_argument("--replot", action="store_true", help="only redraw OUT.png from OUT.json (no trials)")
    args = parser.parse_args()
    out = Path(args.out)
    if not out.parent.is_dir():
        parser.error(f"--out {out}: its folder does not exist")
    if args.replot:
        if not out.with_suffix(".json").is_file():
            parser.error(f"--replot: {out.with_suffix('.json')} does not exist (run without --replot first)")
        plot_window_map(json.loads(out.with_suffix(".json").read_text())["scans"], out.with_suffix(".png"))
        return
    t0 = time.perf_counter()
    workers = args.workers or os.cpu_count() or 1
    with open_executor(args.cluster, workers) as pool:
        on_ray = isinstance(pool, RayExecutor)
        if on_ray:
            workers = pool.cpus()
        at_once = args.scans_at_once or (len(args.scenarios) * len(args.papers) * len(args.orientations) if on_ray
                                         else 1)
        scans = scan_all(args.scenarios, args.papers, args.orientations, pool, at_once)
    wall = time.perf_counter() - t0
    doc = {"commit": commit(), "workers": workers, "cluster": pool.address if on_ray else None, "wall_s": round(wall, 1), "resolution_s": RESOLUTION_S,
           "grids": {s: DEFAULT_GRIDS[s].to_dict() for s in args.scenarios}, "scans": scans}
    out.with_suffix(".json").write_text(dumps(doc))
    plot_window_map(scans, out.with_suffix(".png"))
    print(f"{out.with_suffix('.png')}, {out.with_suffix('.json')}: {len(scans)} scans, "
          f"{sum(s.get('trials', 0) for s in scans)} trials in {wall:.0f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
