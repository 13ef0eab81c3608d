"""The snapshot stage: a frame owns its arrays and carries the events since the last one."""

from __future__ import annotations

import numpy as np

from paperviz.sim.config import TrialConfig
from paperviz.sim.frames import TrialEvent


def _take(parts, shape: str = "C"):
    state = parts.physics.state
    c, _ = parts.truth.observe(state.time_s, state.particle_q)
    command = parts.runner.targets(state.time_s)
    return parts.snapshot.take("grasp", command, parts.hand.drive.pose(), None, shape, c, None, []), command


def test_a_frame_owns_its_arrays_nothing_that_moves_on_changes_it(assembled):
    parts = assembled(TrialConfig("one-handed", "open-loop", "paper-sim"))
    frame, command = _take(parts)
    q, joints, commanded = frame.particle_q.copy(), frame.joints.position.copy(), dict(frame.command)
    pads = {k: p.translation.copy() for k, p in frame.pads.items()}
    state = parts.physics.state
    assert not np.shares_memory(frame.particle_q, state.particle_q)
    # The trial goes on: the sheet moves, the joints move, the command changes.
    state.particle_q[:, 2] += 0.01
    jump = {"pitch_rad": -0.5, "push_m": 0.0}
    for i in range(20):
        parts.hand.step(command, jump, i * 1e-3, (i + 1) * 1e-3)
    command["pitch_rad"] = command["pitch_rad"] - 0.5
    np.testing.assert_array_equal(frame.particle_q, q)
    np.testing.assert_array_equal(frame.joints.position, joints)
    assert not np.allclose(parts.hand.drive.q, joints)
    assert frame.command == commanded
    for k, p in frame.pads.items():
        np.testing.assert_array_equal(p.translation, pads[k])
    assert all(isinstance(v, float) for v in frame.reached.values())  # plain numbers, not the drive's


def test_a_frame_carries_the_events_since_the_last_and_a_shape_event_when_the_shape_changed(assembled):
    parts = assembled(TrialConfig("one-handed", "open-loop", "paper-sim"))
    parts.events.append(TrialEvent(0.0, "switch", {"phase": "grasp", "reason": "duration"}))
    first, _ = _take(parts, "C")
    assert [e.kind for e in first.events] == ["switch", "shape"]
    assert first.events[1].detail == {"shape": "C", "previous": None}
    assert parts.events == []  # handed on with the frame
    same, _ = _take(parts, "C")
    assert same.events == ()
    changed, _ = _take(parts, "D")
    assert [(e.kind, e.detail["shape"], e.detail["previous"]) for e in changed.events] == [("shape", "D", "C")]
    assert changed.camera and changed.phase == "grasp"
