"""The snapshot stage: a camera frame's `TrialFrame`, a copy of what the other stages hold
now, so that nothing downstream (a queue, a recorder, a websocket) changes under it."""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from paperviz.hand.drive import OneHandDrive, TwoHandDrive
from paperviz.hand.rig import Rig
from paperviz.paper.shapes import EdgeCurvatures
from paperviz.paper.state import SheetState
from paperviz.sim.frames import HandSnapshot, JointSample, TrialEvent, TrialFrame
from paperviz.vision.pipeline import VisionResult
from paperviz.vision.render import Occluder


def pose_values(pose: Mapping[str, object]) -> dict[str, object]:
    """A reached pose with plain floats (two hands: (left, right) tuples), owned by the caller."""
    return {k: (float(v) if np.ndim(v) == 0 else tuple(float(x) for x in np.ravel(v))) for k, v in pose.items()}


class SnapshotStage:
    """Frames of state (the sheet) and drive (rig's joints, in the order of joint_names),
    each finger carried grip_offset_m along x and, two hands, by its wrist carriage.

    take(...) adds a "shape" event when the shape changed since the last frame and hands the
    frame the events gathered since the previous one (events is emptied).
    """

    def __init__(self, state: SheetState, drive: OneHandDrive | TwoHandDrive, rig: Rig,
                 joint_names: tuple[str, ...], grip_offset_m: float, events: list[TrialEvent]) -> None:
        self.state, self.drive, self.rig, self.joint_names = state, drive, rig, joint_names
        self._events = events
        self._offset = np.array([grip_offset_m, 0.0, 0.0])
        # finger index → the joints (x, z) of the wrist carriage that carries it (two hands).
        self._carried = {i: (joint_names.index(f"{side}-wrist/x"), joint_names.index(f"{side}-wrist/z"))
                         for i, f in enumerate(rig.finger_names)
                         for side in ("left", "right") if f.startswith(side) and f"{side}-wrist/x" in joint_names}
        self._last_shape: str | None = None

    def take(self, phase: str, command: Mapping[str, float], reached: Mapping[str, object],
             vision: VisionResult | None, shape: str, curvatures: EdgeCurvatures, frame: np.ndarray | None,
             occluders: Sequence[Occluder], camera: bool = True) -> TrialFrame:
        """The frame now, in phase (its name, "done" after the program); camera: False for a
        last frame between two camera frames (the trial ended there)."""
        state = self.state
        events = self._events
        if shape != self._last_shape:
            events.append(TrialEvent(state.time_s, "shape", {"shape": shape, "previous": self._last_shape}))
            self._last_shape = shape
        drive = self.drive
        q = drive.q
        shifts = np.tile(self._offset, (len(self.rig.fingers), 1))
        for i, (jx, jz) in self._carried.items():  # a wrist carriage carries its fingers
            shifts[i, 0] += q[jx]
            shifts[i, 2] += q[jz]
        taken = tuple(events)
        events.clear()
        return TrialFrame(
            time_s=state.time_s,
            step=state.step,
            phase=phase,
            particle_q=state.particle_q.copy(),
            command=dict(command),
            reached=pose_values(reached),
            hand=HandSnapshot(self.rig, q[: self.rig.joint_count], shifts),
            joints=JointSample(self.joint_names, q, drive.qd, drive.effort),
            vision=vision,
            shape=shape,
            curvatures=curvatures,
            frame=frame,
            occluders=tuple(occluders),
            events=taken,
            camera=camera,
        )
