"""The switching window: its logic on synthetic outcomes (no physics), then one real scan."""

from __future__ import annotations

import json
import math
from concurrent.futures import ThreadPoolExecutor
from types import SimpleNamespace

import pytest

from paperviz.control.program import Exit, Phase, Program, Switch
from paperviz.errors import InvalidParameter
from paperviz.sim.config import TrialConfig
from paperviz.studies.window import (
    DEFAULT_GRIDS,
    MAX_OFFSETS,
    Grid,
    NoVisionTrigger,
    default_grid,
    describe_window,
    forced_program,
    grid_for,
    refinements,
    scan_window,
    window_edges,
)
from paperviz.studies.figures import plot_window

DT = 0.001


def fake_program(*triggers: str) -> Program:
    """A grasp, then per trigger a phase waiting for a straight edge and a hold."""
    phases = [Phase("grasp", {}, Exit.after(0.5))]
    for i, name in enumerate(triggers):
        phases.append(Phase(f"wait-{name}", {}, Exit.on_straight("alpha", 0.6, 0.1, trigger=name)))
        phases.append(Phase(f"hold-{i}", {}, Exit.after(0.1)))
    return Program("fake", tuple(phases))


def between(lo_ms: int, hi_ms: int, below: str = "crease", above: str = "wrong-final-shape"):
    return lambda ms: "success" if lo_ms <= ms <= hi_ms else below if ms < lo_ms else above


class FakeTrials:
    """A trial runner without physics. Vision: each straight phase ends after elapsed[name]
    s (reason `vision_reason`). Open loop: at its fallback_s, rounded up to the 1 ms step as
    the program runner does; the outcome is rules[name](offset in ms from the vision elapsed)
    for every straight phase, the first failure wins."""

    def __init__(self, rules: dict, elapsed: dict, vision_reason: str = "trigger") -> None:
        self.rules, self.elapsed, self.vision_reason = rules, elapsed, vision_reason
        self.offsets: list[dict[str, int]] = []  # every open-loop call: trigger → its offset (ms)
        self.modes: list[str] = []  # every call's trigger mode

    def __call__(self, config: TrialConfig, program: Program):
        self.modes.append(config.trigger)
        t, switches, failure, offsets = 0.0, [], None, {}
        for p in program.phases:
            d, reason = p.exit.seconds, "duration"
            if p.exit.kind == "straight":
                name = p.exit.trigger
                if config.trigger != "open-loop":
                    d, reason = self.elapsed[name], self.vision_reason
                else:
                    d, reason = max(1, math.ceil(p.exit.fallback_s / DT - 1e-6)) * DT, "open-loop"
                    offsets[name] = round((d - self.elapsed[name]) * 1000)
                    outcome = self.rules[name](offsets[name])
                    if outcome != "success" and failure is None:
                        failure = outcome
            t += d
            switches.append(Switch(p.name, t, reason))
        if config.trigger == "open-loop":
            self.offsets.append(offsets)
        return SimpleNamespace(success=failure is None, failure=failure,
                               shape_sequence=["D", "C", "A" if failure is None else "B"], switches=switches)


def fake_scan(rules: dict, elapsed: dict, grid: Grid, **kw):
    trials = FakeTrials(rules, elapsed, kw.pop("vision_reason", "trigger"))
    program = fake_program(*rules)
    config = TrialConfig(scenario="one-handed", trigger=kw.pop("trigger", "vision"))
    scan = scan_window(config, grid, runner=trials, program=program, workers=kw.pop("workers", 1), **kw)
    return scan, trials


@pytest.mark.parametrize("mode, reference", [("vision", "vision"), ("predictive", "predictive"),
                                             ("oracle", "oracle"), ("open-loop", "vision")])
def test_the_moments_come_from_a_trial_in_the_configs_trigger_mode(mode, reference):
    scan, trials = fake_scan({"t": between(-12, 38)}, {"t": 0.3}, ONE, trigger=mode)
    assert trials.modes[0] == reference and scan.vision["trigger"] == reference
    assert set(trials.modes[1:]) == {"open-loop"}  # the forced switches


ONE = Grid(-0.20, 0.40, 0.02)


def test_the_window_is_the_run_of_successes_around_zero_refined_to_one_ms():
    scan, trials = fake_scan({"t": between(-12, 38)}, {"t": 0.3}, ONE)
    t = scan.switches["t"]
    assert t.window_s == [-0.012, 0.038] and t.window_ms == pytest.approx(50.0)
    assert t.open_ends == [False, False]
    # the failures next to each edge were run, 1 ms beyond it
    assert t.outcomes[t.offsets_s.index(-0.013)] == "crease"
    assert t.outcomes[t.offsets_s.index(0.039)] == "wrong-final-shape"
    assert t.offsets_s == sorted(t.offsets_s) and len(t.offsets_s) == len(set(t.offsets_s))
    assert len(t.outcomes) == len(t.offsets_s) == len(t.shapes) == len(t.switched_s)
    assert set(t.refined_s) <= set(t.offsets_s) and -0.013 in t.refined_s
    assert scan.trials == 1 + len(t.offsets_s) == 1 + len(trials.offsets)
    # the grid was run as given: every grid offset is among the offsets
    assert {round(-0.2 + 0.02 * i, 6) for i in range(31)} <= set(t.offsets_s)
    assert describe_window(t) == "t: window −12 ms … +38 ms (50 ms wide) around the vision trigger at 0.800 s"
    assert t.elsewhere_s == []


def test_successes_past_a_failure_are_not_the_window():
    rule = lambda ms: "success" if -25 <= ms <= 25 or 60 <= ms <= 100 else "slip"  # noqa: E731
    t = fake_scan({"t": rule}, {"t": 0.3}, ONE)[0].switches["t"]
    assert t.window_s == [-0.025, 0.025] and t.window_ms == pytest.approx(50.0)
    assert t.elsewhere_s == [0.06, 0.08, 0.1]
    assert t.outcomes[t.offsets_s.index(0.04)] == "slip"


def test_no_window_when_offset_zero_fails():
    t = fake_scan({"t": lambda ms: "success" if ms > 5 else "crease"}, {"t": 0.3}, ONE)[0].switches["t"]
    assert t.window_s is None and t.window_ms == 0.0 and t.refined_s == []
    assert t.outcomes[t.offsets_s.index(0.0)] == "crease"
    assert "no window" in describe_window(t) and "(crease)" in describe_window(t)


def test_a_window_reaching_the_grid_end_is_open_there_and_walked_in_full_only_near_zero():
    t = fake_scan({"t": lambda ms: "success"}, {"t": 0.3}, ONE)[0].switches["t"]
    assert t.open_ends == [True, True] and t.window_s == [-0.2, 0.4]
    walked = {round(o * 1000) for o in t.refined_s}
    assert walked == {ms for ms in range(-100, 101) if ms % 20}  # every ms within ±100 ms, off the grid
    assert "≤ −200 ms … ≥ +400 ms (≥ 600 ms wide" in describe_window(t)
    t = fake_scan({"t": lambda ms: "success" if ms >= -30 else "crease"}, {"t": 0.3}, ONE)[0].switches["t"]
    assert t.open_ends == [False, True] and t.window_s == [-0.03, 0.4]


def test_refinement_stops_at_the_resolution():
    for resolution in (0.001, 0.003, 0.01):
        scan, _ = fake_scan({"t": between(-47, 13)}, {"t": 0.3}, ONE, resolution_s=resolution)
        t = scan.switches["t"]
        e = window_edges({round(o / DT): r for o, r in zip(t.offsets_s, t.outcomes)})
        assert e.fail_lo is not None and e.fail_hi is not None
        assert (e.lo - e.fail_lo) * DT <= resolution + 1e-9 and (e.fail_hi - e.hi) * DT <= resolution + 1e-9
        # the true edges lie within the bracket
        assert e.fail_lo < -47 <= e.lo and e.hi <= 13 < e.fail_hi
    assert fake_scan({"t": between(-47, 13)}, {"t": 0.3}, ONE)[0].switches["t"].window_s == [-0.047, 0.013]


def test_offsets_before_the_phase_start_are_skipped_and_its_first_step_run_instead():
    scan, trials = fake_scan({"t": between(-30, 30)}, {"t": 0.05}, ONE)
    t = scan.switches["t"]
    assert t.skipped_offsets_s == [-0.2, -0.18, -0.16, -0.14, -0.12, -0.1, -0.08, -0.06]
    assert min(t.offsets_s) == -0.049 and min(o["t"] for o in trials.offsets) == -49
    assert t.phase_start and t.window_s == [-0.03, 0.03] and t.open_ends == [False, False]
    # a window reaching the phase's first step is closed there: the switch can come no earlier
    t = fake_scan({"t": between(-100, 30)}, {"t": 0.05}, ONE)[0].switches["t"]
    assert t.window_s == [-0.049, 0.03] and t.open_ends == [False, False] and t.window_ms == pytest.approx(79.0)
    assert "from the phase's first step" in describe_window(t)


def test_every_trigger_is_scanned_in_turn_the_others_kept_at_their_vision_moment():
    rules = {"t1": between(-100, 30), "t2": between(-2, 4)}
    scan, trials = fake_scan(rules, {"t1": 0.4, "t2": 0.25}, Grid(-0.05, 0.05, 0.005))
    assert list(scan.switches) == ["t1", "t2"]
    assert scan.switches["t1"].open_ends == [True, False] and scan.switches["t1"].window_s == [-0.05, 0.03]
    assert scan.switches["t2"].window_s == [-0.002, 0.004]
    # every open-loop trial moves one switch only
    assert all(sum(v != 0 for v in o.values()) <= 1 for o in trials.offsets)
    t1 = scan.switches["t1"]
    assert t1.trigger_s == pytest.approx(0.9) and scan.switches["t2"].trigger_s == pytest.approx(1.25)
    out = scan.to_dict()
    assert out["offsets_s"] == scan.switches["t2"].offsets_s and out["window_ms"] == pytest.approx(6.0)
    assert out["window_s"] == [-0.002, 0.004] and out["trigger"] == "t2"
    for name in ("t1", "t2"):
        s = out["switches"][name]
        assert set(s) >= {"offsets_s", "outcomes", "shapes", "window_s", "window_ms", "open_ends", "trigger_s",
                          "phase", "edge"}
    json.dumps(out)
    only = fake_scan(rules, {"t1": 0.4, "t2": 0.25}, Grid(-0.05, 0.05, 0.005), triggers=["t2"])[0]
    assert list(only.switches) == ["t2"] and only.switches["t2"].offsets_s == scan.switches["t2"].offsets_s


def test_a_vision_trial_that_never_triggers_is_an_error():
    with pytest.raises(NoVisionTrigger, match="never triggered t.*timed out"):
        fake_scan({"t": between(-1, 1)}, {"t": 0.3}, ONE, vision_reason="timeout")


def test_results_do_not_depend_on_the_pool_and_progress_counts_every_trial():
    rules = {"t1": between(-33, 7), "t2": between(-4, 19)}
    seen: list[tuple[int, int]] = []
    inline, _ = fake_scan(rules, {"t1": 0.4, "t2": 0.25}, ONE, progress=lambda d, t: seen.append((d, t)))
    with ThreadPoolExecutor(3) as pool:
        pooled, _ = fake_scan(rules, {"t1": 0.4, "t2": 0.25}, ONE, executor=pool)
    a, b = inline.to_dict(), pooled.to_dict()
    a.pop("wall_s"), b.pop("wall_s")
    assert a == b
    dones = [d for d, _ in seen]
    assert dones == sorted(dones) and sorted(set(dones)) == list(range(1, inline.trials + 1))
    assert seen[-1] == (inline.trials, inline.trials) and all(d <= t for d, t in seen)


def test_grid_checks_and_defaults():
    assert DEFAULT_GRIDS["one-handed"] == Grid(-0.2, 0.4, 0.02) and default_grid("two-handed") == Grid(-0.05, 0.05, 0.005)
    assert default_grid("one-handed").count == 31 and default_grid("two-handed").count == 21
    assert grid_for("two-handed", step_s=0.01) == Grid(-0.05, 0.05, 0.01)
    assert Grid(-0.0103, 0.01, 0.004).steps(DT) == [-10, -6, -2, 0, 2, 6, 10]  # snapped to the step, with 0
    for bad, name in (((-0.1, 0.1, 0.0), "step"), ((-0.1, 0.1, -0.01), "step"), ((0.1, 0.05, 0.01), "from"),
                      ((0.0, 0.0, 0.01), "from"), ((0.01, 0.1, 0.01), "from"), ((-0.1, -0.01, 0.01), "to"),
                      ((-0.2, 0.2, 0.4 / MAX_OFFSETS), "step"), ((-math.inf, 0.1, 0.01), "from")):
        with pytest.raises(InvalidParameter) as err:
            Grid(*bad)
        assert err.value.name == name
    Grid(-0.2, 0.2, 0.4 / (MAX_OFFSETS - 1))  # exactly the cap


def test_window_edges_and_refinements_on_steps():
    o = {-20: "crease", 0: "success", 20: "success", 40: "slip", 60: "success"}
    e = window_edges(o)
    assert (e.lo, e.hi, e.fail_lo, e.fail_hi, e.open_lo, e.open_hi) == (0, 20, -20, 40, False, False)
    assert refinements(o, 1) == [-1, -2, 1, 2]  # walk outward from 0, two steps a side
    assert refinements({**o, -5: "success", 5: "success", 10: "success"}, 5) == [-10, -15, 15, 25]
    assert refinements({-1: "crease", 0: "success", 1: "crease"}, 1) == []
    assert window_edges({0: "crease"}).lo is None


def test_forced_program_sets_every_straight_exit_to_its_vision_elapsed():
    p = fake_program("t1", "t2")
    f = forced_program(p, {"wait-t1": 0.4, "wait-t2": 0.25}, "wait-t2", -0.3)
    exits = {ph.name: ph.exit for ph in f.phases}
    assert exits["wait-t1"].fallback_s == pytest.approx(0.4) and exits["wait-t2"].fallback_s == 0.0
    assert exits["grasp"] == p.phases[0].exit and f.name == p.name


def test_plot_draws_every_trigger(tmp_path):
    scan, _ = fake_scan({"t1": between(-33, 7), "t2": lambda ms: "success"}, {"t1": 0.4, "t2": 0.25}, ONE)
    plot_window(scan, str(tmp_path / "w.png"))
    assert (tmp_path / "w.png").stat().st_size > 5000


# -- real physics


def test_a_real_one_handed_a4_scan_succeeds_at_the_vision_moment():
    config = TrialConfig(scenario="one-handed", paper="A4")
    scan = scan_window(config, Grid(-0.02, 0.02, 0.02), workers=2)
    t = scan.switches["t"]
    assert list(scan.switches) == ["t"] and t.phase == "swing-down" and t.edge == "beta"
    assert {-0.02, 0.0, 0.02} <= set(t.offsets_s)  # the grid, and the points refining the window's edges
    assert t.offsets_s == sorted(t.offsets_s) and all(-0.02 <= o <= 0.02 for o in t.offsets_s)
    zero = t.offsets_s.index(0.0)
    assert t.outcomes[zero] == "success" and scan.vision["success"]
    # offset 0 in open loop is the vision trial again: the same switch, the same shapes
    assert t.switched_s[zero] == pytest.approx(t.trigger_s, abs=1e-9)
    assert t.shapes[zero] == scan.vision["shape_sequence"]
    for o, at in zip(t.offsets_s, t.switched_s):
        assert at == pytest.approx(t.trigger_s + o, abs=1e-6)
    assert t.window_s[0] <= 0.0 <= t.window_s[1]
    out = json.loads(json.dumps(scan.to_dict()))
    assert {"offsets_s", "outcomes", "window_s", "window_ms", "switches", "scenario", "paper",
            "orientation"} <= set(out)
    assert len(out["offsets_s"]) == len(out["outcomes"]) == len(t.offsets_s) and out["orientation"] == "long"
    assert out["window_ms"] == pytest.approx((out["window_s"][1] - out["window_s"][0]) * 1000)


def test_a_real_two_handed_a4_window_is_refined_to_the_physics_step():
    scan = scan_window(TrialConfig(scenario="two-handed", paper="A4"), Grid(-0.01, 0.01, 0.01), workers=2)
    t = scan.switches["t2"]
    assert t.phase == "pull" and t.edge == "alpha" and scan.decisive is t
    assert t.outcomes[t.offsets_s.index(0.0)] == "success" and t.refined_s
    steps = {round(o / DT): r for o, r in zip(t.offsets_s, t.outcomes)}
    e = window_edges(steps)
    for open_side, edge, beyond in ((t.open_ends[0], e.lo, e.fail_lo), (t.open_ends[1], e.hi, e.fail_hi)):
        if not open_side:  # a closed edge: the failure next to it is one physics step beyond
            assert abs(beyond - edge) == 1 and steps[beyond] != "success"
    assert t.window_s == pytest.approx([e.lo * DT, e.hi * DT])


def test_the_nominal_one_handed_a4_window_is_finite_on_both_sides():
    """The switch matters: far too early the swing has not yet bent the sheet past flat, far
    too late the free end has swung back, and the window between is tens of ms, not the
    whole swing."""
    config = TrialConfig(scenario="one-handed", paper="A4")
    scan = scan_window(config, Grid(-0.1, 0.1, 0.1), workers=2)
    t = scan.switches["t"]
    outcome = dict(zip(t.offsets_s, t.outcomes))
    assert outcome[0.0] == "success"
    assert outcome[-0.1] == "early"  # the arm stopped before the free end was flat
    assert outcome[0.1] in ("late", "crease")  # pushed once the sheet had swung past E
    assert t.open_ends == [False, False] and t.window_s[0] < 0.0 < t.window_s[1]
    assert 2.0 < t.window_ms < 50.0, t.window_ms  # the whole swing-down is 220 ms


def test_the_walk_finds_the_run_around_zero_where_outcomes_alternate_between_grid_points():
    """Between a failing grid point and 0 the outcomes may change more than once (a switch
    10 ms early creases, 30 ms early succeeds, 50 ms early is early): the window is the run
    that holds 0, found step by step, not the edge a bisection would land on."""
    def rule(ms: int) -> str:
        if -8 <= ms <= 3 or -35 <= ms <= -25:
            return "success"
        return "early" if ms < -35 else ("crease" if ms < 0 else "late")
    t = fake_scan({"t": rule}, {"t": 0.3}, Grid(-0.1, 0.1, 0.1))[0].switches["t"]
    assert t.window_s == [-0.008, 0.003] and t.window_ms == pytest.approx(11.0)
    assert t.outcomes[t.offsets_s.index(-0.009)] == "crease" and t.outcomes[t.offsets_s.index(0.004)] == "late"
