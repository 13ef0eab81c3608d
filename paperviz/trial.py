"""One trial: physics + hand + camera + vision + controller → frames, events and a result.

Physics steps at 1 kHz; a camera frame is rendered every 1/fps of sim time and the vision
pipeline runs on each; the phase program switches on the trigger of the chosen mode:
`vision` (the camera's straightness trigger, on rendered frames), `open-loop` (the fixed
times tuned on the nominal trial) or `oracle` (the same trigger fed with the simulator's
ground-truth curvature of the tracked edge, for diagnosis).

`Trial.frames()` yields a `TrialFrame` at every camera frame: a self-contained snapshot
(its own copies of the sheet, the hand's poses and joints, what the camera saw, the shape,
and the events since the previous frame), so frames can be queued, recorded or streamed
while the trial goes on. `Trial.setup` describes the trial; `Trial.result` is its outcome
once the frames are exhausted; `Trial.run()` does it all at once. A diverging simulation
ends the frames and becomes a result with failure "diverged".
"""

from __future__ import annotations

import copy
import time
from collections import deque
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Iterator, Mapping

import numpy as np

from paperviz.control.oracle import marker_spline_bend
from paperviz.control.program import Program, ProgramRunner, Switch
from paperviz.errors import PaperVizError, SimulationDiverged
from paperviz.hand.drive import OneHandDrive, TwoHandDrive
from paperviz.hand.finger import Pose
from paperviz.hand.grasp import SPONGE_PAD
from paperviz.hand.grip import SlipWatch, TwoHandPads
from paperviz.hand.rig import Rig
from paperviz.paper.control import GripControl, Keyframes, StepGrip
from paperviz.paper.crease import CreaseEvent, CreaseMonitor
from paperviz.paper.runner import ShapeRuns
from paperviz.paper.shapes import EdgeCurvatures, classify_bends, edge_curvatures
from paperviz.paper.solver import step
from paperviz.paper.state import SheetState
from paperviz.trial_setup import (  # noqa: F401  (TrialConfig and friends are part of this module's API)
    REFERENCE_SHEET_M,
    TRIGGER_LEAD_S,
    Scenario,
    TrialConfig,
    TrialSetup,
    calibration_for,
    describe,
    scaled_camera,
)
from paperviz.paper.hinge import hinge_angles
from paperviz.paper.model import SheetModel
from paperviz.vision.markers import MarkerLayout, marker_points
from paperviz.vision.pipeline import VisionPipeline, VisionResult
from paperviz.vision.predictor import MarkerPredictor
from paperviz.vision.render import FrameRenderer, Occluder, exposure_samples, exposure_steps
from paperviz.vision.trigger import StraightnessTrigger, TriggerSettings

if TYPE_CHECKING:
    from paperviz.log.recorder import RecordOptions

SUCCESS_HOLD_S = 0.5  # shape A must last this long at the end
# The ground-truth straight moment: the oracle's estimator fed to a trigger without lead.
TRUTH_TRIGGER = TriggerSettings()
# A switch within this many camera frames of the moment a perfect camera would have switched
# is on time (Trial.timing_window_s): the truth falls on frames, and the camera sees the edge
# in projection, not its 3D bend (on the nominal A4 trials the vision trigger switches 0 and
# 2 frames from the perfect one; docs/experiment.md).
TIMING_TOLERANCE_FRAMES = 2


class TrialNotFinished(PaperVizError):
    """A trial's result was asked for before its frames were exhausted."""

    def __init__(self, time_s: float) -> None:
        self.time_s = time_s
        super().__init__(f"the trial has not finished (it is at {time_s:.3f} s): step its frames() to the end first")


@dataclass(frozen=True)
class TrialEvent:
    """Something that happened at time_s (s). kind and detail:

    - "switch": the program left a phase: {phase, reason, edge (a straight-edge exit's, or
      None), trigger (that exit's name in the seed's procedure: "t", "t1", "t2", or None),
      next (the phase it went on to, or None at the end)};
    - "trigger": the trial's straightness trigger fired on an edge: {edge, reason
      ("straight", "sign-change", "predicted"), bend, source ("vision" or "oracle")};
    - "shape": the sheet's shape changed (seen at a camera frame): {shape, previous};
    - "crease": a fold became a crease: CreaseEvent.to_dict();
    - "slip": a pad slipped: SlipEvent.to_dict().
    """

    time_s: float
    kind: str
    detail: Mapping[str, object]

    def to_dict(self) -> dict:
        return {"time_s": round(self.time_s, 6), "kind": self.kind, **self.detail}

    @property
    def message(self) -> str:
        """One line for a person (the log's /events, the live page)."""
        d = self.detail
        if self.kind == "switch":
            named = f" {d['trigger']}" if d.get("trigger") else ""
            return f"phase {d['phase']} ended at {self.time_s:.3f} s ({d['reason']}{named})"
        if self.kind == "trigger":
            return f"{d['source']} trigger: the {d['edge']} edge went straight at {self.time_s:.3f} s ({d['reason']})"
        if self.kind == "shape":
            return f"shape {d['shape']}"
        if self.kind == "crease":
            return f"crease at ({d['x_m']:.3f}, {d['y_m']:.3f}) m, fold {d['angle_rad']:.2f} rad"
        if self.kind == "slip":
            return f"the {d['pad']} pad slipped at {d['time_s']:.3f} s ({d['force_n']:.1f} N > {d['limit_n']:.1f} N)"
        return f"{self.kind} at {self.time_s:.3f} s"


@dataclass(frozen=True)
class JointSample:
    """The hand's joints at one instant: position (rad or m), velocity, effort (N·m or N),
    each (J,) in the order of names."""

    names: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


@dataclass(frozen=True, eq=False)
class HandSnapshot:
    """The hand at one instant, from which its pads and links are worked out when asked for
    (a trial run headless never asks): rig: the frozen rig; rig_q: (J,) the rig's joint
    angles; shifts: (F, 3) m, how far each finger is carried besides (its wrist carriage,
    the grip offset)."""

    rig: Rig
    rig_q: np.ndarray
    shifts: np.ndarray

    @cached_property
    def pads(self) -> dict[str, Pose]:
        """Every finger's pad frame in the world."""
        return {f.name: Pose(p.rotation, p.translation + d)
                for f, p, d in zip(self.rig.fingers, self.rig.pad_poses(self.rig_q), self.shifts)}

    @cached_property
    def fingers(self) -> np.ndarray:
        """(F, 3, 3) each finger's joint 0, joint 1 and tip (m) in the world."""
        return self.rig.finger_points(self.rig_q) + self.shifts[:, None, :]


@dataclass(frozen=True, eq=False)
class TrialFrame:
    """What a trial shows at one camera frame, as a snapshot nothing later changes.

    time_s, step: sim time (s) and physics step; phase: the program's phase ("done" after it);
    particle_q: (N, 3) float64 sheet positions (m); command: the program's commanded pose
    (set-point name → value); reached: the pose the joints reached (two hands: (left, right)
    pairs); hand: the hand's joints as drawn, with pads (every finger's pad frame in the
    world) and fingers ((F, 3, 3) each finger's joint 0, joint 1 and tip (m), in
    setup.finger_names order); joints: the joint states;
    vision: what the camera saw (None when vision did not run); frame: the (H, W) uint8
    pixels, when rendered; occluders: what hid the markers from the camera; shape: the
    ground-truth shape (A–E) and curvatures its edge curvatures; events: what happened since
    the previous frame; camera: False only for the last frame when the trial ended between
    two camera frames (it carries the last events).
    """

    time_s: float
    step: int
    phase: str
    particle_q: np.ndarray
    command: Mapping[str, float]
    reached: Mapping[str, object]
    hand: HandSnapshot
    joints: JointSample
    vision: VisionResult | None
    shape: str
    curvatures: EdgeCurvatures
    frame: np.ndarray | None = None
    occluders: tuple[Occluder, ...] = ()
    events: tuple[TrialEvent, ...] = ()
    camera: bool = True

    @property
    def pads(self) -> dict[str, Pose]:
        return self.hand.pads

    @property
    def fingers(self) -> np.ndarray:
        return self.hand.fingers


@dataclass
class TrialResult:
    config: TrialConfig
    success: bool
    failure: str | None
    shape_sequence: list[str]
    shape_changes: list[tuple[str, float]]
    trigger_times: dict[str, float]
    switches: list[Switch]
    creases: list[CreaseEvent]
    slip: bool
    sim_s: float
    wall_s: float
    frames: int
    program: str = ""
    note: str | None = None  # why a trial ended early (e.g. how the simulation diverged)
    # The seed's named switches ("t", or "t1" and "t2"): trigger name → {phase, edge,
    # time_s, reason ("trigger", "open-loop" or "timeout")}, for those that were reached.
    triggers: dict[str, dict] = field(default_factory=dict)
    # Each named switch's timing error: its time minus the moment its edge really went
    # straight (s; negative: early), None when the edge never went straight in the phase's time.
    switch_errors_s: dict[str, float | None] = field(default_factory=dict)
    # Each named switch against its on-time window (Trial.timing_window_s): "early",
    # "on time" or "late"; None without a truth moment.
    switch_timing: dict[str, str | None] = field(default_factory=dict)
    # Predictive mode: the camera frames in which a hidden dot's position was predicted.
    predicted_frames: int = 0

    @property
    def crease(self) -> bool:
        return bool(self.creases)

    @property
    def rtf(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("inf")

    def to_dict(self) -> dict:
        out = {
            "success": self.success,
            "failure": self.failure,
            "shape_sequence": self.shape_sequence,
            "shape_changes": [{"shape": s, "time_s": round(t, 4)} for s, t in self.shape_changes],
            "trigger_times": {k: round(v, 4) for k, v in self.trigger_times.items()},
            "triggers": {k: {**v, "time_s": round(v["time_s"], 4)} for k, v in self.triggers.items()},
            "switch_errors_s": {k: (None if v is None else round(v, 4)) for k, v in self.switch_errors_s.items()},
            "switch_timing": dict(self.switch_timing),
            "predicted_frames": self.predicted_frames,
            "crease": self.crease,
            "slip": self.slip,
            "switches": [{"phase": s.phase, "time_s": round(s.time_s, 4), "reason": s.reason} for s in self.switches],
            "creases": [c.to_dict() for c in self.creases],
            "config": asdict(self.config),
            "program": self.program,
            "timings": {"sim_s": round(self.sim_s, 4), "wall_s": round(self.wall_s, 3), "rtf": round(self.rtf, 3),
                        "frames": self.frames},
        }
        if self.note is not None:
            out["note"] = self.note
        return out


def _pose_values(pose: Mapping[str, object]) -> dict[str, object]:
    """A reached pose with plain floats (two hands: (left, right) tuples), owned by the caller."""
    return {k: (float(v) if np.ndim(v) == 0 else tuple(float(x) for x in np.ravel(v))) for k, v in pose.items()}


@dataclass(eq=False)
class _Watch:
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


def _template(config: TrialConfig, program: Program | None):
    from paperviz.predictive import marker_template  # it runs trials itself

    return marker_template(config, program)


def curled_rest_angles(model: SheetModel, curvature_1_m: float, axis: str = "beta") -> np.ndarray:
    """(H,) hinge rest angles (rad) of the sheet curled to a cylinder of this curvature (1/m;
    + bends the wings toward +z, the top side concave), bending the β edges (curvature along
    y) or the α edges (along x): the angles of the flat sheet wrapped onto that cylinder, so
    every hinge, diagonal ones included, rests where the cylinder puts it."""
    q = model.particle_q_rest.copy()
    k = float(curvature_1_m)
    if k == 0.0:
        return np.zeros(len(model.hinge_ids))
    j = 1 if axis == "beta" else 0  # the coordinate along which the sheet curves
    s = q[:, j]
    q[:, j] = np.sin(k * s) / k
    q[:, 2] = q[:, 2] + (1.0 - np.cos(k * s)) / k
    return hinge_angles(q, model.hinge_ids)


class Trial:
    """One trial, stepped by frames() (a generator) or all at once by run().

    program: the phases to run (default: the operation's for config.scenario).
    """

    def __init__(self, config: TrialConfig, program: Program | None = None) -> None:
        self.config = config
        setup = describe(config, program)
        spec, model = setup.spec, setup.model
        self.spec, self.model, self.program = spec, model, setup.program
        self.runner = ProgramRunner(self.program, config.trigger)
        self.grip = setup.grip
        self.camera, self.layouts = setup.camera, setup.layouts
        rng = np.random.default_rng(config.seed)
        self.state = SheetState.rest(model)
        self.state.particle_q[:, 2] += rng.normal(0.0, 0.0005, model.particle_count)
        if config.curl_per_m != 0.0:  # a handled sheet's natural curl: its hinges rest bent
            self.state.hinge_rest_angle[:] = curled_rest_angles(model, config.curl_per_m, config.curl_axis)
        self.renderer = FrameRenderer(model, self.camera, self.layouts, setup.render_options, seed=config.seed)
        triggers = TriggerSettings(lead_s=TRIGGER_LEAD_S[config.scenario])
        # Predictive mode: hidden dots come from the nominal sheet run along the same program.
        self.predictor = MarkerPredictor(_template(config, program)) if config.trigger == "predictive" else None
        self.pipeline = VisionPipeline(setup.calibration, trigger_settings=triggers, predictor=self.predictor)
        self.oracle = {layout.edge: StraightnessTrigger(triggers) for layout in self.layouts}
        self.creases = CreaseMonitor(model)
        two = isinstance(self.grip, TwoHandPads)
        self.slip = SlipWatch(self.grip, SPONGE_PAD) if two else None
        # Every joint (fingers, wrists, arm) is a motor under 1 kHz PD: the sheet follows the
        # pose the joints reach, so a commanded move takes the time the motors need.
        self.rig = setup.rig
        latency = config.servo_latency_s
        self.drive = (TwoHandDrive(self.rig, self.grip.column_m, latency_s=latency) if two
                      else OneHandDrive(self.rig, latency_s=latency))
        self.setup: TrialSetup = replace(setup, joint_names=tuple(self.drive.joint_names))
        # finger index → the joints (x, z) of the wrist carriage that carries it (two hands).
        names = self.setup.joint_names
        self._carried = {i: (names.index(f"{side}-wrist/x"), names.index(f"{side}-wrist/z"))
                         for i, f in enumerate(self.setup.finger_names)
                         for side in ("left", "right") if f.startswith(side) and f"{side}-wrist/x" in names}
        self._offset = np.array([config.grip_offset_m, 0.0, 0.0])
        self._held_q = self._targets(self.drive.pose())  # where the held particles are now
        self._held_ids = GripControl(self.grip.ids, Keyframes(np.zeros(1), self._held_q[None])).particle_ids
        self._keep: np.ndarray | None = None  # after a slip: which of the grip's particles are held
        self.trigger_times: dict[str, float] = {}
        self._shapes = ShapeRuns()
        self.frames_seen = 0
        self.predicted_frames = 0  # camera frames in which a hidden dot's position was predicted
        self._events: list[TrialEvent] = []
        self._last_frame_shape: str | None = None
        self._lost_in: set[str] = set()  # phases waiting for a trigger while vision lost a marker
        # The ground truth of each straight phase (_Watch): when its edge really went straight
        # and when a perfect camera would have switched, had the phase's move gone on.
        self._truth: dict[str, float | None] = {}
        self._ideal: dict[str, float | None] = {}
        self._watching: dict[str, _Watch] = {}
        self._lead_settings = triggers
        # Motion blur: the sheet's positions at the last physics steps, newest first.
        self._past_q: deque[np.ndarray] = deque(maxlen=exposure_steps(config.exposure_s, spec.dt_s) + 1)
        self._result: TrialResult | None = None
        self._started = False

    def _targets(self, reached: dict) -> np.ndarray:
        """(P, 3) held-particle positions for the pose the hand's joints reached. A grip
        offset: the sheet sits off-centre in the hand, so the hand (and its pivot) are
        displaced along x relative to the sheet (and the camera, fixed to the world)."""
        return self.grip.held_positions(reached) + self._offset

    def occluders(self, t: float) -> list[Occluder]:
        """A fingertip between the camera and one dot while the occlusion lasts."""
        occ = self.config.occlusion
        if occ is None or not occ[0] <= t < occ[0] + occ[1]:
            return []
        layout = self.layouts[0]
        dot = marker_points(self.model, self.state.particle_q, layout)[min(self.config.occluded_marker, layout.count - 1)]
        towards = self.camera.eye - dot
        centre = dot + 0.3 * towards
        side = np.cross(towards, [0.0, 0.0, 1.0])
        side /= max(np.linalg.norm(side), 1e-12)
        up = np.cross(side, towards / np.linalg.norm(towards))
        half = 0.3 * max(self.spec.size_x_m, self.spec.size_y_m) / REFERENCE_SHEET_M * 0.01
        return [Occluder(np.array([centre + half * (a * side + b * up) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]))]

    # -- stepping

    def frames(self, keep_frames: bool = False) -> Iterator[TrialFrame]:
        """Run the trial, yielding a TrialFrame at every camera frame; the frame's pixels come
        with it whenever vision rendered them (keep_frames: render them in open-loop mode
        too). When the frames are exhausted, `result` holds the outcome."""
        if self._started:
            raise PaperVizError("a trial runs once: make a new Trial to run it again")
        self._started = True
        wall0 = time.perf_counter()
        failure = note = None
        try:
            yield from self._frames(keep_frames)
        except SimulationDiverged as err:
            failure, note = "diverged", str(err)
        finally:
            self._wall_s = time.perf_counter() - wall0
        self._result = self._make_result(failure, note, self._wall_s)

    def _frames(self, keep_frames: bool) -> Iterator[TrialFrame]:
        dt = self.spec.dt_s
        frame_every = max(1, int(round(1.0 / (self.config.fps * dt))))
        state, model, runner = self.state, self.model, self.runner
        render = self.config.trigger != "open-loop" or keep_frames
        command = runner.targets(state.time_s)
        self._watch_from(state.time_s)
        if self.predictor is not None:
            self.predictor.begin_phase(runner.phase.name if runner.phase else None, state.time_s)
        blur = self.config.exposure_s > 0.0
        if blur:
            self._past_q.appendleft(state.particle_q.copy())
        while not runner.done:
            t0 = state.time_s
            t1 = t0 + dt
            command_next = runner.targets(t1)
            reached = self.drive.step(command, command_next, dt)
            a, b = self._held_q, self._targets(reached)
            self._held_q = b
            if self._keep is None:
                grip = StepGrip(self._held_ids, t0, t1, a, b)
            else:
                grip = StepGrip(self._held_ids, t0, t1, a[self._keep], b[self._keep])
            step(model, state, state, grip)
            if blur:
                self._past_q.appendleft(state.particle_q.copy())
            for c in self.creases.update(state):
                self._events.append(TrialEvent(state.time_s, "crease", c.to_dict()))
            if self.slip is not None and (slip := self.slip.check(state.time_s, b)) is not None:
                self._keep = self.slip.held_mask()
                self._held_ids = self.grip.ids[self._keep]
                self._events.append(TrialEvent(state.time_s, "slip", slip.to_dict()))
            c = edge_curvatures(model, state.particle_q)
            shape = classify_bends(c.alpha_bend, c.beta_bend)
            self._shapes.add(state.time_s, shape)
            at_frame = state.step % frame_every == 0
            straight: set[str] = set()
            vision = frame = None
            occluders: list[Occluder] = []
            if at_frame:
                if render:
                    occluders = self.occluders(state.time_s)
                    if blur:  # the frame integrates the light over the exposure
                        qs = exposure_samples(list(self._past_q), dt, self.config.exposure_s)
                        frame = self.renderer.render_exposure(qs, occluders)
                    else:
                        frame = self.renderer.render(state.particle_q, occluders)
                    vision = self.pipeline.process(frame, state.time_s)
                    self.frames_seen += 1
                    self.predicted_frames += vision.predicted
                elif self.config.occlusion is not None:
                    occluders = self.occluders(state.time_s)
                straight = self._straight_edges(state.time_s, vision)
                if self._watching:
                    self._watch_truth(state.time_s, state.particle_q)
            phase = runner.phase
            if vision is not None and vision.markers_lost and phase is not None and phase.exit.kind == "straight":
                self._lost_in.add(phase.name)
            switch = runner.update(state.time_s, straight)
            if switch is not None:
                self._switched(switch, phase)
                if switch.phase in self._watching:
                    self._phase_left(switch.phase)
                self._watch_from(state.time_s)
                if self.predictor is not None:
                    self.predictor.begin_phase(runner.phase.name if runner.phase else None, switch.time_s)
            command = command_next if switch is None else runner.targets(t1)
            if at_frame:
                yield self._snapshot(phase.name if phase else "done", command_next, reached, vision, shape, c,
                                     frame, occluders)
            elif runner.done:  # the end, between two camera frames: one more frame for the last events
                yield replace(self._snapshot("done", command_next, reached, None, shape, c, None, occluders),
                              camera=False)

    def _straight_edges(self, t: float, vision: VisionResult | None) -> set[str]:
        """Edges the trigger of this trial's mode says went straight at this frame."""
        out: set[str] = set()
        if self.config.trigger in ("vision", "predictive") and vision is not None:
            for edge, ev in vision.triggers:
                out.add(edge)
                source = "predictive" if vision.edge(edge).predicted is not None else "vision"
                self._events.append(TrialEvent(t, "trigger", {"edge": edge, "reason": ev.reason,
                                                              "bend": float(ev.bend), "source": source}))
        elif self.config.trigger == "oracle":
            for layout in self.layouts:
                ev = self.oracle[layout.edge].update(t, marker_spline_bend(self.model, self.state.particle_q, layout))
                if ev:
                    out.add(layout.edge)
                    self._events.append(TrialEvent(t, "trigger", {"edge": layout.edge, "reason": ev.reason,
                                                                  "bend": float(ev.bend), "source": "oracle"}))
        return out

    def _watch_from(self, t: float) -> None:
        """A straight phase begins at t: watch its edge for the moment it really goes straight."""
        phase = self.runner.phase
        if phase is None or phase.exit.kind != "straight" or phase.name in self._truth:
            return
        self._truth[phase.name] = self._ideal[phase.name] = None
        layout = next((lay for lay in self.layouts if lay.edge == phase.exit.edge), None)
        if layout is not None:  # (no dots on that edge: no ground truth either)
            # The runner as it stands in this phase: never updated, it goes on giving the
            # phase's targets (its dicts are replaced, never changed, as the real one moves on).
            self._watching[phase.name] = _Watch(t + phase.exit.seconds, layout, copy.copy(self.runner),
                                                StraightnessTrigger(TRUTH_TRIGGER),
                                                StraightnessTrigger(self._lead_settings))

    def _watch_truth(self, t: float, q: np.ndarray) -> None:
        """Feed the watched edges' true bend at this frame (positions q) to their triggers; a
        watch ends when both have fired or when its phase's timeout has passed."""
        for name, w in list(self._watching.items()):
            if w.feed(t, marker_spline_bend(self.model, q, w.layout)):
                self._truth[name], self._ideal[name] = w.truth_s, w.ideal_s
                del self._watching[name]

    def _phase_left(self, name: str) -> None:
        """The program left a watched phase before its truth came: go on from here as if the
        phase's move had gone on (a copy of the sheet and the hand, the phase's commands, no
        crease or slip checks), until the edge goes straight or the phase's timeout."""
        w = self._watching.pop(name)
        state, drive, runner = self.state.clone(), copy.deepcopy(self.drive), w.runner
        dt = self.spec.dt_s
        frame_every = max(1, int(round(1.0 / (self.config.fps * dt))))
        keep = self._keep
        a = self._held_q
        command = runner.targets(state.time_s)
        try:
            while state.time_s < w.until_s:
                t0, t1 = state.time_s, state.time_s + dt
                command_next = runner.targets(t1)
                b = self._targets(drive.step(command, command_next, dt))
                grip = StepGrip(self._held_ids, t0, t1, a, b) if keep is None else \
                    StepGrip(self._held_ids, t0, t1, a[keep], b[keep])
                step(self.model, state, state, grip)
                a, command = b, command_next
                if state.step % frame_every == 0 and w.feed(
                        state.time_s, marker_spline_bend(self.model, state.particle_q, w.layout)):
                    break
        except SimulationDiverged:
            pass
        self._truth[name], self._ideal[name] = w.truth_s, w.ideal_s

    def _switched(self, switch: Switch, phase) -> None:
        if switch.reason in ("trigger", "open-loop", "timeout"):
            self.trigger_times[switch.phase] = switch.time_s
        straight = phase is not None and phase.exit.kind == "straight"
        edge = phase.exit.edge if straight else None
        name = phase.switch_name if phase is not None else None
        nxt = self.runner.phase
        self._events.append(TrialEvent(switch.time_s, "switch", {"phase": switch.phase, "reason": switch.reason,
                                                                 "edge": edge, "trigger": name,
                                                                 "next": nxt.name if nxt else None}))

    def _snapshot(self, phase: str, command: dict, reached: dict, vision, shape: str, c: EdgeCurvatures,
                  frame, occluders) -> TrialFrame:
        state = self.state
        if shape != self._last_frame_shape:
            self._events.append(TrialEvent(state.time_s, "shape", {"shape": shape, "previous": self._last_frame_shape}))
            self._last_frame_shape = shape
        drive = self.drive
        q = drive.q
        shifts = np.tile(self._offset, (len(self.rig.fingers), 1))
        for i, (jx, jz) in self._carried.items():  # a wrist carriage carries its fingers
            shifts[i, 0] += q[jx]
            shifts[i, 2] += q[jz]
        events, self._events = tuple(self._events), []
        return TrialFrame(
            time_s=state.time_s,
            step=state.step,
            phase=phase,
            particle_q=state.particle_q.copy(),
            command=dict(command),
            reached=_pose_values(reached),
            hand=HandSnapshot(self.rig, q[: self.rig.joint_count], shifts),
            joints=JointSample(self.setup.joint_names, q, drive.qd, drive.effort),
            vision=vision,
            shape=shape,
            curvatures=c,
            frame=frame,
            occluders=tuple(occluders),
            events=events,
        )

    # -- the outcome

    @property
    def result(self) -> TrialResult:
        """The outcome, once frames() is exhausted (run() returns it too)."""
        if self._result is None:
            raise TrialNotFinished(self.state.time_s)
        return self._result

    def run(self, record: str | Path | None = None, record_options: "RecordOptions | None" = None) -> TrialResult:
        """Run to the end; record: write the trial's log (MCAP) there as it runs."""
        recorder = None
        if record is not None:
            from paperviz.log.recorder import RecordOptions, TrialRecorder

            recorder = TrialRecorder(self.setup, record, record_options or RecordOptions())
        try:
            for frame in self.frames():
                if recorder is not None:
                    recorder.frame(frame)
        except BaseException:
            if recorder is not None:
                recorder.abandon()  # the .partial file keeps what was recorded
            raise
        if recorder is not None:
            recorder.finish(self.result)
        return self.result

    def _make_result(self, failure: str | None, note: str | None, wall_s: float) -> TrialResult:
        changes = self._shapes.changes()
        end = self.state.time_s
        held_a = self._shapes.held_a_since(end - SUCCESS_HOLD_S)
        # A trigger that never came because the camera lost a marker while waiting for it.
        lost = any(s.reason == "timeout" and s.phase in self._lost_in for s in self.runner.switches)
        triggers = self._named_triggers()
        errors = self._switch_errors(triggers)
        timing = self._timing(triggers, errors)
        if failure is None:
            off = self._off_time(triggers, errors)
            slipped = self.slip is not None and self.slip.slip is not None
            if self.creases.creased:
                failure = "crease"
            elif slipped:
                failure = "slip"
            elif not held_a:
                failure = "wrong-final-shape"
            # The failure is named by its cause where the trial knows it (the seed's account:
            # fixed timing fails by switching at the wrong moment, vision by losing a marker),
            # the symptom staying in the result (crease, creases, slip) and the note: a trigger
            # that never came because the camera lost a marker is `marker-lost`; a crease or a
            # wrong final shape after a switch off its moment is that switch's `early`/`late`.
            # A slip stays a slip (the pads let go: the hand no longer holds the sheet).
            symptom = failure
            if failure is not None and lost:
                failure = "marker-lost"
            elif failure in ("crease", "wrong-final-shape") and off is not None:
                failure = off[1]
            if symptom is not None and off is not None:
                name, kind, error, window = off
                note = self._timing_note(name, kind, error, window, symptom,
                                         lost=triggers[name]["phase"] in self._lost_in)
        return TrialResult(
            config=self.config,
            success=failure is None,
            failure=failure,
            shape_sequence=[s for s, _ in changes],
            shape_changes=changes,
            trigger_times=dict(self.trigger_times),
            switches=list(self.runner.switches),
            creases=list(self.creases.events),
            slip=self.slip is not None and self.slip.slip is not None,
            sim_s=end,
            wall_s=wall_s,
            frames=self.frames_seen,
            program=self.program.name,
            note=note,
            triggers=triggers,
            switch_errors_s=errors,
            switch_timing=timing,
            predicted_frames=self.predicted_frames,
        )

    def _switch_errors(self, triggers: dict[str, dict]) -> dict[str, float | None]:
        """Every named switch's time minus its truth moment (None when the truth never came)."""
        out: dict[str, float | None] = {}
        for name, t in triggers.items():
            truth = self._truth.get(t["phase"])
            out[name] = None if truth is None else t["time_s"] - truth
        return out

    def timing_window_s(self, phase: str) -> tuple[float, float] | None:
        """(earliest, latest) switch − truth of a straight phase that is on time, or None
        without a truth moment: within TIMING_TOLERANCE_FRAMES camera frames of the moment a
        perfect camera would have switched (the trigger, lead and all, on the edge's true bend;
        without one, the truth less the lead). The trigger fires ahead of the straight edge on
        purpose (the hand takes its lead to answer), and nothing that samples at the camera's
        frames can place a switch closer than a frame."""
        truth = self._truth.get(phase)
        if truth is None:
            return None
        ideal = self._ideal.get(phase)
        centre = (ideal - truth) if ideal is not None else -TRIGGER_LEAD_S[self.config.scenario]
        tol = TIMING_TOLERANCE_FRAMES / self.config.fps
        return (centre - tol, centre + tol)

    def _timing(self, triggers: dict[str, dict], errors: dict[str, float | None]) -> dict[str, str | None]:
        """Every named switch: "early", "on time" or "late" against its window (None: no truth)."""
        out: dict[str, str | None] = {}
        for name, t in triggers.items():
            e, window = errors.get(name), self.timing_window_s(t["phase"])
            if e is None or window is None:
                out[name] = None
            else:
                out[name] = "early" if e < window[0] - 1e-9 else "late" if e > window[1] + 1e-9 else "on time"
        return out

    def _off_time(self, triggers: dict[str, dict], errors: dict[str, float | None]):
        """(name, "early" or "late", error, window) of the first named switch off its window."""
        for name, kind in self._timing(triggers, errors).items():  # in the program's order
            if kind in ("early", "late"):
                return name, kind, errors[name], self.timing_window_s(triggers[name]["phase"])
        return None

    @staticmethod
    def _timing_note(name: str, kind: str, error: float, window: tuple[float, float], failure: str,
                     lost: bool = False) -> str:
        why = "; the camera had lost a marker while waiting for it" if lost else ""
        what = {"crease": "; the sheet creased", "slip": "; a pad slipped"}.get(failure, "")
        return (f"{name} came {kind}: {error * 1e3:+.0f} ms from the moment its edge went straight "
                f"(on time: {window[0] * 1e3:+.0f} to {window[1] * 1e3:+.0f} ms){why}{what}")

    def _named_triggers(self) -> dict[str, dict]:
        out = {}
        for phase in self.program.straight_phases:
            switch = next((s for s in self.runner.switches if s.phase == phase.name), None)
            if switch is not None:
                out[phase.switch_name] = {"phase": phase.name, "edge": phase.exit.edge,
                                                         "time_s": switch.time_s, "reason": switch.reason}
        return out


def run_trial(config: TrialConfig, record: str | Path | None = None, program: Program | None = None) -> TrialResult:
    return Trial(config, program).run(record)
