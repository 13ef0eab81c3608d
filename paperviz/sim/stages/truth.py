"""The truth stage: what the simulator knows and the controller never sees, the sheet's
shape at every step and, for each phase that ends on a straight edge, the moment its edge
really went straight and the moment a perfect camera would have switched (a switch's
on-time window is worked out from them)."""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from paperviz.control.oracle import marker_spline_bend
from paperviz.control.program import ProgramRunner
from paperviz.errors import SimulationDiverged
from paperviz.paper.model import SheetModel
from paperviz.paper.runner import ShapeRuns
from paperviz.paper.shapes import EdgeCurvatures, classify_bends, edge_curvatures
from paperviz.paper.state import SheetState
from paperviz.sim.stages.hand import HandStage
from paperviz.sim.stages.physics import PhysicsStage
from paperviz.vision.markers import MarkerLayout
from paperviz.vision.trigger import StraightnessTrigger, TriggerSettings

# The ground-truth straight moment: the oracle's estimator fed to a trigger without lead.
TRUTH_TRIGGER = TriggerSettings()
# A switch within this many camera frames of the moment a perfect camera would have switched
# is on time (TruthStage.window_s): the truth falls on frames, and the camera sees the edge
# in projection, not its 3D bend (on the nominal A4 trials the vision trigger switches 0 and
# 2 frames from the perfect one; docs/experiment.md).
TIMING_TOLERANCE_FRAMES = 2


@dataclass(eq=False)
class Watch:
    """A straight phase watched for its ground truth until until_s (its start plus its
    timeout): truth, a trigger without lead on the edge's true bend (the oracle's estimator),
    fires when the edge goes straight; ideal, the trial's own trigger on it, when a perfect
    camera would have switched; runner gives the phase's commands as if it went on."""

    until_s: float
    layout: MarkerLayout
    runner: ProgramRunner
    truth: StraightnessTrigger
    ideal: StraightnessTrigger
    truth_s: float | None = None
    ideal_s: float | None = None

    def feed(self, t: float, bend: float) -> bool:
        """One frame's bend; True when the watch is over (both fired, or the time is up)."""
        if self.truth_s is None and self.truth.update(t, bend) is not None:
            self.truth_s = t
        if self.ideal_s is None and self.ideal.update(t, bend) is not None:
            self.ideal_s = t
        return (self.truth_s is not None and self.ideal_s is not None) or t >= self.until_s


class TruthStage:
    """model's sheet, its tracked edges (layouts) and the trial's trigger settings (their
    lead_s, s), camera frames every frame_every physics steps at fps.

    observe(t, q) after every step: the edge curvatures and shape (A–E) of the sheet at q,
    added to shapes once the program's set-up is over (the flat sheet sagging into its start
    shape while the hand takes it is not a shape of the trial). At a camera frame, feed(t, q) gives the watched edges their true bend;
    begin(t, runner) when a phase begins watches it if it ends on a straight edge;
    left(name, runner, state, hand) when the program leaves a phase still watched goes on from
    there as if the phase's move had gone on. truth_s and ideal_s: each straight phase's
    moments (None: not within its timeout).
    """

    def __init__(self, model: SheetModel, layouts: tuple[MarkerLayout, ...], settings: TriggerSettings,
                 fps: float, frame_every: int) -> None:
        self.model, self.layouts, self.settings = model, layouts, settings
        self.fps, self.frame_every = fps, frame_every
        self.shapes = ShapeRuns()
        self.truth_s: dict[str, float | None] = {}
        self.ideal_s: dict[str, float | None] = {}
        self.watching: dict[str, Watch] = {}
        self._counting = True  # past the set-up phases

    def observe(self, t: float, q: np.ndarray) -> tuple[EdgeCurvatures, str]:
        c = edge_curvatures(self.model, q)
        shape = classify_bends(c.alpha_bend, c.beta_bend)
        if self._counting:
            self.shapes.add(t, shape)
        return c, shape

    def begin(self, t: float, runner: ProgramRunner) -> None:
        """runner's current phase begins at t: the sheet's shapes count unless it is set-up;
        watch its edge for the moment it really goes straight."""
        phase = runner.phase
        self._counting = phase is None or not phase.setup
        if phase is None or phase.exit.kind != "straight" or phase.name in self.truth_s:
            return
        self.truth_s[phase.name] = self.ideal_s[phase.name] = None
        layout = next((lay for lay in self.layouts if lay.edge == phase.exit.edge), None)
        if layout is not None:  # (no dots on that edge: no ground truth either)
            # The runner as it stands in this phase: never updated, it goes on giving the
            # phase's targets (its dicts are replaced, never changed, as the real one moves on).
            self.watching[phase.name] = Watch(t + phase.exit.seconds, layout, copy.copy(runner),
                                              StraightnessTrigger(TRUTH_TRIGGER), StraightnessTrigger(self.settings))

    def feed(self, t: float, q: np.ndarray) -> None:
        """Feed the watched edges' true bend at this frame (positions q) to their triggers; a
        watch ends when both have fired or when its phase's timeout has passed."""
        for name, w in list(self.watching.items()):
            if w.feed(t, marker_spline_bend(self.model, q, w.layout)):
                self.truth_s[name], self.ideal_s[name] = w.truth_s, w.ideal_s
                del self.watching[name]

    def left(self, name: str, state: SheetState, hand: HandStage) -> None:
        """The program left phase name: if it was still watched (its truth had not come), go
        on from here as if the phase's move had gone on (copies of the sheet, state, and the
        hand; the phase's commands; no crease or slip checks), until the edge goes straight
        or the phase's timeout."""
        w = self.watching.pop(name, None)
        if w is None:
            return
        physics, hand, runner = PhysicsStage(self.model, state.clone()), hand.fork(), w.runner
        state = physics.state
        dt = physics.dt_s
        command = runner.targets(state.time_s)
        try:
            while state.time_s < w.until_s:
                t0, t1 = state.time_s, state.time_s + dt
                command_next = runner.targets(t1)
                _, grip = hand.step(command, command_next, t0, t1)
                physics.step(grip)
                command = command_next
                if state.step % self.frame_every == 0 and w.feed(
                        state.time_s, marker_spline_bend(self.model, state.particle_q, w.layout)):
                    break
        except SimulationDiverged:
            pass
        self.truth_s[name], self.ideal_s[name] = w.truth_s, w.ideal_s

    def window_s(self, phase: str) -> tuple[float, float] | None:
        """(earliest, latest) switch − truth of a straight phase that is on time, or None
        without a truth moment: within TIMING_TOLERANCE_FRAMES camera frames of the moment a
        perfect camera would have switched (the trigger, lead and all, on the edge's true bend;
        without one, the truth less the trigger's lead). The trigger fires ahead of the straight
        edge on purpose (the hand takes its lead to answer), and nothing that samples at the
        camera's frames can place a switch closer than a frame."""
        truth = self.truth_s.get(phase)
        if truth is None:
            return None
        ideal = self.ideal_s.get(phase)
        centre = (ideal - truth) if ideal is not None else -self.settings.lead_s
        tol = TIMING_TOLERANCE_FRAMES / self.fps
        return (centre - tol, centre + tol)
