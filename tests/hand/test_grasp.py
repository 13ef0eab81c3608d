"""Sponge pads: a pinch holds and carries the paper under it, slips past 2μN; a push keeps the paper out."""

from __future__ import annotations

import numpy as np
import pytest

from paperviz.errors import InvalidParameter
from paperviz.hand.finger import Pose
from paperviz.hand.grasp import (
    SPONGE_PAD,
    PadSpec,
    Pinch,
    PushContact,
    SlipEvent,
    combine_holds,
    pad_corners,
    pad_particles,
    pulling_force,
    pulling_force_vector,
    span_pulls,
)
from paperviz.paper import GripControl, Keyframes, SheetState, build_model, paper_preset
from paperviz.paper.solver import step

DT = 0.001


@pytest.fixture(scope="module")
def physical():
    """The seed paper's 13×13 sheet (15 mm spacing) with the physical model."""
    return build_model(paper_preset("paper-sim", bending_model="physical", iterations=1, substeps=0))


@pytest.fixture(scope="module")
def faithful():
    return build_model(paper_preset("paper-sim"))


def flat_pad_pose(center, depth_dir=(1.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0)) -> Pose:
    d, n = np.asarray(depth_dir, float), np.asarray(normal, float)
    return Pose(np.column_stack([d, np.cross(n, d), n]), np.asarray(center, float))


# ----------------------------------------------------------------------------- pads on the sheet


def test_a_pad_grips_the_particles_it_covers(physical):
    m = physical
    on_node = m.particle_q_rest[m.index(6, 6), :2]
    np.testing.assert_array_equal(pad_particles(m, on_node, SPONGE_PAD), [m.index(6, 6)])
    # Centred between two rows (15 mm apart), a 10 mm deep pad pinches both.
    between = on_node + [0.0, 0.0075]
    ids = pad_particles(m, between, SPONGE_PAD, depth_axis_xy=(0.0, 1.0))
    np.testing.assert_array_equal(ids, [m.index(6, 6), m.index(6, 7)])
    # A pad smaller than a cell still holds something.
    tiny = PadSpec(width_m=0.002, depth_m=0.002)
    assert len(pad_particles(m, on_node + [0.004, 0.004], tiny)) == 1
    big = PadSpec(width_m=0.2, depth_m=0.02)
    edge = pad_particles(m, (0.0, -0.0825), big, depth_axis_xy=(0.0, 1.0))
    assert set(edge) == set(m.edge_alpha(0)) | set(m.edge_alpha(0) + m.nx)


def test_a_pad_off_the_sheet_is_refused(physical):
    with pytest.raises(InvalidParameter, match="touches the 180×180 mm sheet"):
        pad_particles(physical, (0.5, 0.0), SPONGE_PAD)


def test_pad_figures_are_checked_and_friction_acts_on_both_faces():
    assert SPONGE_PAD.friction_limit_n == pytest.approx(2 * SPONGE_PAD.friction_mu * SPONGE_PAD.pinch_force_n)
    assert 0.8 <= SPONGE_PAD.friction_mu <= 1.0
    with pytest.raises(InvalidParameter, match="friction_mu"):
        PadSpec(friction_mu=-0.1)
    with pytest.raises(InvalidParameter, match="width_m"):
        PadSpec(width_m=0.0)
    corners = pad_corners(SPONGE_PAD, flat_pad_pose((0.0, 0.0, 0.01)))
    assert corners.shape == (4, 3) and np.allclose(corners[:, 2], 0.01)
    assert np.ptp(corners[:, 0]) == pytest.approx(SPONGE_PAD.depth_m)


# ----------------------------------------------------------------------------- pinch


def test_a_pinch_holds_the_particles_under_the_pad_and_carries_them_with_it(physical):
    m = physical
    pad = PadSpec(width_m=0.2, depth_m=0.02)
    centre = np.array([0.0, -0.0825, 0.0])
    ids = pad_particles(m, centre[:2], pad, depth_axis_xy=(0.0, 1.0))
    state = SheetState.rest(m)
    start = flat_pad_pose(centre, depth_dir=(0.0, 1.0, 0.0))
    pinch = Pinch("edge", pad, ids, start, state.particle_q)

    def pose_at(t: float) -> Pose:  # lift 20 mm and turn 0.3 rad about x over 100 ms
        u = min(t / 0.1, 1.0)
        turn = Pose.about_axis(centre, (1.0, 0.0, 0.0), 0.3 * u)
        return Pose(turn.rotation @ start.rotation, turn.apply(centre) + [0.0, 0.0, 0.02 * u])

    for _ in range(150):
        t = state.time_s
        grip = combine_holds(t, DT, [(pinch.particle_ids, pinch.targets(pose_at(t)), pinch.targets(pose_at(t + DT)))])
        step(m, state, state, grip)
    end = pose_at(state.time_s)
    q = state.particle_q
    np.testing.assert_allclose(q[ids], pinch.targets(end), atol=1e-12)
    # Rigidly: the held patch keeps its shape, and sits where the pad put it.
    rest = m.particle_q_rest[ids]
    np.testing.assert_allclose(
        np.linalg.norm(q[ids][:, None] - q[ids][None], axis=2), np.linalg.norm(rest[:, None] - rest[None], axis=2), atol=1e-12
    )
    assert q[ids, 2].mean() > 0.015
    # The rest of the sheet is free: it hangs below the turned grip.
    free = np.setdiff1d(np.arange(m.particle_count), ids)
    assert q[free, 2].min() < -0.05


def test_pulling_harder_than_two_mu_n_slips_and_is_recorded():
    pinch = Pinch("left-outer", SPONGE_PAD, np.array([0, 1]), Pose(), np.zeros((4, 3)))
    limit = 2 * SPONGE_PAD.friction_mu * SPONGE_PAD.pinch_force_n
    assert pinch.friction_limit_n == pytest.approx(limit)
    for k in range(100):  # just under the limit, for a long time: holds
        assert pinch.check_slip(0.001 * k, 0.99 * limit) is False
    assert pinch.held and pinch.slip is None and len(pinch.particle_ids) == 2
    assert pinch.check_slip(0.2, 1.2 * limit) is True
    assert pinch.slip == SlipEvent(time_s=0.2, pad="left-outer", force_n=pytest.approx(1.2 * limit), limit_n=pytest.approx(limit))
    assert not pinch.held and len(pinch.particle_ids) == 0 and pinch.targets(Pose()).shape == (0, 3)
    assert pinch.check_slip(0.3, 10 * limit) is False  # released once
    assert pinch.slip.to_dict()["pad"] == "left-outer"


def test_a_slip_delay_ignores_a_one_step_spike():
    pinch = Pinch("p", SPONGE_PAD, np.array([0]), Pose(), np.zeros((1, 3)), slip_delay_s=0.003)
    limit = pinch.friction_limit_n
    assert not pinch.check_slip(0.000, 2 * limit)
    assert not pinch.check_slip(0.001, 0.5 * limit)  # the spike passed
    assert not pinch.check_slip(0.002, 2 * limit)
    assert not pinch.check_slip(0.004, 2 * limit)
    assert pinch.check_slip(0.005, 2 * limit)
    assert pinch.slip.time_s == 0.005


def strained(model, strain: float) -> np.ndarray:
    """Rest positions stretched uniformly along x by strain."""
    q = model.particle_q_rest.copy()
    q[:, 0] *= 1.0 + strain
    return q


def analytic_pull(model, strain: float) -> float:
    """The pull on the β edge at x min of a sheet strained along x, from the grid's constraints.

    Crossing from the held column: ny grid edges (rest hx, stretched by ε·hx), 2(ny − 1)
    diagonals (length √((1+ε)²hx² + hy²)), and for the faithful model ny skip-one
    constraints (2hx). Every one pulls with k·extension along itself; summed along x.
    """
    spec = model.spec
    hx, hy, ny, e = spec.spacing_x_m, spec.spacing_y_m, model.ny, strain
    k = spec.stretch_stiffness_n_m  # both models: 1/compliance or, when rigid, the spec's
    diag = np.hypot((1 + e) * hx, hy)
    force = ny * k * e * hx + 2 * (ny - 1) * k * (diag - np.hypot(hx, hy)) * (1 + e) * hx / diag
    if spec.bending_model == "faithful":
        force += ny * k * e * 2 * hx
    return force


@pytest.mark.parametrize("model_name", ["physical", "faithful"])
def test_the_pull_estimate_matches_a_uniformly_strained_sheet(request, model_name):
    m = request.getfixturevalue(model_name)
    held = m.edge_beta(0)
    for strain in (1e-5, 1e-4):
        q = strained(m, strain)
        expected = analytic_pull(m, strain)
        f = pulling_force_vector(m, q, held)
        assert f[0] == pytest.approx(expected, rel=0.05)  # toward the rest of the sheet, +x
        assert abs(f[1]) < 1e-6 * expected and abs(f[2]) < 1e-9
        assert pulling_force(m, q, held) == pytest.approx(expected, rel=0.05)
        assert pulling_force(m, q, held, direction=(1.0, 0.0, 0.0)) == pytest.approx(expected, rel=0.05)
        assert pulling_force(m, q, held, direction=(-1.0, 0.0, 0.0)) == 0.0  # it pulls, not pushes
    assert pulling_force(m, m.particle_q_rest, held) == 0.0


def test_a_stretched_sheet_makes_its_pinch_slip_and_a_gently_pulled_one_does_not(physical):
    m = physical
    held = m.edge_beta(0)
    pose = flat_pad_pose(m.particle_q_rest[held].mean(axis=0), depth_dir=(1.0, 0.0, 0.0))
    limit = SPONGE_PAD.friction_limit_n
    per_strain = analytic_pull(m, 1e-6) / 1e-6
    gentle, hard = 0.5 * limit / per_strain, 1.5 * limit / per_strain
    holds = Pinch("left", SPONGE_PAD, held, pose, m.particle_q_rest)
    slips = Pinch("left", SPONGE_PAD, held, pose, m.particle_q_rest)
    assert holds.watch(m, strained(m, gentle), 1.0, pose) is False and holds.held
    assert slips.watch(m, strained(m, hard), 1.0, pose) is True
    assert slips.slip.force_n == pytest.approx(1.5 * limit, rel=0.05) and slips.slip.limit_n == limit
    # Pressed against the pad's faces (along its normal) the same force is borne, not slipped.
    upright = flat_pad_pose(pose.translation, depth_dir=(0.0, 1.0, 0.0), normal=(1.0, 0.0, 0.0))
    pressed = Pinch("left", SPONGE_PAD, held, upright, m.particle_q_rest)
    assert pressed.watch(m, strained(m, hard), 1.0, upright) is False


def test_overpulling_two_pinches_apart_slips_them_through_their_sponges(physical):
    m = physical
    a_ids, b_ids = np.array([m.index(0, 6)]), np.array([m.index(12, 6)])
    rest = m.particle_q_rest
    a = Pinch("left", SPONGE_PAD, a_ids, flat_pad_pose(rest[a_ids[0]]), rest)
    b = Pinch("right", SPONGE_PAD, b_ids, flat_pad_pose(rest[b_ids[0]]), rest)
    k_pair = 1.0 / (1.0 / a.stiffness_n_m + 1.0 / b.stiffness_n_m)
    slip_at = SPONGE_PAD.friction_limit_n / k_pair  # overpull (m) at which friction gives
    rests = np.array([a.rest_centre(m), b.rest_centre(m)])
    k = np.array([a.stiffness_n_m, b.stiffness_n_m])
    for over, slipped in ((-0.02, False), (0.5 * slip_at, False), (1.5 * slip_at, True)):
        pose_b = flat_pad_pose(rest[b_ids[0]] + [over, 0.0, 0.0])
        pulls = span_pulls(rests, np.array([a.centre(flat_pad_pose(rest[a_ids[0]])), b.centre(pose_b)]), k)
        assert pulls[0] == pytest.approx(-pulls[1])
        assert pulls[0, 0] == pytest.approx(k_pair * max(over, 0.0))  # the left pad is pulled toward the right
        assert b.check_slip(over, float(np.linalg.norm(pulls[1]))) is slipped
    # A rigid jig in the pair: the pinch's own sponge takes the whole overpull.
    pulls = span_pulls(rests, rests + [[0, 0, 0], [0.001, 0, 0]], np.array([np.inf, a.stiffness_n_m]))
    assert pulls[1, 0] == pytest.approx(-a.stiffness_n_m * 0.001)


def test_combine_holds_gives_the_solver_one_grip_per_particle():
    a = np.array([3, 4])
    grip = combine_holds(
        0.5, DT,
        [(a, np.zeros((2, 3)), np.ones((2, 3))), (np.array([4, 7]), np.full((2, 3), 9.0), np.full((2, 3), 9.0))],
    )
    np.testing.assert_array_equal(grip.particle_ids, [3, 4, 7])
    np.testing.assert_allclose(grip.targets(0.5)[:2], 0.0)
    np.testing.assert_allclose(grip.targets(0.5 + DT)[:2], 1.0)  # particle 4 follows the first grip
    np.testing.assert_allclose(grip.targets(0.5 + DT)[2], 9.0)
    assert len(combine_holds(0.0, DT, []).particle_ids) == 0


# ----------------------------------------------------------------------------- push contact


def test_a_particle_moving_into_the_pad_ends_on_its_surface_and_friction_stops_it():
    contact = PushContact("middle", SPONGE_PAD, flat_pad_pose((0.0, 0.0, 0.0)))
    q = np.array([[0.001, 0.0, -0.0008], [0.0, 0.002, -0.0002], [0.0, 0.0, 0.003], [0.02, 0.0, -0.001]])
    qd = np.array([[0.05, 0.0, -0.3], [3.0, 0.0, -0.2], [0.0, 0.0, -1.0], [0.0, 0.0, -1.0]])
    before_q, before_qd = q.copy(), qd.copy()
    hit = contact.resolve(q, qd, DT)
    np.testing.assert_array_equal(hit, [True, True, False, False])
    np.testing.assert_allclose(q[:2, 2], 0.0, atol=1e-15)  # pushed out through the face
    np.testing.assert_allclose(q[:2, :2], before_q[:2, :2])  # along the normal only
    assert np.all(qd[:2, 2] == 0.0)  # no longer moving into the pad
    np.testing.assert_allclose(qd[0], 0.0)  # slow sideways: static friction holds it
    # Fast sideways: kinetic friction takes μ·Δv_n off, Δv_n = approach + depth/dt.
    dvn = 0.2 + 0.0002 / DT
    assert qd[1, 0] == pytest.approx(3.0 - SPONGE_PAD.friction_mu * dvn)
    np.testing.assert_array_equal(q[2:], before_q[2:])  # outside: above the face / beside the pad
    np.testing.assert_array_equal(qd[2:], before_qd[2:])
    assert not np.any(contact.inside(q))


def test_friction_drags_the_paper_along_with_a_moving_pad():
    pose0 = flat_pad_pose((0.0, 0.0, 0.0))
    contact = PushContact("middle", SPONGE_PAD, pose0)
    contact.move_to(flat_pad_pose((0.0005, 0.0, 0.0)), DT)  # the pad slides +x at 0.5 m/s
    q = np.array([[0.0, 0.0, -0.0005]])
    qd = np.array([[0.0, 0.0, -0.1]])
    contact.resolve(q, qd, DT)
    np.testing.assert_allclose(qd[0], [0.5, 0.0, 0.0], atol=1e-12)  # it sticks to the pad


def test_a_push_pad_keeps_a_drooping_sheet_out_of_it(physical):
    m = physical
    ids = m.edge_alpha(0)
    hold = GripControl(ids, Keyframes(np.zeros(1), m.particle_q_rest[ids][None]))
    table = PadSpec(width_m=0.12, depth_m=0.08, thickness_m=0.02)
    face_z = -0.02
    contact = PushContact("table", table, flat_pad_pose((0.0, 0.03, face_z), depth_dir=(0.0, 1.0, 0.0)))
    state = SheetState.rest(m)
    free = SheetState.rest(m)
    worst = 0.0
    for _ in range(300):
        step(m, state, state, hold)
        contact.resolve(state.particle_q, state.particle_qd, DT)
        step(m, free, free, hold)
        loc = contact.local(state.particle_q)
        over = (np.abs(loc[:, 0]) <= 0.04) & (np.abs(loc[:, 1]) <= 0.06)
        worst = min(worst, float(loc[over, 2].min(initial=0.0)))
        assert not np.any(contact.inside(state.particle_q))
    assert worst >= -1e-12
    loc = contact.local(state.particle_q)
    over = (np.abs(loc[:, 0]) <= 0.04) & (np.abs(loc[:, 1]) <= 0.06)
    assert np.count_nonzero(over) >= 6 and np.all(loc[over, 2] > -1e-12)
    # Without the pad the same sheet droops far through where the pad is.
    assert free.particle_q[:, 2].min() < face_z - 0.05
    assert state.particle_q[over, 2].min() >= face_z - 1e-12
