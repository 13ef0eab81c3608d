"""Sponge pads: which particles a pad covers, its figures, and the pull that slips a grip past 2μN."""

from __future__ import annotations

import numpy as np
import pytest

from paperviz.errors import InvalidParameter
from paperviz.hand.grasp import SPONGE_PAD, PadSpec, pad_footprint_xy, pad_particles, span_pulls
from paperviz.paper import build_model, paper_preset


@pytest.fixture(scope="module")
def physical():
    """The seed paper's 13×13 sheet (15 mm spacing) with the physical model."""
    return build_model(paper_preset("paper-sim", bending_model="physical", iterations=1, substeps=0))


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
    corners = pad_footprint_xy((0.0, 0.0), SPONGE_PAD, depth_axis_xy=(1.0, 0.0))
    assert corners.shape == (4, 2)
    assert np.ptp(corners[:, 0]) == pytest.approx(SPONGE_PAD.depth_m)
    assert np.ptp(corners[:, 1]) == pytest.approx(SPONGE_PAD.width_m)


# ----------------------------------------------------------------------------- slip


def test_overpulling_two_grips_apart_loads_their_sponges_in_series(physical):
    m = physical
    rest = m.particle_q_rest
    a, b = rest[m.index(0, 6)], rest[m.index(12, 6)]
    k = np.array([2 * SPONGE_PAD.shear_stiffness_n_m] * 2)  # two faces per pinch
    k_pair = 1.0 / (1.0 / k[0] + 1.0 / k[1])
    slip_at = SPONGE_PAD.friction_limit_n / k_pair  # overpull (m) at which friction gives
    rests = np.stack([a, b])
    for over in (-0.02, 0.5 * slip_at, 1.5 * slip_at):
        pulls = span_pulls(rests, np.stack([a, b + [over, 0.0, 0.0]]), k)
        assert pulls[0] == pytest.approx(-pulls[1])
        assert pulls[0, 0] == pytest.approx(k_pair * max(over, 0.0))  # the left grip is pulled toward the right
        assert (np.linalg.norm(pulls[1]) > SPONGE_PAD.friction_limit_n) is (over > slip_at)
    # Bent (the grips closer than the paper between them is long): no tension at all.
    assert np.all(span_pulls(rests, np.stack([a + [0.01, 0, 0], b]), k) == 0.0)
    # A rigid jig in the pair: the other grip's own sponge takes the whole overpull.
    pulls = span_pulls(rests, rests + [[0, 0, 0], [0.001, 0, 0]], np.array([np.inf, k[0]]))
    assert pulls[1, 0] == pytest.approx(-k[0] * 0.001)
    with pytest.raises(InvalidParameter, match="stiffness"):
        span_pulls(rests, rests, np.array([0.0, 1.0]))
