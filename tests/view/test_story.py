"""The live page's words: the events a person follows, and what the camera can know."""

from __future__ import annotations

from paperviz.sim.frames import TrialEvent
from paperviz.view.story import camera_sees, events_text


def _event(time_s: float, kind: str, **detail) -> dict:
    e = TrialEvent(time_s, kind, detail)
    return {"message": e.message, **e.to_dict()}


def test_the_events_list_tells_each_switch_once_not_the_firings_nor_the_shapes():
    events = [
        _event(0.5, "switch", phase="grasp", reason="duration", edge=None, trigger=None, source=None, elapsed_s=0.5,
               next="swing-up"),
        _event(0.6, "shape", shape="D", previous="C"),
        _event(1.356, "trigger", edge="beta", reason="lead", bend=0.9, source="camera", trigger="t", phase="swing-down"),
        _event(1.356, "switch", phase="swing-down", reason="trigger", edge="beta", trigger="t", source="camera",
               elapsed_s=0.155, next="push"),
    ]
    lines = events_text(events).splitlines()
    assert lines == ["- `0.500 s` grasp ended after 0.50 s; then swing-up",
                     "- `1.356 s` **t** · swing-down ended: the camera saw β go straight; then push"]
    assert events_text([]) == "—"
    creases = [_event(1.5 + i / 100, "crease", x_m=0.0, y_m=0.0, angle_rad=1.0, fold=i) for i in range(9)]
    kept = events_text(events + creases).splitlines()  # the trigger's switch stays in sight
    assert len(kept) == 8 and "**t** · swing-down" in kept[0] and all("crease at" in k for k in kept[1:])


def test_a_switch_says_what_ended_it_a_timeout_a_fixed_time_or_a_predicted_dot():
    def line(**detail) -> str:
        base = {"phase": "swing-down", "edge": "beta", "trigger": "t", "elapsed_s": 0.22, "next": "push"}
        return events_text([_event(1.4, "switch", **{**base, **detail})])

    assert "**t** · swing-down ended: no trigger, β not seen straight" in line(reason="timeout", source=None)
    assert "its fixed time, 0.220 s in" in line(reason="open-loop", source="fixed time")
    assert "the camera (a hidden dot predicted) saw β go straight" in line(reason="trigger", source="predicted dot")
    assert "oracle" in line(reason="trigger", source="oracle")
    # The log keeps its own line, the one the replay parses.
    assert _event(1.4, "switch", phase="swing-down", reason="trigger", trigger="t")["message"] == \
        "phase swing-down ended at 1.400 s (trigger t)"


def test_the_camera_says_only_what_its_tracked_edges_show():
    # One hand: the camera tracks β alone (in A, α's arch makes β look bent down: "E").
    assert camera_sees("E", ("beta",)) == "β looks bent down" and camera_sees("D", ("beta",)) == "β looks bent up"
    assert camera_sees("C", ("beta",)) == "β looks straight"
    assert camera_sees("A", ("alpha", "beta")) == "α looks bent up, more than β"
    assert camera_sees("C", ("alpha", "beta")) == "α and β look straight"
    assert camera_sees(None, ("beta",)) is None and camera_sees("C", ()) is None
