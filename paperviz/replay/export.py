"""The comparison as a picture for slides: both camera frames at one time, and the tracked
edge's bend of both (aligned) with their difference, the time marked."""

from __future__ import annotations

from paperviz.replay.align import Alignment
from paperviz.replay.compare import compare
from paperviz.replay.recording import Recording
from paperviz.studies.figures import CameraPanel, plot_comparison


def comparison_png(a: Recording, b: Recording | None, alignment: Alignment | None, t: float,
                   dpi: int = 110) -> bytes:
    """PNG bytes: A's (and B's) camera frame at t (B's at its aligned time) above the bend plot
    (drawn by paperviz.studies.figures.plot_comparison)."""
    sides = [("A", a, t)] + ([("B", b, alignment.b_time(t) if alignment else t)] if b is not None else [])
    panels = []
    for name, rec, at in sides:
        shown = rec.image_at(at)
        phase, seen, true = rec.state_at(at)
        panels.append(CameraPanel(name, rec.label, at, None if shown is None else shown[0], phase, true or seen))
    edge = a.edge
    ya = a.traces.bend(edge)
    c = None
    if b is not None and alignment is not None:
        c = compare(a.traces.time_s, ya, b.traces.time_s, b.traces.bend(edge), alignment, a.trigger_s, b.trigger_s)
    return plot_comparison(panels, a.traces.time_s, ya, edge, t, a.trigger_s, c,
                           alignment.align if alignment is not None else None, dpi)
