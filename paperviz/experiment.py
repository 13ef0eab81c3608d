"""Monte Carlo success-rate study of the one-handed swing-down, vision against open loop.

Each draw randomises the paper size (A4, A5, B5, Letter), which edge is gripped, the bending
stiffness (±30 %, humidity), the grip's offset along the edge, the camera noise and, now and
then, a finger hiding a dot around the swing. Every draw runs twice, once per trigger mode,
on the same sheet, so the two modes differ only in how they switch. Deterministic: a seed
gives the draws, and each trial's own seed comes from it.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from paperviz.errors import InvalidParameter, PaperVizError
from paperviz.trial import TrialConfig, TrialResult, run_trial

MODES = ("vision", "open-loop")
PAPERS = ("A4", "A5", "B5", "Letter")
OCCLUSION_CHANCE = 0.15
COLOURS = {"vision": "tab:blue", "open-loop": "tab:gray"}


@dataclass(frozen=True)
class Draw:
    index: int
    paper: str
    orientation: str
    stiffness_factor: float
    grip_offset_m: float
    noise_sigma: float
    occlusion: tuple[float, float] | None
    seed: int

    def config(self, mode: str) -> TrialConfig:
        return TrialConfig(
            scenario="one-handed", trigger=mode, paper=self.paper, seed=self.seed, noise_sigma=self.noise_sigma,
            stiffness_factor=self.stiffness_factor, orientation=self.orientation,  # type: ignore[arg-type]
            grip_offset_m=self.grip_offset_m, occlusion=self.occlusion,
        )


def draws(trials: int, seed: int) -> list[Draw]:
    """The randomised conditions of `trials` swing-down trials."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(trials):
        occluded = rng.random() < OCCLUSION_CHANCE
        out.append(Draw(
            index=i,
            paper=str(rng.choice(PAPERS)),
            orientation=str(rng.choice(["short", "long"], p=[0.25, 0.75])),
            stiffness_factor=float(rng.uniform(0.7, 1.3)),
            grip_offset_m=float(rng.uniform(-0.01, 0.01)),
            noise_sigma=float(rng.uniform(0.0, 8.0)),
            occlusion=(float(rng.uniform(1.25, 1.4)), float(rng.uniform(0.05, 0.2))) if occluded else None,
            seed=int(rng.integers(0, 2**31 - 1)),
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


@dataclass(frozen=True)
class Outcome:
    draw: Draw
    mode: str
    success: bool
    failure: str | None


def _run_one(args: tuple[Draw, str]) -> Outcome:
    draw, mode = args
    r: TrialResult = run_trial(draw.config(mode))
    return Outcome(draw, mode, r.success, r.failure)


def run_experiment(
    trials: int, seed: int, *, workers: int | None = None, progress: Callable[[int, int], None] | None = None
) -> list[Outcome]:
    """Run every draw in both modes on `workers` processes (default: every core)."""
    jobs = [(d, m) for d in draws(trials, seed) for m in MODES]
    workers = workers or os.cpu_count() or 1
    outcomes: list[Outcome] = []
    if workers == 1:
        for k, job in enumerate(jobs):
            outcomes.append(_run_one(job))
            if progress:
                progress(k + 1, len(jobs))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for k, out in enumerate(pool.map(_run_one, jobs, chunksize=1)):
                outcomes.append(out)
                if progress:
                    progress(k + 1, len(jobs))
    return outcomes


def summarise(outcomes: Iterable[Outcome]) -> dict:
    """Per mode: success_rate, ci95, trials, failures (reason → count), by_paper (preset → rate)."""
    outcomes = list(outcomes)
    out = {}
    for mode in MODES:
        mine = [o for o in outcomes if o.mode == mode]
        wins = sum(o.success for o in mine)
        failures: dict[str, int] = {}
        for o in mine:
            if not o.success:
                failures[o.failure or "unknown"] = failures.get(o.failure or "unknown", 0) + 1
        by_paper = {}
        for paper in PAPERS:
            sel = [o for o in mine if o.draw.paper == paper]
            if sel:
                by_paper[paper] = sum(o.success for o in sel) / len(sel)
        out[mode] = {
            "success_rate": wins / len(mine) if mine else 0.0,
            "ci95": list(wilson_interval(wins, len(mine))),
            "trials": len(mine),
            "failures": failures,
            "by_paper": by_paper,
        }
    return out


class ChartPathError(PaperVizError):
    """The chart cannot be written at this path (its folder is missing or not writable, or
    the path is a folder)."""

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


def check_plot_path(path: str | Path) -> Path:
    """Raise before any trial runs if plot() could not write there: InvalidParameter for a
    name without an extension matplotlib writes (.png, .pdf, .svg, …), ChartPathError for a
    folder that is missing or not writable."""
    from matplotlib.backend_bases import FigureCanvasBase

    p = Path(path)
    formats = FigureCanvasBase.get_supported_filetypes()
    if p.suffix[1:].lower() not in formats:
        raise InvalidParameter("plot", str(path), "a file name ending in ." + ", .".join(formats))
    if not p.parent.is_dir():
        raise ChartPathError(p, "its folder does not exist (create it first)")
    if p.is_dir():
        raise ChartPathError(p, "is a folder (give the chart a file name)")
    if not os.access(p.parent, os.W_OK | os.X_OK):
        raise ChartPathError(p, "cannot be written: its folder is not writable")
    return p


def plot(summary: dict, path: str) -> None:
    """A bar chart of the success rates with their 95 % intervals, per mode and per paper."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10, 4))
    rates = [summary[m]["success_rate"] for m in MODES]
    lo = [summary[m]["success_rate"] - summary[m]["ci95"][0] for m in MODES]
    hi = [summary[m]["ci95"][1] - summary[m]["success_rate"] for m in MODES]
    ax0.bar(MODES, rates, yerr=[lo, hi], capsize=6, color=[COLOURS[m] for m in MODES])
    ax0.set_ylim(0, 1)
    ax0.set_ylabel("success rate")
    ax0.set_title(f"swing-down, {summary[MODES[0]]['trials']} trials per mode (95 % Wilson)")
    width = 0.38
    x = np.arange(len(PAPERS))
    for j, mode in enumerate(MODES):
        vals = [summary[mode]["by_paper"].get(p, 0.0) for p in PAPERS]
        ax1.bar(x + (j - 0.5) * width, vals, width, label=mode, color=COLOURS[mode])
    ax1.set_xticks(x, PAPERS)
    ax1.set_ylim(0, 1)
    ax1.set_title("by paper size")
    ax1.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
