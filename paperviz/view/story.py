"""What the live page says in words about a run: the events a person follows, and what the
camera can know of the sheet.

`events_text(events)` lists the switches, creases and slips, not the shape changes (the plot
shows them) nor the trigger firings (the switch they end tells them): each switch out of a
straight phase says its trigger's name (t, t1, t2) and what ended it, the camera, a predicted
dot, the oracle, a fixed time or nothing (a timeout); the others how long their phase lasted.
(A log keeps the events' own messages, which the replay parses.)
`camera_sees(shape, edges)` turns the camera's shape, classified from its tracked edges
only, into what it really measured: how those edges look in its picture ("β looks bent
down"), so a status line never shows a camera's "E" beside the sheet's true "A" as if the
camera had seen the whole sheet (in A, α's arch makes the tracked β look bent down in
perspective, though β itself is nearly straight).
"""

from __future__ import annotations

from typing import Iterable, Sequence

EVENTS_SHOWN = 8
TOLD = ("switch", "crease", "slip")
_EDGES = {"alpha": "α", "beta": "β"}
_SEEN_BY = {"camera": "the camera", "predicted dot": "the camera (a hidden dot predicted)",
            "oracle": "the oracle (the simulator's true bend)"}
# The camera's shape letter, from the bends of the edges it tracks (paperviz.paper.shapes):
# the edge that is bent, and which way.
_BENT = {"A": ("alpha", "bent up"), "B": ("alpha", "bent down"), "D": ("beta", "bent up"),
         "E": ("beta", "bent down")}


def events_text(events: Iterable[dict], shown: int = EVENTS_SHOWN) -> str:
    """The last `shown` told events (TrialEvent dicts with their message) as a markdown
    list, one line each, in time order ("—" when none); the named switches (t, t1, t2) are
    always there, however many creases came after them."""
    told = [e for e in events if e["kind"] in TOLD]
    named = [i for i, e in enumerate(told) if e["kind"] == "switch" and e.get("trigger")]
    rest = [i for i in range(len(told)) if i not in named]
    room = max(0, shown - len(named))
    told = [told[i] for i in sorted(named + (rest[-room:] if room else []))]
    if not told:
        return "—"
    return "\n".join(f"- `{e['time_s']:.3f} s` {switch_line(e) if e['kind'] == 'switch' else e['message']}"
                     for e in told)


def switch_line(e: dict) -> str:
    """A switch for a person: "t · swing-down ended: the camera saw β go straight; then
    push", "t2 · pull ended: its fixed time, 0.246 s in; then align-up", "grasp ended after
    0.50 s; then swing-up"."""
    then = f"; then {e['next']}" if e.get("next") else "; the end"
    elapsed, name = e.get("elapsed_s"), e.get("trigger")
    if not name:
        return f"{e['phase']} ended after {elapsed:.2f} s{then}"
    edge = _EDGES.get(str(e.get("edge")), e.get("edge"))
    if e["reason"] == "trigger":
        why = f"{_SEEN_BY.get(str(e.get('source')), e.get('source'))} saw {edge} go straight"
    elif e["reason"] == "open-loop":
        why = f"its fixed time, {elapsed:.3f} s in"
    else:  # the timeout
        why = f"no trigger, {edge} not seen straight in {elapsed:.2f} s: the hand stopped waiting"
    return f"**{name}** · {e['phase']} ended: {why}{then}"


def camera_sees(shape: str | None, edges: Sequence[str]) -> str | None:
    """What the camera measured, in words, from its shape letter and the edges it tracks
    ("alpha", "beta"): "β looks bent up", "β looks straight", "α looks bent down, more
    than β", "α and β look straight"; None without a camera shape."""
    if shape is None or not edges:
        return None
    names = [_EDGES[e] for e in edges]
    bent = _BENT.get(shape)
    if bent is None:
        return " and ".join(names) + (" look straight" if len(names) > 1 else " looks straight")
    edge, way = _EDGES[bent[0]], bent[1]
    others = [n for n in names if n != edge]
    return f"{edge} looks {way}" + (f", more than {others[0]}" if others else "")
