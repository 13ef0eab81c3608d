"""The seed paper's simulation section, scenario by scenario: what a viewer would see."""

from __future__ import annotations

import pytest

from paperviz.control.scripted import (
    ONE_HAND_SCRIPTS,
    TWO_HAND_SCRIPTS,
    run_one_hand,
    run_two_hand,
)
from paperviz.errors import InvalidParameter


def test_grips_brought_straight_together_do_not_control_the_bend_direction():
    # One control column per side: over small random imperfections both signs occur.
    runs = [run_two_hand("straight", seed) for seed in range(10)]
    first = {r.first_bend for r in runs}
    final = {r.final_shape for r in runs}
    assert first == {"A", "B"}, [r.shape_sequence for r in runs]
    assert final == {"A", "B"}


@pytest.mark.parametrize("name, wanted, other", [("precurve-up", "A", "B"), ("precurve-down", "B", "A")])
def test_two_control_points_per_side_moved_first_choose_the_bend_every_time(name, wanted, other):
    for seed in range(6):
        r = run_two_hand(name, seed)
        assert r.first_bend == wanted and r.final_shape == wanted, (seed, r.shape_sequence)
        assert other not in r.shape_sequence
        assert not r.creased


def test_forcing_d_straight_toward_a_creases_the_sheet():
    r = run_two_hand("direct", 0)
    assert r.shape_sequence[0] == "D"
    assert r.creased
    first = r.run.creases[0]
    assert first.time_s > TWO_HAND_SCRIPTS["direct"].settle_s  # during the move, not before
    assert r.final_shape != "A"


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_staged_sequence_goes_d_b_c_a_without_a_crease(seed):
    r = run_two_hand("staged", seed)
    assert r.shape_sequence == ["D", "B", "C", "A"]
    assert not r.creased


def test_a_fast_swing_down_bends_the_free_end_through_c():
    for seed in range(3):
        r = run_one_hand("swing-fast", seed)
        seq = r.shape_sequence
        assert seq[:3] == ["D", "C", "E"], (seed, seq)
        assert not r.creased


def test_a_slow_swing_down_never_reaches_c_gravity_wins():
    for seed in range(3):
        r = run_one_hand("swing-slow", seed)
        assert r.shape_sequence == ["D"]
        assert "C" not in r.shape_sequence


def test_an_unknown_scenario_names_the_ones_there_are():
    with pytest.raises(InvalidParameter, match="staged"):
        run_two_hand("sideways")
    with pytest.raises(InvalidParameter, match="swing-fast"):
        run_one_hand("sideways")


def test_the_scripts_are_documented_tables():
    for table in (TWO_HAND_SCRIPTS, ONE_HAND_SCRIPTS):
        for script in table.values():
            times = [p.time_s for p in script.poses]
            assert times == sorted(times) and len(set(times)) == len(times)
            assert script.description
