"""The hand drawn as solids: the model's sizes, joints where the links end, pads on the paper,
the arm only for the one-handed swing, and every solid following the joints."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from paperviz.hand.grasp import SPONGE_PAD
from paperviz.hand.rig import rig_preset
from paperviz.sim.config import TrialConfig
from paperviz.sim.setup import describe
from paperviz.view.display import SceneSetup
from paperviz.view.hand_geometry import HandLayout, Solids, hand_solids


def _frame(rig, q=None, shift=(0.0, 0.0, 0.0)):
    """What a display frame carries of the hand at joint angles q, carried by shift (m)."""
    d = np.asarray(shift)
    fingers = rig.finger_points(q) + d
    pads = {}
    for f, p in zip(rig.fingers, rig.pad_poses(q)):
        x, y, z, w = Rotation.from_matrix(p.rotation).as_quat()
        pads[f.name] = ((w, x, y, z), tuple(p.translation + d))
    return fingers, pads


def _axes(s: Solids) -> np.ndarray:
    """(N, 3, 3) each instance's frame, columns its own x, y, z in the world."""
    w, x, y, z = s.wxyzs.T.astype(np.float64)
    return Rotation.from_quat(np.column_stack([x, y, z, w])).as_matrix()


def _corners(s: Solids, i: int) -> np.ndarray:
    """(8, 3) the corners of box instance i."""
    signs = np.array([[a, b, c] for a in (-0.5, 0.5) for b in (-0.5, 0.5) for c in (-0.5, 0.5)])
    return s.positions[i] + (signs * s.scales[i]) @ _axes(s)[i].T


@pytest.fixture(params=["two-handed", "one-handed"])
def rig(request):
    return rig_preset(request.param)


def test_links_and_pads_have_the_models_sizes(rig):
    fingers, pads = _frame(rig)
    solids = hand_solids(HandLayout.of(rig), fingers, pads)
    l1, l2 = rig.fingers[0].link_lengths_m
    assert (l1, l2) == (0.040, 0.030)
    np.testing.assert_allclose(solids.links.scales[0::2, 0], l1, atol=1e-6)
    # The distal link carries its pad to the pad's far end.
    np.testing.assert_allclose(solids.links.scales[1::2, 0], l2 + 0.5 * SPONGE_PAD.depth_m, atol=1e-6)
    pad = (SPONGE_PAD.depth_m, SPONGE_PAD.width_m, SPONGE_PAD.thickness_m)
    assert pad == (0.010, 0.015, 0.005) and rig.pads == (SPONGE_PAD,) * len(rig.fingers)
    np.testing.assert_allclose(solids.pads.scales, np.tile(pad, (len(rig.fingers), 1)), atol=1e-7)
    # The links are narrower than their pads, so the sponge shows either side.
    assert np.all(solids.links.scales[:, 1] < SPONGE_PAD.width_m)


def test_joints_sit_at_the_ends_of_the_links(rig):
    fingers, pads = _frame(rig)
    solids = hand_solids(HandLayout.of(rig), fingers, pads)
    links, joints = solids.links, solids.joints
    x = _axes(links)[:, :, 0]
    for i in range(len(rig.fingers)):
        half = 0.5 * links.scales[2 * i, 0] * x[2 * i]
        ends = {tuple(np.round(links.positions[2 * i] - half, 5)), tuple(np.round(links.positions[2 * i] + half, 5))}
        assert ends == {tuple(np.round(fingers[i, 0], 5)), tuple(np.round(fingers[i, 1], 5))}
        np.testing.assert_allclose(joints.positions[2 * i: 2 * i + 2], fingers[i, :2], atol=1e-6)
        # The distal link starts at joint 1 and runs toward the tip.
        near = links.positions[2 * i + 1] - 0.5 * links.scales[2 * i + 1, 0] * x[2 * i + 1]
        along = fingers[i, 2] - fingers[i, 1]
        along /= np.linalg.norm(along)
        assert abs(float((near - fingers[i, 1]) @ along)) < 1e-5
        assert float(x[2 * i + 1] @ along) > 0.999
    # Each joint turns about its finger's axis (the cylinder's own x).
    np.testing.assert_allclose(np.abs(np.sum(_axes(joints)[:, :, 0] * np.repeat([f.axis for f in rig.fingers], 2, axis=0),
                                             axis=1)), 1.0, atol=1e-6)


def test_each_knuckle_sits_on_its_palm_mount(rig):
    fingers, pads = _frame(rig)
    solids = hand_solids(HandLayout.of(rig), fingers, pads)
    hands = len(solids.palms) - len(rig.fingers)
    for i in range(len(rig.fingers)):
        local = (fingers[i, 0] - solids.palms.positions[hands + i]) @ _axes(solids.palms)[hands + i]
        half = 0.5 * solids.palms.scales[hands + i]
        assert local[0] == pytest.approx(half[0], abs=1e-6)  # on the mount's front face
        assert np.all(np.abs(local[1:]) < half[1:])


def test_pads_touch_the_paper_and_the_links_stay_off_it(rig):
    """At home every pad's face lies on the flat sheet (z = 0), its sponge and its finger on
    the side the pad faces away from."""
    fingers, pads = _frame(rig)
    solids = hand_solids(HandLayout.of(rig), fingers, pads)
    for i, f in enumerate(rig.fingers):
        normal_z = _axes(solids.pads)[i][2, 2]  # ±1: the pad faces up or down
        pad_z = _corners(solids.pads, i)[:, 2] * -normal_z
        assert pad_z.min() == pytest.approx(0.0, abs=1e-6)
        assert np.all(_corners(solids.links, 2 * i + 1)[:, 2] * -normal_z >= SPONGE_PAD.thickness_m - 1e-6)


def test_the_arm_is_there_only_for_the_one_handed_swing():
    one, two = (HandLayout.of(rig_preset(n)) for n in ("one-handed", "two-handed"))
    # One palm bar and a mount per finger; two hands, two bars.
    assert hand_solids(one).arm is not None and len(hand_solids(one).palms) == 1 + 3
    assert hand_solids(two).arm is None and len(hand_solids(two).palms) == 2 + 4
    # The beam reaches from the swing axis to the palm.
    rig = rig_preset("one-handed")
    arm = hand_solids(one).arm
    beam_x = _axes(arm)[0][:, 0]
    ends = arm.positions[0] + np.outer([-0.5, 0.5], arm.scales[0, 0] * beam_x)
    np.testing.assert_allclose(min(ends, key=lambda p: np.linalg.norm(p - rig.arm.pivot)), rig.arm.pivot, atol=1e-6)
    np.testing.assert_allclose(arm.positions[1], rig.arm.pivot, atol=1e-6)


def test_a_moved_finger_moves_its_links_joints_and_pad_only():
    rig = rig_preset("two-handed")
    layout = HandLayout.of(rig)
    home = hand_solids(layout, *_frame(rig))
    q = rig.home()
    q[rig.finger_slice(1)] += (0.3, -0.2)
    moved_fingers, moved_pads = _frame(rig, q)
    moved = hand_solids(layout, moved_fingers, moved_pads)
    np.testing.assert_allclose(moved.joints.positions[3], moved_fingers[1, 1], atol=1e-6)
    changed = np.linalg.norm(moved.links.positions - home.links.positions, axis=1) > 1e-4
    assert changed.tolist() == [False, False, True, True, False, False, False, False]
    assert (np.linalg.norm(moved.pads.positions - home.pads.positions, axis=1) > 1e-4).tolist() == [False, True, False, False]
    np.testing.assert_allclose(moved.palms.positions, home.palms.positions, atol=1e-7)


def test_the_swing_turns_palm_arm_and_fingers_together():
    """The arm's swing and a grip shifted along the edge carry the whole hand: every solid
    keeps its place relative to the palm."""
    rig = rig_preset("one-handed")
    layout = HandLayout.of(rig)
    home = hand_solids(layout, *_frame(rig))
    q = rig.home()
    q[rig.arm_index] = 0.5
    shift = np.array([0.01, 0.0, 0.0])
    swung = hand_solids(layout, *_frame(rig, q, shift))
    turn = rig.hand_pose(q)
    np.testing.assert_allclose(swung.palms.positions, turn.apply(home.palms.positions) + shift, atol=1e-5)
    np.testing.assert_allclose(swung.links.positions, turn.apply(home.links.positions) + shift, atol=1e-5)
    np.testing.assert_allclose(_axes(swung.palms), turn.rotation @ _axes(home.palms), atol=1e-5)
    np.testing.assert_allclose(swung.arm.positions[1], np.asarray(rig.arm.pivot) + shift, atol=1e-6)
    assert swung.palms.positions[0, 2] > home.palms.positions[0, 2] + 0.05  # a positive swing lifts the hand


def test_a_recording_with_pads_only_draws_the_pads():
    rig = rig_preset("one-handed")
    _, pads = _frame(rig)
    solids = hand_solids(HandLayout.of(rig), np.zeros((0, 3, 3)), pads)
    assert solids.pads is not None and len(solids.pads) == 3
    assert solids.links is solids.joints is solids.palms is solids.arm is None
    assert hand_solids(HandLayout.of(rig), np.zeros((0, 3, 3)), {}).pads is None


def test_a_frame_is_a_few_hundred_bytes():
    """What moves each frame, positions and orientations of every instance, as float32."""
    for name in ("two-handed", "one-handed"):
        solids = hand_solids(HandLayout.of(rig_preset(name)))
        parts = [s for s in (solids.palms, solids.links, solids.joints, solids.pads, solids.arm) if s is not None]
        assert all(s.positions.dtype == s.wxyzs.dtype == np.float32 for s in parts)
        assert sum(s.positions.nbytes + s.wxyzs.nbytes for s in parts) < 1000


def test_a_trials_scene_setup_carries_its_hand_and_pickles_small():
    """The layout crosses from the simulation process with the scene's setup, once a trial."""
    setup = describe(TrialConfig("two-handed", "vision", "A4"))
    hand = SceneSetup.of(setup).hand
    assert hand.finger_names == setup.finger_names and hand.arm_axis is None
    np.testing.assert_allclose(hand.link_lengths_m, [f.link_lengths_m for f in setup.rig.fingers])
    assert len(pickle.dumps(hand)) < 5000


def test_orientations_are_right_even_for_half_turns():
    """The quaternions sent for each solid give back its frame, half turns about any axis too
    (where the simple formula picks the wrong signs)."""
    from paperviz.view.hand_geometry import _wxyz

    axes = np.array([[1, -1, 0], [0, 1, -1], [1, 1, 1], [0, 0, 1], [1, 0, 0], [2, -1, 3]], dtype=float)
    turns = Rotation.from_rotvec(np.pi * axes / np.linalg.norm(axes, axis=1, keepdims=True)).as_matrix()
    rotations = np.concatenate([turns, Rotation.random(50, random_state=1).as_matrix(), np.eye(3)[None]])
    w, x, y, z = _wxyz(rotations).astype(np.float64).T
    np.testing.assert_allclose(Rotation.from_quat(np.column_stack([x, y, z, w])).as_matrix(), rotations, atol=1e-6)
