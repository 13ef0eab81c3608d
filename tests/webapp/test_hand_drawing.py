"""The hand in a viser scene: every part drawn, a recording's pads alone, a slipped pad red,
and a frame costing a kilobyte or two on the wire (nothing while the hand holds still)."""

from __future__ import annotations

from types import SimpleNamespace

import msgspec
import numpy as np
import pytest
import viser
from scipy.spatial.transform import Rotation

from paperviz.hand.rig import rig_preset
from paperviz.view.hand_geometry import HandLayout
from webapp.ui.hand import PAD_COLOR, SLIPPED_COLOR, HandDrawing


@pytest.fixture(scope="module")
def server():
    s = viser.ViserServer(port=0, verbose=False)
    yield s
    s.stop()


def _frame(rig, q=None, fingers=True, slipped=()):
    """What HandDrawing reads of a display frame."""
    pads = {}
    for f, p in zip(rig.fingers, rig.pad_poses(q)):
        x, y, z, w = Rotation.from_matrix(p.rotation).as_quat()
        pads[f.name] = ((w, x, y, z), tuple(p.translation))
    points = rig.finger_points(q).astype(np.float32) if fingers else np.zeros((0, 3, 3), dtype=np.float32)
    return SimpleNamespace(fingers=points, pads=pads, slipped=tuple(slipped))


def _wire_bytes(messages) -> int:
    """Bytes of messages as viser encodes them (msgpack with binary buffers)."""
    total = 0
    for m in messages:
        buffers: list = []
        total += len(msgspec.msgpack.encode(m.as_serializable_dict(buffers))) + sum(b.nbytes for b in buffers)
    return total


@pytest.fixture
def sent(server, monkeypatch):
    messages: list = []
    queue = server.scene._queue_scene_message
    monkeypatch.setattr(server.scene, "_queue_scene_message", lambda m: (messages.append(m), queue(m)))
    return messages


@pytest.mark.parametrize("name, parts", [("one-handed", {"palms", "links", "joints", "pads", "arm"}),
                                         ("two-handed", {"palms", "links", "joints", "pads"})])
def test_every_part_is_drawn_and_a_frame_is_small(server, sent, name, parts):
    rig = rig_preset(name)
    hand = HandDrawing(server.scene, f"/{name}", SimpleNamespace(hand=HandLayout.of(rig), finger_names=rig.finger_names))
    assert {h.name.rsplit("/", 1)[1] for h in hand.handles} == parts
    q = rig.home()
    q[0] += 0.2
    if rig.arm is not None:
        q[rig.arm_index] = 0.3
    sent.clear()
    hand.show(_frame(rig, q))
    assert 0 < _wire_bytes(sent) < 2500  # the whole hand, every part moved
    sent.clear()
    hand.show(_frame(rig, q))
    assert sent == []  # held still: nothing to send
    for h in hand.handles:
        h.remove()


def test_a_recording_draws_its_pads_and_a_slip_turns_one_red(server):
    rig = rig_preset("two-handed")
    hand = HandDrawing(server.scene, "/replayed", SimpleNamespace(hand=HandLayout.of(rig), finger_names=rig.finger_names))
    hand.show(_frame(rig, fingers=False, slipped=("right",)))
    visible = {h.name.rsplit("/", 1)[1] for h in hand.handles if h.visible}
    assert visible == {"pads"}
    pads = next(h for h in hand.handles if h.name.endswith("/pads"))
    red = [tuple(c) == SLIPPED_COLOR for c in pads.batched_colors]
    assert red == [False, False, True, True]  # the right hand's two pads
    hand.show(_frame(rig))
    assert all(h.visible for h in hand.handles)
    assert tuple(pads.batched_colors[0]) == PAD_COLOR
    for h in hand.handles:
        h.remove()


def test_tabs_watching_one_run_work_a_frame_out_once(server, monkeypatch):
    import webapp.ui.hand as drawing

    rig = rig_preset("one-handed")
    setup = SimpleNamespace(hand=HandLayout.of(rig), finger_names=rig.finger_names)
    tabs = [HandDrawing(server.scene, f"/tab{i}", setup) for i in range(3)]
    calls = []
    solids = drawing.hand_solids
    monkeypatch.setattr(drawing, "hand_solids", lambda *a: calls.append(a) or solids(*a))
    frame = _frame(rig)
    for tab in tabs:
        tab.show(frame)
    assert len(calls) == 1
    for tab in tabs:
        for h in tab.handles:
            h.remove()
