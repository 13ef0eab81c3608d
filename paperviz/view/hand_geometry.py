"""The hand as solids a page can draw: palms, two-link fingers with their joints, sponge pads, the arm.

A page draws the hand from two unit solids, each placed many times (viser's batched meshes:
a frame then costs a few small arrays): a box centred on its origin with sides 1 m, and a
cylinder of diameter and length 1 m along its own x. `HandLayout.of(rig)` is what a rig is
made of, once per trial; `hand_solids(layout, fingers, pads)` places every solid at one
instant from what a display frame carries: each finger's joint 0, joint 1 and tip (F, 3, 3)
and each pad's pose.

Sizes: link lengths and pads are the model's (hand/finger.py, hand/grasp.py); the model has
no cross-sections, palm or arm girth, so those are the drawing's, near the seed paper's
high-speed hand (links narrower than their 15 mm pads). A palm is a bar behind its fingers'
knuckles (joint 0) with a mount out to each knuckle: the one-handed corner fingers reach the
sheet from above and the middle one from below, 8 cm apart, and a block enclosing them
would hide the sheet from the camera's side.
The distal link carries its pad: it runs from joint 1 to the pad's far end, behind the
sponge, so the pad's face (the fingertip the kinematics places) is what touches the paper.
The one-handed rig's arm is a beam from its swing axis to the back of the palm, with a motor
housing on the axis; the hand's swing angle is read off where the fingers' bases went.

A recording keeps the pads' poses only: without finger points the links, joints, palms and
arm are None (not known), never guessed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from paperviz.errors import InvalidParameter
from paperviz.hand.finger import Z_UP, rotation_about
from paperviz.hand.grasp import PadSpec
from paperviz.hand.rig import Rig

LINK_WIDTH_M = 0.012  # across the finger (along the joint axis): the 15 mm pad shows either side
LINK_THICKNESS_M = 0.009
JOINT_DIAMETER_M = 0.015
JOINT_LENGTH_M = 0.018
PALM_DEPTH_M = 0.030  # the bar, behind the rearmost knuckle
PALM_THICKNESS_M = 0.026
PALM_MARGIN_M = 0.004  # either side of the outermost joints
ARM_DIAMETER_M = 0.028
MOTOR_DIAMETER_M = 0.050
MOTOR_LENGTH_M = 0.070


@dataclass(frozen=True, eq=False)
class Solids:
    """N placements of a unit solid: positions (N, 3) float32 centres (m), wxyzs (N, 4)
    float32 orientations, scales (N, 3) float32 sizes along the solid's own axes (m)."""

    positions: np.ndarray
    wxyzs: np.ndarray
    scales: np.ndarray

    def __len__(self) -> int:
        return len(self.positions)


@dataclass(frozen=True, eq=False)
class HandSolids:
    """The hand at one instant. Boxes: palms (H bars, then F knuckle mounts in finger order),
    links (2F: finger i's proximal link at 2i,
    its distal link at 2i + 1), pads (F, in finger order). Cylinders: joints (2F: finger i's
    joint 0 at 2i, joint 1 at 2i + 1), arm (the beam, then the motor on the swing axis; None
    without an arm). Each is None when the frame does not say where it is."""

    palms: Solids | None
    links: Solids | None
    joints: Solids | None
    pads: Solids | None
    arm: Solids | None


@dataclass(frozen=True, eq=False)
class HandLayout:
    """What the drawing needs of a rig, once per trial (plain arrays: it pickles small).

    finger_names: (F,); link_lengths_m: (F, 2); axes: (F, 3) each finger's joint axis at
    home; pad_sides: (F,) +1/−1 (finger.FingerSpec.pad_side); pad_size_m: (width, depth,
    thickness) of the sponge; bases: (F, 3) joint 0 of each finger at home; hands: the finger
    indices on each palm (the fingers sharing a heading); palm_rotations: (H, 3, 3) each
    palm's frame at home, columns (heading, lateral, z); the palms' boxes (H bars, then F
    knuckle mounts): palm_of (P,) the hand each is part of, palm_offsets (P, 3) its centre
    from its hand's first knuckle at home (m, world axes), palm_sizes (P, 3) along its palm's
    columns;
    arm_pivot, arm_axis: (3,) the swing axis, or None without an arm; home_fingers: (F, 3, 3)
    and home_pads (name → ((w, x, y, z), (x, y, z))) the hand at home, to draw before a trial.
    """

    finger_names: tuple[str, ...]
    link_lengths_m: np.ndarray
    axes: np.ndarray
    pad_sides: np.ndarray
    pad_size_m: tuple[float, float, float]
    bases: np.ndarray
    hands: tuple[tuple[int, ...], ...]
    palm_rotations: np.ndarray
    palm_of: np.ndarray
    palm_offsets: np.ndarray
    palm_sizes: np.ndarray
    arm_pivot: np.ndarray | None
    arm_axis: np.ndarray | None
    home_fingers: np.ndarray
    home_pads: dict[str, tuple[tuple[float, ...], tuple[float, ...]]]

    @classmethod
    def of(cls, rig: Rig) -> "HandLayout":
        pad = _one_pad(rig.pads)
        bases = np.array([f.base for f in rig.fingers])
        hands: dict[tuple[float, ...], list[int]] = {}
        for i, f in enumerate(rig.fingers):
            hands.setdefault(tuple(np.round(f.forward, 9)), []).append(i)
        rotations, bars, mounts = [], [], {}
        for h, (heading, members) in enumerate(hands.items()):
            r = _palm_rotation(np.asarray(heading))
            local = (bases[members] - bases[members[0]]) @ r  # the knuckles in the palm's frame
            lo, hi = local.min(axis=0), local.max(axis=0)
            front = lo[0] - 0.5 * JOINT_DIAMETER_M  # the bar clears the rearmost joint
            height = 0.5 * float(lo[2] + hi[2])
            side = 0.5 * JOINT_LENGTH_M + PALM_MARGIN_M
            bars.append(_box_in(r, h, (front - PALM_DEPTH_M, front), (lo[1] - side, hi[1] + side),
                                (height - 0.5 * PALM_THICKNESS_M, height + 0.5 * PALM_THICKNESS_M)))
            for i, (u, v, w) in zip(members, local):
                mounts[i] = _box_in(r, h, (front, u), (v - 0.5 * JOINT_LENGTH_M, v + 0.5 * JOINT_LENGTH_M),
                                    (min(w, height) - 0.5 * JOINT_DIAMETER_M, max(w, height) + 0.5 * JOINT_DIAMETER_M))
            rotations.append(r)
        boxes = bars + [mounts[i] for i in range(len(rig.fingers))]
        poses = rig.pad_poses()
        home_wxyz = _wxyz(np.array([pose.rotation for pose in poses]))
        home_pads = {f.name: (tuple(map(float, w)), tuple(map(float, pose.translation)))
                     for f, w, pose in zip(rig.fingers, home_wxyz, poses)}
        return cls(
            finger_names=rig.finger_names,
            link_lengths_m=np.array([f.link_lengths_m for f in rig.fingers]),
            axes=np.array([f.axis for f in rig.fingers]),
            pad_sides=np.array([f.pad_side for f in rig.fingers], dtype=np.int8),
            pad_size_m=(pad.width_m, pad.depth_m, pad.thickness_m),
            bases=bases,
            hands=tuple(tuple(m) for m in hands.values()),
            palm_rotations=np.array(rotations),
            palm_of=np.array([h for h, _, _ in boxes]),
            palm_offsets=np.array([offset for _, offset, _ in boxes]),
            palm_sizes=np.array([size for _, _, size in boxes]),
            arm_pivot=None if rig.arm is None else np.array(rig.arm.pivot),
            arm_axis=None if rig.arm is None else np.array(rig.arm.axis),
            home_fingers=rig.finger_points(),
            home_pads=home_pads,
        )

    def hand_rotation(self, fingers: np.ndarray) -> np.ndarray:
        """(3, 3) the hand's turn from home (the arm's swing; identity without an arm), read
        off how far the first finger's base turned about the swing axis."""
        if self.arm_axis is None:
            return np.eye(3)
        a = self.arm_axis
        home = self.bases[0] - self.arm_pivot
        now = np.asarray(fingers[0, 0], dtype=np.float64) - self.arm_pivot
        home, now = home - a * (home @ a), now - a * (now @ a)
        return rotation_about(a, math.atan2(float(a @ np.cross(home, now)), float(home @ now)))


def _one_pad(pads: tuple[PadSpec, ...]) -> PadSpec:
    """The rig's pad (every finger carries the same sponge in the presets)."""
    sizes = {(p.width_m, p.depth_m, p.thickness_m) for p in pads}
    if len(sizes) != 1:
        raise InvalidParameter("pads", sorted(sizes), "one pad size for every finger (a hand drawing has one sponge)")
    return pads[0]


def _box_in(r: np.ndarray, hand: int, u: tuple, v: tuple, w: tuple) -> tuple[int, np.ndarray, np.ndarray]:
    """(hand, centre in world axes, size) of the box spanning u, v, w (lo, hi) in palm frame r."""
    lo, hi = np.array([u[0], v[0], w[0]]), np.array([u[1], v[1], w[1]])
    return hand, r @ (0.5 * (lo + hi)), hi - lo


def _palm_rotation(heading: np.ndarray) -> np.ndarray:
    """(3, 3) columns (heading, z × heading, z): a right-handed frame for a level heading."""
    h = heading / np.linalg.norm(heading)
    return np.column_stack([h, np.cross(Z_UP, h), Z_UP])


def _wxyz(rotations: np.ndarray) -> np.ndarray:
    """(N, 4) float32 unit quaternions (w, x, y, z) of proper rotations (N, 3, 3).

    Shepperd's method: each row from the largest of 4w², 4x², 4y², 4z² (never a small
    square root), the other three from sums and differences of the off-diagonal terms.
    Vectorised by hand: the page calls it every frame, scipy's general one costs 10× more.
    """
    r = np.asarray(rotations, dtype=np.float64)
    r00, r11, r22 = r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]
    d21, s21 = r[:, 2, 1] - r[:, 1, 2], r[:, 2, 1] + r[:, 1, 2]
    d02, s02 = r[:, 0, 2] - r[:, 2, 0], r[:, 0, 2] + r[:, 2, 0]
    d10, s10 = r[:, 1, 0] - r[:, 0, 1], r[:, 1, 0] + r[:, 0, 1]
    squares = np.column_stack([1 + r00 + r11 + r22, 1 + r00 - r11 - r22, 1 - r00 + r11 - r22, 1 - r00 - r11 + r22])
    pick = np.argmax(squares, axis=1)
    k = np.sqrt(squares[np.arange(len(r)), pick])  # 2·|the largest component|
    cases = np.stack([
        np.column_stack([k * k, d21, d02, d10]),
        np.column_stack([d21, k * k, s10, s02]),
        np.column_stack([d02, s10, k * k, s21]),
        np.column_stack([d10, s02, s21, k * k]),
    ])
    q = cases[pick, np.arange(len(r))] / (2.0 * k[:, None])
    return q.astype(np.float32)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, 3) row-wise a × b of (N, 3) arrays (np.cross's generality costs more than the sum)."""
    return np.column_stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]])


def _frames(x_dirs: np.ndarray, y_dirs: np.ndarray) -> np.ndarray:
    """(N, 3, 3) right-handed frames whose x is along x_dirs (N, 3) and whose y is y_dirs
    (N, 3) made perpendicular to it."""
    x = x_dirs / np.linalg.norm(x_dirs, axis=1, keepdims=True)
    y = y_dirs - x * np.sum(x * y_dirs, axis=1, keepdims=True)
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    return np.stack([x, y, _cross(x, y)], axis=2)


def _solids(centres: np.ndarray, rotations: np.ndarray, sizes: np.ndarray) -> Solids:
    return Solids(np.asarray(centres, dtype=np.float32), _wxyz(rotations), np.asarray(sizes, dtype=np.float32))


def hand_solids(layout: HandLayout, fingers: np.ndarray | None = None,
                pads: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] | None = None) -> HandSolids:
    """Every solid of the hand at one instant (see HandSolids).

    fingers: (F, 3, 3) joint 0, joint 1 and tip of each finger (m, world), in
    layout.finger_names order, or an empty array when the frame has none (a recording);
    pads: finger name → ((w, x, y, z), (x, y, z)) each pad's frame (its contact face's
    centre; columns depth, width, normal), drawn only when every finger's is there. Both
    None: the hand at home.
    """
    if fingers is None and pads is None:
        fingers, pads = layout.home_fingers, layout.home_pads
    pad_solids = _pads(layout, pads or {})
    n = len(layout.finger_names)
    if fingers is None or len(fingers) != n:
        return HandSolids(palms=None, links=None, joints=None, pads=pad_solids, arm=None)
    p = np.asarray(fingers, dtype=np.float64)
    if p.shape != (n, 3, 3):
        raise InvalidParameter("fingers", p.shape, f"({n}, 3, 3): joint 0, joint 1 and tip of each finger (m)")
    turn = layout.hand_rotation(p)
    axes = layout.axes @ turn.T
    links = _links(layout, p, axes)
    joints = _solids(
        p[:, :2].reshape(-1, 3),
        np.repeat(_frames(axes, p[:, 1] - p[:, 0]), 2, axis=0),
        np.tile([JOINT_LENGTH_M, JOINT_DIAMETER_M, JOINT_DIAMETER_M], (2 * n, 1)),
    )
    palm_rotations = (turn @ layout.palm_rotations)[layout.palm_of]
    knuckles = p[[layout.hands[h][0] for h in layout.palm_of], 0]
    palm_centres = knuckles + layout.palm_offsets @ turn.T
    palms = _solids(palm_centres, palm_rotations, layout.palm_sizes)
    arm = _arm(layout, palm_centres[0], palm_rotations[0], layout.palm_sizes[0]) if layout.arm_axis is not None else None
    return HandSolids(palms=palms, links=links, joints=joints, pads=pad_solids, arm=arm)


def _links(layout: HandLayout, p: np.ndarray, axes: np.ndarray) -> Solids:
    """Finger i's proximal link from joint 0 to joint 1 at 2i; at 2i + 1 its distal link, from
    joint 1 to the pad's far end, set behind the sponge (away from the pad's normal)."""
    n = len(p)
    width, depth, thickness = layout.pad_size_m
    prox_dir = p[:, 1] - p[:, 0]
    dist_dir = p[:, 2] - p[:, 1]
    dist_unit = dist_dir / np.linalg.norm(dist_dir, axis=1, keepdims=True)
    # The pad's normal is ±(axis × distal link) (finger.fingertip_frame); the link sits behind it.
    normals = layout.pad_sides[:, None] * _cross(axes, dist_unit)
    behind = -(thickness + 0.5 * LINK_THICKNESS_M) * normals
    dist_len = layout.link_lengths_m[:, 1] + 0.5 * depth
    centres = np.empty((2 * n, 3))
    centres[0::2] = 0.5 * (p[:, 0] + p[:, 1])
    centres[1::2] = p[:, 1] + 0.5 * dist_len[:, None] * dist_unit + behind
    rotations = np.empty((2 * n, 3, 3))
    rotations[0::2] = _frames(prox_dir, axes)
    rotations[1::2] = _frames(dist_dir, axes)
    sizes = np.empty((2 * n, 3))
    sizes[0::2, 0] = layout.link_lengths_m[:, 0]
    sizes[1::2, 0] = dist_len
    sizes[:, 1] = LINK_WIDTH_M
    sizes[:, 2] = LINK_THICKNESS_M
    return _solids(centres, rotations, sizes)


def _pads(layout: HandLayout, pads: dict) -> Solids | None:
    """Each sponge at its real size, its body behind its contact face (None unless every
    finger's pad pose is known)."""
    if not all(name in pads for name in layout.finger_names):
        return None
    width, depth, thickness = layout.pad_size_m
    wxyz = np.array([pads[name][0] for name in layout.finger_names], dtype=np.float64)
    faces = np.array([pads[name][1] for name in layout.finger_names], dtype=np.float64)
    w, x, y, z = wxyz.T
    normals = np.column_stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])  # R(q)'s third column
    centres = faces - 0.5 * thickness * normals
    return Solids(centres.astype(np.float32), wxyz.astype(np.float32),
                  np.tile(np.float32([depth, width, thickness]), (len(faces), 1)))


def _arm(layout: HandLayout, palm_centre: np.ndarray, palm_rotation: np.ndarray, palm_size: np.ndarray) -> Solids:
    """The beam from the swing axis to the middle of the palm bar's back, and the motor housing
    on the axis where the beam meets it."""
    a = layout.arm_axis
    back = palm_centre - 0.5 * palm_size[0] * palm_rotation[:, 0]
    pivot = layout.arm_pivot + a * float(a @ (back - layout.arm_pivot))  # the hand's grip offset slides it along a
    beam = back - pivot
    length = float(np.linalg.norm(beam))
    frames = _frames(np.stack([beam, a]), np.stack([a, beam]))
    return _solids(
        np.stack([0.5 * (pivot + back), pivot]),
        frames,
        np.array([[length, ARM_DIAMETER_M, ARM_DIAMETER_M], [MOTOR_LENGTH_M, MOTOR_DIAMETER_M, MOTOR_DIAMETER_M]]),
    )
