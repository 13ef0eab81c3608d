"""Every figure paperviz draws (matplotlib, imported when a figure is drawn: it is heavy):
the experiment's success rates (`plot_experiment`), the switching window (`plot_window`; of
many scans, `plot_window_map`, tools/window_map.py's), a fit's traces (`plot_fit`), and the
replay's comparison for slides (`plot_comparison`, from data paperviz.replay.export
gathers). `check_plot_path` says before any work whether a chart can be written at a path.
The CLI, the replay and the tools call these; the studies only compute."""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, Sequence

import numpy as np

from paperviz.errors import InvalidParameter, PaperVizError
from paperviz.studies.experiment import COLOURS, MODES, PAPERS, SEED_OPERATION, seed_figures
from paperviz.studies.fit.parameters import PARAMETERS
from paperviz.studies.fit.solve import FitResult
from paperviz.studies.fit.target import BEND_VALID_RAD, measured
from paperviz.studies.traces import resample
from paperviz.studies.window import DEFAULT_GRIDS, OUTCOME_COLOURS, WindowScan, describe_window, outcome_colour


def _pyplot():  # type: ignore[no-untyped-def]
    """matplotlib's pyplot on the Agg backend (files, no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


class ChartPathError(PaperVizError):
    """The chart cannot be written at this path (its folder is missing or not writable, or
    the path is a folder)."""

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


def check_plot_path(path: str | Path) -> Path:
    """Raise before any trial runs if a figure could not be written there: InvalidParameter for a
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


def _errors(rate: float, ci: Sequence[float]) -> tuple[float, float]:
    return (rate - ci[0], ci[1] - rate)


def plot_experiment(summary: dict, path: str) -> None:
    """Bars of the success rates with their 95 % intervals per operation and mode, the seed
    paper's figures (30 real trials, one hand) beside them as markers with theirs; and the
    rates per paper size."""
    plt = _pyplot()
    per_op = summary.get("operations") or {summary.get("operation", SEED_OPERATION): summary}
    ops = list(per_op)
    seed = summary.get("seed") or seed_figures()
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4.2))
    width = 0.8 / len(MODES)
    x = np.arange(len(ops))
    for j, mode in enumerate(MODES):
        rates = [per_op[op][mode]["success_rate"] for op in ops]
        err = np.array([_errors(per_op[op][mode]["success_rate"], per_op[op][mode]["ci95"]) for op in ops]).T
        at = x + (j - (len(MODES) - 1) / 2) * width
        ax0.bar(at, rates, width, yerr=err, capsize=5, color=COLOURS[mode], label=f"{mode} (simulated)")
        if seed.get("operation") in ops and mode in seed:
            k = ops.index(seed["operation"])
            s = seed[mode]
            ax0.errorbar([at[k] + 0.25 * width], [s["success_rate"]],
                         yerr=np.array(_errors(s["success_rate"], s["ci95"]))[:, None], fmt="D", color="black",
                         ecolor="black", capsize=4, markersize=6,
                         label="seed paper, 30 real trials" if j == 0 else None)
    ax0.set_xticks(x, ops)
    ax0.set_ylim(0, 1.05)
    ax0.set_ylabel("success rate")
    trials = per_op[ops[0]][MODES[0]]["trials"]
    ax0.set_title(f"{trials} draws per operation, each in every mode (95 % Wilson)")
    ax0.legend(loc="lower right", fontsize=8)
    px = np.arange(len(PAPERS))
    bars = [(op, mode) for op in ops for mode in MODES]
    w = 0.8 / len(bars)
    for j, (op, mode) in enumerate(bars):
        vals = [per_op[op][mode]["by_paper"].get(p, 0.0) for p in PAPERS]
        ax1.bar(px + (j - (len(bars) - 1) / 2) * w, vals, w, label=f"{op} {mode}" if len(ops) > 1 else mode,
                color=COLOURS[mode], alpha=1.0 if op == ops[0] else 0.55, hatch=None if op == ops[0] else "//")
    ax1.set_xticks(px, PAPERS)
    ax1.set_ylim(0, 1.05)
    ax1.set_title("by paper size")
    ax1.legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.09))  # below: clear of the bars
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_window(scan: WindowScan, path: str) -> None:
    """The outcome against the offset per trigger: a strip of coloured markers (success
    green, each failure kind its own colour), the window shaded with its width, the vision
    moment at 0 marked."""
    plt = _pyplot()
    from matplotlib.lines import Line2D

    rows = list(scan.switches.values())
    fig, axes = plt.subplots(len(rows), 1, figsize=(10, 1.2 + 1.5 * len(rows)), squeeze=False)
    seen: dict[str, None] = {}
    for ax, t in zip(axes[:, 0], rows):
        x = [o * 1000 for o in t.offsets_s]
        for o in t.outcomes:
            seen.setdefault(o)
        ax.scatter(x, [0] * len(x), c=[outcome_colour(o) for o in t.outcomes], s=60, marker="s", zorder=3,
                   edgecolors="none")
        if t.window_s is not None:
            lo, hi = t.window_s[0] * 1000, t.window_s[1] * 1000
            ax.axvspan(lo, hi, color=OUTCOME_COLOURS["success"], alpha=0.18, zorder=1)
            label = f"{'≥ ' if any(t.open_ends) else ''}{t.window_ms:.0f} ms"
            ax.text((lo + hi) / 2, 0.55, label, ha="center", va="center", fontsize=10,
                    bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 1.5})
        ax.axvline(0, color="k", lw=1, ls="--", zorder=2)
        ax.text(0, -0.7, f" vision {t.trigger_s:.3f} s", fontsize=8, va="center")
        ax.set_ylim(-1, 1)
        ax.set_yticks([])
        ax.set_ylabel(f"{t.trigger}\n({t.phase})", rotation=0, ha="right", va="center")
        ax.set_title(describe_window(t), fontsize=9)
    axes[-1, 0].set_xlabel("switch offset from the vision trigger (ms)")
    fig.suptitle(f"switching window: {scan.scenario}, {scan.paper} ({scan.orientation} edge along α)")
    order = sorted(seen, key=lambda o: (o != "success", o))
    handles = [Line2D([], [], ls="", marker="s", color=outcome_colour(o), label=o) for o in order]
    fig.legend(handles=handles, loc="lower center", ncol=max(1, len(handles)), frameon=False)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_fit(result: FitResult, path: str | Path) -> None:
    """Both traces per tracked edge over the whole recording: the recording's, the simulation
    at the start and with the fitted parameters (same switches); the span not compared
    shaded, the recording's switch and the fit's trigger marked; the values and the residual
    before and after in the title."""
    plt = _pyplot()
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


@dataclass(frozen=True)
class CameraPanel:
    """One recording's camera frame for the comparison: its name (A, B) and label, the time
    shown (s, its own clock), the frame (H, W, 3) uint8 or None, and the phase and shape then."""

    name: str
    label: str
    time_s: float
    image: np.ndarray | None
    phase: str | None
    shape: str | None


class BendComparison(Protocol):
    """B's bend on A's times (paperviz.replay.compare.Comparison)."""

    time_s: np.ndarray
    b: np.ndarray
    difference: np.ndarray


TITLE_CHARS = 62  # a camera panel's title wrapped at this many characters: half a 10-inch figure at 9 pt
BEND_MARGIN = 0.12  # the bend axis reaches this fraction beyond the data, each way
MIN_BEND_RAD = 0.1  # and at least ± this (a flat trace is not blown up to fill the chart)


def bend_limits(*series: np.ndarray) -> tuple[float, float]:
    """The bend axis's (low, high) in rad: every finite value of the series (and 0) inside, a
    margin beyond them, at least ±MIN_BEND_RAD."""
    finite = np.concatenate([np.asarray(x, dtype=np.float64)[np.isfinite(x)] for x in series] + [np.zeros(1)])
    lo, hi = float(finite.min()), float(finite.max())
    pad = BEND_MARGIN * max(hi - lo, 2 * MIN_BEND_RAD)
    return min(lo - pad, -MIN_BEND_RAD), max(hi + pad, MIN_BEND_RAD)


def comparison_figure(panels: Sequence[CameraPanel], time_s: np.ndarray, bend: np.ndarray, edge: str, t: float,
                      trigger_s: float | None, comparison: BendComparison | None = None,
                      caption: str | None = None, dpi: int = 110):  # type: ignore[no-untyped-def]
    """The matplotlib figure: the panels' camera frames (titles wrapped to fit their half)
    above A's bend of edge (time_s, bend: (K,) on A's clock), with B's aligned bend and the
    difference when compared, A's trigger and the time t marked, the axis scaled to the data;
    caption (the alignment in words) above the plot. A solid and wide, B dashed and narrow on
    top of it, so two equal traces both show."""
    import textwrap

    plt = _pyplot()
    fig = plt.figure(figsize=(10, 7.2), dpi=dpi, layout="constrained")
    grid = fig.add_gridspec(2, len(panels), height_ratios=[1.1, 1.0])
    for k, panel in enumerate(panels):
        ax = fig.add_subplot(grid[0, k])
        if panel.image is not None:
            ax.imshow(panel.image)
        else:
            ax.text(0.5, 0.5, "no camera frames", ha="center", va="center", transform=ax.transAxes)
        title = textwrap.fill(f"{panel.name}: {panel.label}", TITLE_CHARS * (2 if len(panels) == 1 else 1))
        ax.set_title(f"{title}\nt = {panel.time_s:.3f} s · {panel.phase or '—'} · shape {panel.shape or '—'}",
                     fontsize=9)
        ax.axis("off")
    ax = fig.add_subplot(grid[1, :])
    shown = [bend]
    ax.plot(time_s, bend, color="#1f77b4", lw=3.4, alpha=0.75, label=f"A ({edge})", zorder=2)
    if comparison is not None:
        c = comparison
        ax.plot(c.time_s, c.b, color="#d62728", lw=1.6, ls=(0, (5, 3)), label="B (aligned)", zorder=3)
        ax.plot(c.time_s, c.difference, color="#555555", lw=1.0, ls=":", label="A − B", zorder=2)
        shown += [c.b, c.difference]
    if caption:
        ax.set_title(textwrap.fill(caption, 120), fontsize=9, loc="left")
    if trigger_s is not None:
        ax.axvline(trigger_s, color="#1f77b4", lw=0.8, ls=":")
    ax.axvline(t, color="#f5a623", lw=1.5)
    ax.axhline(0.0, color="#999999", lw=0.6)
    ax.set_ylim(*bend_limits(*shown))
    ax.set_xlabel("time (s, A's clock)")
    ax.set_ylabel("bend (rad)")
    ax.legend(loc="best", fontsize=8)
    return fig


def plot_comparison(panels: Sequence[CameraPanel], time_s: np.ndarray, bend: np.ndarray, edge: str, t: float,
                    trigger_s: float | None, comparison: BendComparison | None = None, caption: str | None = None,
                    dpi: int = 110) -> bytes:
    """PNG bytes of comparison_figure (same arguments)."""
    plt = _pyplot()
    fig = comparison_figure(panels, time_s, bend, edge, t, trigger_s, comparison, caption, dpi)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


SKIPPED_COLOUR = "0.88"  # the window map's offsets before the phase starts


def window_width(s: dict) -> str:
    """A scan's window (`paperviz window --json`'s object of one trigger) in a few words."""
    if s["window_s"] is None:
        return "no window"
    lo, hi = (f"{x * 1000:+.0f}" for x in s["window_s"])
    return f"{'≥' if any(s['open_ends']) else ''}{s['window_ms']:.0f} ms ({lo} … {hi} ms)"


def plot_window_map(scans: list[dict], path: str | Path) -> None:
    """The switching window of many scans (tools/window_map.py, docs/window_map.png): a row per
    operation and trigger, a bar per paper×orientation, each offset coloured by its outcome
    across to half-way to its neighbours, the window outlined, its width beside it."""
    plt = _pyplot()
    from matplotlib.patches import Patch, Rectangle

    rows: list[tuple[str, str]] = []  # (scenario, trigger) in program order
    for s in scans:
        for name in s.get("switches", {}):
            if (s["scenario"], name) not in rows:
                rows.append((s["scenario"], name))
    for scenario in dict.fromkeys(s["scenario"] for s in scans):  # an operation whose every scan failed
        if not any(r[0] == scenario for r in rows):
            rows.append((scenario, "?"))
    bars = list(dict.fromkeys((s["paper"], s["orientation"]) for s in scans))
    fig, axes = plt.subplots(len(rows), 1, figsize=(11, 1.4 + 0.42 * len(bars) * len(rows)), squeeze=False)
    seen: dict[str, None] = {}
    skipped = False
    for ax, (scenario, name) in zip(axes[:, 0], rows):
        grid = DEFAULT_GRIDS[scenario]
        lo_ms, hi_ms = grid.from_s * 1000, grid.to_s * 1000
        for y, (paper, orientation) in enumerate(bars):
            entry = next((s for s in scans if (s["scenario"], s["paper"], s["orientation"]) ==
                          (scenario, paper, orientation)), None)
            if entry is None:
                continue
            scan = entry.get("switches", {}).get(name)
            if scan is None:
                nt = entry.get("no_trigger")
                why = (f"no vision moment: {nt['trigger']} {'timed out' if nt['reason'] == 'timeout' else 'never reached'}"
                       " in the vision trial" if nt else entry.get("error", "not scanned")[:90])
                ax.text(lo_ms, y, "  " + why, va="center", fontsize=7.5, color="0.3")
                ax.text(hi_ms + (hi_ms - lo_ms) * 0.01, y, "no scan", va="center", fontsize=7.5)
                continue
            xs = [o * 1000 for o in scan["offsets_s"]]
            first = scan.get("phase_start", False)  # the lowest offset is the phase's first step
            edges = [xs[0] if first else xs[0] - (xs[1] - xs[0]) / 2 if len(xs) > 1 else xs[0] - 1]
            edges += [(a + b) / 2 for a, b in zip(xs, xs[1:])]
            edges += [xs[-1] + (xs[-1] - xs[-2]) / 2 if len(xs) > 1 else xs[-1] + 1]
            for a, b, outcome in zip(edges, edges[1:], scan["outcomes"]):
                seen.setdefault(outcome)
                ax.add_patch(Rectangle((a, y - 0.35), b - a, 0.7, color=outcome_colour(outcome), lw=0))
            if scan.get("skipped_offsets_s"):  # before the phase starts: no switch possible
                ax.add_patch(Rectangle((lo_ms, y - 0.35), edges[0] - lo_ms, 0.7, color=SKIPPED_COLOUR, lw=0))
                skipped = True
            if scan["window_s"] is not None:
                w0, w1 = (x * 1000 for x in scan["window_s"])
                ax.add_patch(Rectangle((w0, y - 0.42), max(w1 - w0, 0.3), 0.84, fill=False, ec="k", lw=1.2))
            ax.text(hi_ms + (hi_ms - lo_ms) * 0.01, y, window_width(scan), va="center", fontsize=7.5)
        ax.axvline(0, color="k", ls="--", lw=0.8)
        ax.set_xlim(lo_ms, hi_ms)
        ax.set_ylim(len(bars) - 0.5, -0.5)
        ax.set_yticks(range(len(bars)), [f"{p} {o}" for p, o in bars], fontsize=8)
        ax.set_title(f"{scenario}, trigger {name}", fontsize=10, loc="left")
        ax.set_xlabel("switch offset from the vision trigger (ms)", fontsize=8)
    order = sorted(seen, key=lambda o: (o != "success", o))
    handles = [Patch(color=outcome_colour(o), label=o) for o in order]
    if skipped:
        handles.append(Patch(color=SKIPPED_COLOUR, label="before the phase starts"))
    handles.append(Patch(fill=False, ec="k", label="window (around 0)"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False, fontsize=8)
    fig.suptitle("switching window per paper and orientation (the window outlined; 0 = the vision trigger)")
    fig.tight_layout(rect=(0, 0.04, 0.9, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
