"""Two recordings on one clock: the events that mark a timeline, and aligning at one of them.

A recording's events become timeline marks (phase switches, trigger firings, shape changes,
creases, slips). Two recordings are aligned at an anchor — the start, the trigger (the first
switch a straight edge caused), a phase switch, or a shape change — plus a fine offset: the
shared clock runs in the first recording's time, and the second shows

    t_b = t_a − anchor_a + anchor_b + offset_s

so at the anchor both show their own anchoring event, and the offset slides the second by
hand (positive: the second is shown later in its own trial).
"""

from __future__ import annotations

from dataclasses import dataclass

from paperviz.errors import InvalidParameter

MARK_KINDS = ("switch", "trigger", "shape", "crease", "slip")
STRAIGHT_REASONS = ("trigger", "open-loop", "timeout")


@dataclass(frozen=True)
class Mark:
    """An event on a recording's timeline: time_s (s of trial time), kind (MARK_KINDS), label
    (a few words), and what it names: the phase that ended, the shape reached, the edge, the
    fold that creased (its index among the sheet model's folds; None in a log older than
    the crease events' `fold`, docs/log-format.md)."""

    time_s: float
    kind: str
    label: str
    phase: str | None = None
    shape: str | None = None
    reason: str | None = None
    fold: int | None = None

    def to_dict(self) -> dict:
        return {k: v for k, v in {"time_s": round(self.time_s, 6), "kind": self.kind, "label": self.label,
                                  "phase": self.phase, "shape": self.shape, "reason": self.reason,
                                  "fold": self.fold}.items()
                if v is not None}


def anchors(marks: list[Mark]) -> list[str]:
    """The alignments these marks allow: "start", "trigger" when a straight-edge switch
    happened, "switch:<phase>" for each phase switch, "shape:<X>" for each shape reached."""
    out = ["start"]
    if any(m.kind == "switch" and m.reason in STRAIGHT_REASONS for m in marks):
        out.append("trigger")
    for m in marks:
        a = f"switch:{m.phase}" if m.kind == "switch" else f"shape:{m.shape}" if m.kind == "shape" else None
        if a is not None and a not in out:
            out.append(a)
    return out


def anchor_time(marks: list[Mark], align: str, start_s: float = 0.0) -> float | None:
    """The time (s) of the anchor named align in these marks (its first occurrence), or None
    when the recording has no such event. start_s: the recording's first time."""
    if align == "start":
        return start_s
    if align == "trigger":
        return next((m.time_s for m in marks if m.kind == "switch" and m.reason in STRAIGHT_REASONS), None)
    kind, _, what = align.partition(":")
    if kind == "switch" and what:
        return next((m.time_s for m in marks if m.kind == "switch" and m.phase == what), None)
    if kind == "shape" and what:
        return next((m.time_s for m in marks if m.kind == "shape" and m.shape == what), None)
    raise InvalidParameter("align", align, "'start', 'trigger', 'switch:<phase>' or 'shape:<A–E>'")


@dataclass(frozen=True)
class Alignment:
    """How the second recording follows the first's clock: t_b = t_a + shift_s, with
    shift_s = anchor_b − anchor_a + offset_s."""

    align: str
    anchor_a_s: float
    anchor_b_s: float
    offset_s: float = 0.0

    @property
    def shift_s(self) -> float:
        return self.anchor_b_s - self.anchor_a_s + self.offset_s

    def b_time(self, t_a: float) -> float:
        return t_a + self.shift_s

    def a_time(self, t_b: float) -> float:
        return t_b - self.shift_s

    def b_shown(self, t_a: float, start_b_s: float, end_b_s: float) -> float:
        """The second's time to show at t_a: b_time kept within its recording [start_b_s,
        end_b_s] (s), so before it starts it shows its first frame (never a time before its
        trial began, when nothing of it would be drawn), after it ends its last."""
        return min(max(self.b_time(t_a), start_b_s), end_b_s)


def _ms(seconds: float) -> str:
    return f"{abs(seconds) * 1e3:.1f} ms"


def trigger_sentence(alignment: Alignment, trigger_a_s: float, trigger_b_s: float) -> str:
    """What the two triggers' times are and how far apart the alignment puts them, in words a
    slide can carry: each one's own trial time, the shift the alignment applies (t_b = t_a +
    shift_s), and the gap that leaves on the first's clock (exactly 0 when aligned at the
    trigger without an offset)."""
    anchor = "the start" if alignment.align == "start" else "the trigger" if alignment.align == "trigger" \
        else alignment.align.replace(":", " ")
    shift = alignment.shift_s
    clock = "B's clock = A's" + ("" if abs(shift) < 5e-5 else f" {'+' if shift > 0 else '−'} {_ms(shift)}")
    on_a = alignment.a_time(trigger_b_s)
    gap = on_a - trigger_a_s
    when = "at the same moment as A's" if abs(gap) < 5e-5 else f"{_ms(gap)} {'after' if gap > 0 else 'before'} A's"
    return (f"A's trigger at {trigger_a_s:.3f} s, B's at {trigger_b_s:.3f} s (each in its own trial). "
            f"Aligned at {anchor}: {clock}, so B's trigger comes {when} (at {on_a:.3f} s on A's clock).")


def align(marks_a: list[Mark], marks_b: list[Mark], how: str = "start", offset_s: float = 0.0,
          start_a_s: float = 0.0, start_b_s: float = 0.0) -> Alignment:
    """Align b to a at the anchor `how` (see the module docstring); InvalidParameter when
    either recording lacks that event (the message says which)."""
    a = anchor_time(marks_a, how, start_a_s)
    b = anchor_time(marks_b, how, start_b_s)
    if a is None or b is None:
        which = "the first recording" if a is None else "the second recording"
        raise InvalidParameter("align", how, f"an event both recordings have ({which} has none)")
    return Alignment(how, a, b, float(offset_s))
