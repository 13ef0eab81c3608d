"""The comparison as a picture for slides: both camera frames at one time, and the tracked
edge's bend of both (aligned) with their difference, the time marked."""

from __future__ import annotations

import io

import numpy as np

from paperviz.replay.align import Alignment
from paperviz.replay.compare import compare
from paperviz.replay.recording import Recording


def comparison_png(a: Recording, b: Recording | None, alignment: Alignment | None, t: float,
                   dpi: int = 110) -> bytes:
    """PNG bytes: A's (and B's) camera frame at t (B's at its aligned time) above the bend plot."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sides = [("A", a, t)] + ([("B", b, alignment.b_time(t) if alignment else t)] if b is not None else [])
    fig = plt.figure(figsize=(10, 7.2), dpi=dpi)
    grid = fig.add_gridspec(2, len(sides), height_ratios=[1.1, 1.0])
    for k, (name, rec, at) in enumerate(sides):
        ax = fig.add_subplot(grid[0, k])
        shown = rec.image_at(at)
        if shown is not None:
            ax.imshow(shown[0])
        else:
            ax.text(0.5, 0.5, "no camera frames", ha="center", va="center", transform=ax.transAxes)
        phase, seen, true = rec.state_at(at)
        ax.set_title(f"{name}: {rec.label}\nt = {at:.3f} s · {phase or '—'} · shape {true or seen or '—'}", fontsize=9)
        ax.axis("off")
    ax = fig.add_subplot(grid[1, :])
    edge = a.edge
    ya = a.bend(edge)
    ax.plot(a.traces.time_s, ya, color="#1f77b4", lw=1.8, label=f"A ({edge})")
    if b is not None and alignment is not None:
        c = compare(a.traces.time_s, ya, b.traces.time_s, b.bend(edge), alignment, a.trigger_s, b.trigger_s)
        ax.plot(c.time_s, c.b, color="#d62728", lw=1.8, label="B (aligned)")
        ax.plot(c.time_s, c.difference, color="#555555", lw=1.0, ls="--", label="A − B")
        if c.trigger_gap_s is not None:
            ax.text(0.01, 0.95, f"B's trigger {c.trigger_gap_s * 1e3:+.1f} ms from A's (aligned at {alignment.align})",
                    transform=ax.transAxes, va="top", fontsize=9)
    if a.trigger_s is not None:
        ax.axvline(a.trigger_s, color="#1f77b4", lw=0.8, ls=":")
    ax.axvline(t, color="#f5a623", lw=1.5)
    ax.axhline(0.0, color="#999999", lw=0.6)
    ax.set_ylim(-3, 3)
    ax.set_xlabel("time (s, A's clock)")
    ax.set_ylabel("bend (rad)")
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()
