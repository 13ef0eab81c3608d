"""The hand in a client's 3D scene: palms, two-link fingers with joints, sponge pads, the arm.

`HandDrawing` owns one batched mesh per part (paperviz.view.hand_geometry places a unit box
or cylinder per instance): a frame sends each moving part's positions and orientations,
about 1.5 KB for the whole hand (measured: 1.3 KB two-handed, 1.55 KB one-handed), nothing
for a part that holds still; sizes and colours go only when they change (a slipped pad turns
red). A part the frame does not place (a recording keeps only the pads) is hidden.
"""

from __future__ import annotations

import math

import numpy as np
import viser

from paperviz.view.display import DisplayFrame, SceneSetup
from paperviz.view.hand_geometry import HandLayout, HandSolids, Solids, hand_solids

# Dark solids against the light page and the pale sheet, each part its own shade; sponge yellow.
PALM_COLOR = (34, 44, 74)
LINK_COLOR = (128, 136, 152)
JOINT_COLOR = (24, 26, 32)
ARM_COLOR = (50, 60, 92)
PAD_COLOR = (245, 180, 30)
SLIPPED_COLOR = (230, 30, 30)
CYLINDER_SIDES = 20

# The solids of the last frame drawn, (layout, frame, solids): every tab watching a run draws
# the same DisplayFrame object (webapp/live/feed.py), so its solids are worked out once (about
# 0.3 ms a frame; 30 spectators at 40 frames/s would spend a core on them). One slot, replaced
# whole: two threads at worst both work a frame out.
_last: tuple = (None, None, None)


def _solids_of(layout: HandLayout, f: DisplayFrame) -> HandSolids:
    global _last
    last_layout, last_frame, solids = _last
    if last_layout is not layout or last_frame is not f:
        solids = hand_solids(layout, f.fingers, f.pads)
        _last = (layout, f, solids)
    return solids


def _unit_box() -> tuple[np.ndarray, np.ndarray]:
    """A box of side 1 centred on the origin, each face its own four vertices (crisp edges)."""
    verts, faces = [], []
    for axis in range(3):
        for sign in (-0.5, 0.5):
            u, v = [(axis + 1) % 3, (axis + 2) % 3][:: 1 if sign > 0 else -1]
            base = len(verts)
            for a, b in ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)):
                p = [0.0, 0.0, 0.0]
                p[axis], p[u], p[v] = sign, a, b
                verts.append(p)
            faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return np.array(verts, dtype=np.float32), np.array(faces, dtype=np.uint32)


def _unit_cylinder(sides: int = CYLINDER_SIDES) -> tuple[np.ndarray, np.ndarray]:
    """A cylinder of diameter and length 1 along x, centred on the origin: a smooth side and
    two flat caps (vertices of their own, so the rim stays sharp)."""
    angle = 2.0 * math.pi * np.arange(sides) / sides
    ring = np.column_stack([np.zeros(sides), 0.5 * np.cos(angle), 0.5 * np.sin(angle)])
    verts = [ring + [-0.5, 0, 0], ring + [0.5, 0, 0], ring + [-0.5, 0, 0], ring + [0.5, 0, 0], [[-0.5, 0, 0], [0.5, 0, 0]]]
    v = np.concatenate(verts).astype(np.float32)
    i = np.arange(sides)
    j = (i + 1) % sides
    side = np.concatenate([np.column_stack([i, j, sides + j]), np.column_stack([i, sides + j, sides + i])])
    c0, c1 = 4 * sides, 4 * sides + 1
    caps = np.concatenate([np.column_stack([np.full(sides, c0), 2 * sides + j, 2 * sides + i]),
                           np.column_stack([np.full(sides, c1), 3 * sides + i, 3 * sides + j])])
    return v, np.concatenate([side, caps]).astype(np.uint32)


class HandDrawing:
    """The hand of one trial under `root` in a scene, drawn at home until show() moves it."""

    def __init__(self, scene: viser.SceneApi, root: str, setup: SceneSetup) -> None:
        self.layout: HandLayout | None = setup.hand
        self.names = setup.finger_names
        self._slipped: tuple[str, ...] = ()
        self._parts: dict[str, viser.BatchedMeshHandle] = {}
        self._placed: dict[str, Solids] = {}  # where each part was last sent: a held hand sends nothing
        if self.layout is None:
            return
        solids = hand_solids(self.layout)
        box, cylinder = _unit_box(), _unit_cylinder()
        for part, shape, color in (("palms", box, PALM_COLOR), ("links", box, LINK_COLOR), ("pads", box, PAD_COLOR),
                                   ("joints", cylinder, JOINT_COLOR), ("arm", cylinder, ARM_COLOR)):
            placed: Solids | None = getattr(solids, part)
            if placed is None:
                continue
            n = len(placed)
            self._placed[part] = placed
            self._parts[part] = scene.add_batched_meshes_simple(
                f"{root}/hand/{part}", *shape, placed.wxyzs, placed.positions, batched_scales=placed.scales,
                batched_colors=np.tile(color, (n, 1)).astype(np.uint8), lod="off", cast_shadow=False,
                receive_shadow=False)

    @property
    def handles(self) -> list:
        """Its scene nodes, for the scene that removes them with the rest of a trial's."""
        return list(self._parts.values())

    def show(self, f: DisplayFrame) -> None:
        """Move every part the frame places; hide the rest; colour the pads that slipped."""
        if self.layout is None:
            return
        solids = _solids_of(self.layout, f)
        for part, handle in self._parts.items():
            placed: Solids | None = getattr(solids, part)
            if placed is None:
                if handle.visible:
                    handle.visible = False
                continue
            last = self._placed[part]
            if not (np.array_equal(last.positions, placed.positions) and np.array_equal(last.wxyzs, placed.wxyzs)):
                handle.batched_positions = placed.positions
                handle.batched_wxyzs = placed.wxyzs
                self._placed[part] = placed
            if not handle.visible:
                handle.visible = True
        pads = self._parts.get("pads")
        if pads is not None and f.slipped != self._slipped:
            self._slipped = f.slipped
            pads.batched_colors = np.array([SLIPPED_COLOR if n.startswith(tuple(f.slipped)) else PAD_COLOR
                                            for n in self.names], dtype=np.uint8)
