"""The comparison as a picture for slides: both camera frames at one time, and the tracked
edge's bend of both (aligned) with their difference, the time marked, and the alignment in
words (replay.align.trigger_sentence)."""

from __future__ import annotations

from paperviz.replay.align import Alignment, trigger_sentence
from paperviz.replay.compare import compare
from paperviz.replay.recording import Recording
from paperviz.studies.figures import CameraPanel, comparison_figure, plot_comparison


def _arguments(a: Recording, b: Recording | None, alignment: Alignment | None, t: float) -> tuple:
    """What the figure shows at A's time t: the camera panels (B's at its aligned time, kept
    within its recording), A's bend, the comparison and the caption."""
    shown_b = alignment.b_shown(t, b.start_s, b.end_s) if b is not None and alignment is not None else t
    sides = [("A", a, t)] + ([("B", b, shown_b)] if b is not None else [])
    panels = []
    for name, rec, at in sides:
        shown = rec.image_at(at)
        phase, seen, true = rec.state_at(at)
        panels.append(CameraPanel(name, rec.label, at, None if shown is None else shown[0], phase, true or seen))
    edge = a.edge
    ya = a.traces.bend(edge)
    c, caption = None, None
    if b is not None and alignment is not None:
        c = compare(a.traces.time_s, ya, b.traces.time_s, b.traces.bend(edge), alignment, a.trigger_s, b.trigger_s)
        if a.trigger_s is not None and b.trigger_s is not None:
            caption = trigger_sentence(alignment, a.trigger_s, b.trigger_s)
    return panels, a.traces.time_s, ya, edge, t, a.trigger_s, c, caption


def comparison(a: Recording, b: Recording | None, alignment: Alignment | None, t: float, dpi: int = 110):  # type: ignore[no-untyped-def]
    """The matplotlib figure of comparison_png (for a caller that draws on it or checks it)."""
    return comparison_figure(*_arguments(a, b, alignment, t), dpi=dpi)


def comparison_png(a: Recording, b: Recording | None, alignment: Alignment | None, t: float,
                   dpi: int = 110) -> bytes:
    """PNG bytes: A's (and B's) camera frame at t (B's at its aligned time) above the bend plot
    (drawn by paperviz.studies.figures.plot_comparison)."""
    return plot_comparison(*_arguments(a, b, alignment, t), dpi=dpi)
