"""One trial: physics + hand + camera + vision + controller → events and a result.

Physics steps at 1 kHz; a camera frame is rendered every 1/fps of sim time and the vision
pipeline runs on each; the phase program switches on the trigger of the chosen mode:
`vision` (the camera's straightness trigger, on rendered frames), `open-loop` (the fixed
times tuned on the nominal trial) or `oracle` (the same trigger fed with the simulator's
ground-truth curvature of the tracked edge, for diagnosis). `Trial.frames()` yields the
state as it goes (the web demo streams it); `Trial.run()` returns the result.
"""

from __future__ import annotations

import time
from pathlib import Path
from dataclasses import asdict, dataclass, replace
from typing import TYPE_CHECKING, Iterator, Literal

import numpy as np

from paperviz.control.operations import operation
from paperviz.control.oracle import marker_spline_bend
from paperviz.control.program import ProgramRunner, Switch, TriggerMode
from paperviz.control.scripted import OneHandFingers, TwoHandPads
from paperviz.errors import InvalidParameter, SimulationDiverged
from paperviz.hand.drive import OneHandDrive, TwoHandDrive
from paperviz.hand.grasp import PadSpec, SlipEvent, span_pulls
from paperviz.hand.rig import rig_preset
from paperviz.paper.control import GripControl, Keyframes
from paperviz.paper.crease import CreaseEvent, CreaseMonitor
from paperviz.paper.model import SheetModel, build_model
from paperviz.paper.runner import shape_changes
from paperviz.paper.shapes import EdgeCurvatures, classify_bends, edge_curvatures
from paperviz.paper.solver import step
from paperviz.paper.spec import PRESETS, PaperSpec, paper_preset
from paperviz.paper.state import SheetState
from paperviz.vision.camera import Camera, CameraPose, camera_preset
from paperviz.vision.markers import MARKER_PRESETS, marker_points
from paperviz.vision.pipeline import VisionPipeline, VisionResult, calibrate
from paperviz.vision.render import FrameRenderer, Occluder, RenderOptions
from paperviz.vision.trigger import StraightnessTrigger, TriggerSettings

if TYPE_CHECKING:
    from paperviz.log.recorder import RecordOptions

Scenario = Literal["two-handed", "one-handed"]
SUCCESS_HOLD_S = 0.5  # shape A must last this long at the end
REFERENCE_SHEET_M = 0.18  # the camera presets frame the seed paper's 18 cm sheet
# The hand's joints take a few ms to follow a switch, so the triggers fire that much ahead
# of the straight edge by extrapolating its bend (TriggerSettings.lead_s); tuned on A4.
TRIGGER_LEAD_S = {"two-handed": 0.008, "one-handed": 0.004}


@dataclass(frozen=True)
class TrialConfig:
    """scenario, trigger mode, paper preset and seed; fps of the camera; camera noise (σ grey
    levels); stiffness_factor scales the bending rigidity; grip_offset_m shifts the grip along
    the gripped edge; orientation "short"/"long": which edge lies along x (α)."""

    scenario: Scenario = "two-handed"
    trigger: TriggerMode = "vision"
    paper: str = "A4"
    seed: int = 0
    fps: float = 500.0
    noise_sigma: float = 0.0
    stiffness_factor: float = 1.0
    orientation: Literal["short", "long"] | None = None  # None: short for two hands, long for one
    grip_offset_m: float = 0.0  # the whole grip shifted along the gripped edge (x)
    occlusion: tuple[float, float] | None = None  # (start s, duration s): a finger hides a dot
    occluded_marker: int = 1

    def __post_init__(self) -> None:
        if self.scenario not in ("two-handed", "one-handed"):
            raise InvalidParameter("scenario", self.scenario, "'two-handed' or 'one-handed'")
        if self.trigger not in ("vision", "open-loop", "oracle"):
            raise InvalidParameter("trigger", self.trigger, "'vision', 'open-loop' or 'oracle'")
        if self.paper not in PRESETS:
            raise InvalidParameter("paper", self.paper, "one of " + ", ".join(PRESETS))
        if not 50.0 <= self.fps <= 1000.0:
            raise InvalidParameter("fps", self.fps, "a frame rate from 50 to 1000 frames/s")
        if self.occlusion is not None and not (self.occlusion[0] >= 0 and self.occlusion[1] > 0):
            raise InvalidParameter("occlusion", self.occlusion, "(start ≥ 0 s, duration > 0 s)")
        if self.orientation not in (None, "short", "long"):
            raise InvalidParameter("orientation", self.orientation, "'short' or 'long'")

    @property
    def grip_orientation(self) -> str:
        """Which edge lies along x (α): the two hands hold A4's long sides, bending its short
        edge (the seed paper's experiment); one hand holds the long edge."""
        if self.orientation is not None:
            return self.orientation
        return "short" if self.scenario == "two-handed" else "long"

    def spec(self) -> PaperSpec:
        spec = paper_preset(self.paper)
        if spec.bending_model != "physical":
            spec = spec.with_(bending_model="physical", iterations=1, substeps=0)
        if self.grip_orientation == "long":
            spec = spec.rotated()
        return spec.with_(bending_rigidity_nm=spec.bending_rigidity_nm * self.stiffness_factor)


@dataclass(frozen=True)
class TrialFrame:
    """What a trial shows at one camera frame: time, phase, sheet positions, what the camera
    saw (None in open-loop mode without rendering), the ground-truth shape and the edge
    curvatures it was classified from."""

    time_s: float
    phase: str
    particle_q: np.ndarray
    vision: VisionResult | None
    shape: str
    frame: np.ndarray | None
    curvatures: EdgeCurvatures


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

    @property
    def crease(self) -> bool:
        return bool(self.creases)

    @property
    def rtf(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("inf")

    def to_dict(self) -> dict:
        return {
            "success": self.success,
            "failure": self.failure,
            "shape_sequence": self.shape_sequence,
            "shape_changes": [{"shape": s, "time_s": round(t, 4)} for s, t in self.shape_changes],
            "trigger_times": {k: round(v, 4) for k, v in self.trigger_times.items()},
            "crease": self.crease,
            "slip": self.slip,
            "switches": [{"phase": s.phase, "time_s": round(s.time_s, 4), "reason": s.reason} for s in self.switches],
            "creases": [c.to_dict() for c in self.creases],
            "config": asdict(self.config),
            "timings": {"sim_s": round(self.sim_s, 4), "wall_s": round(self.wall_s, 3), "rtf": round(self.rtf, 3),
                        "frames": self.frames},
        }


def scaled_camera(preset: str, spec: PaperSpec) -> Camera:
    """The preset camera moved out in proportion to the sheet, so it frames it the same way."""
    cam = camera_preset(preset)
    k = max(spec.size_x_m, spec.size_y_m) / REFERENCE_SHEET_M
    eye = cam.eye * k
    target = eye + cam.pose.optical_axis
    return replace(cam, pose=CameraPose.look_at(eye, target))


class Trial:
    """One trial, stepped by frames() (a generator) or all at once by run()."""

    def __init__(self, config: TrialConfig) -> None:
        self.config = config
        self.spec = config.spec()
        self.model: SheetModel = build_model(self.spec)
        self.program = operation(config.scenario, self.spec)
        self.runner = ProgramRunner(self.program, config.trigger)
        two = config.scenario == "two-handed"
        # The hands hold the middle half of each β edge: narrower pads let A4's long flaps fold.
        self.grip = TwoHandPads.on(self.model, 2, max(3, self.model.ny // 2)) if two else OneHandFingers.on(self.model)
        preset = "two-handed" if two else "one-handed"
        self.camera = scaled_camera(preset, self.spec)
        self.layouts = MARKER_PRESETS[preset]
        rng = np.random.default_rng(config.seed)
        self.state = SheetState.rest(self.model)
        self.state.particle_q[:, 2] += rng.normal(0.0, 0.0005, self.model.particle_count)
        self.renderer = FrameRenderer(
            self.model, self.camera, self.layouts, RenderOptions(noise_sigma=config.noise_sigma), seed=config.seed
        )
        reference = None if two else self._hanging_reference()
        triggers = TriggerSettings(lead_s=TRIGGER_LEAD_S[config.scenario])
        self.pipeline = VisionPipeline(calibrate(self.model, self.camera, self.layouts, reference), trigger_settings=triggers)
        self.oracle = {layout.edge: StraightnessTrigger(triggers) for layout in self.layouts}
        self.creases = CreaseMonitor(self.model)
        self.pad = PadSpec()
        self.slips: list[SlipEvent] = []
        self._held = self.grip.ids.copy()
        # Every joint (fingers, wrists, arm) is a motor under 1 kHz PD: the sheet follows the
        # pose the joints reach, so a commanded move takes the time the motors need.
        self.rig = rig_preset(preset, self.spec)
        self.drive = TwoHandDrive(self.rig, self.grip.column_m) if two else OneHandDrive(self.rig)
        self.reached = self.drive.pose()
        self._held_q = self._targets(self.reached)  # where the held particles are now
        self.pose_log: list[tuple[float, dict, dict]] = []  # (t s, commanded pose, reached pose)
        self.trigger_times: dict[str, float] = {}
        self._shapes: list[tuple[float, str]] = []
        self.frames_seen = 0

    def _targets(self, reached: dict) -> np.ndarray:
        """(P, 3) held-particle positions for the pose the hand's joints reached."""
        if isinstance(self.grip, TwoHandPads):
            out = self.grip.targets(reached["inward_m"], reached["lift_m"], reached["tilt_rad"])
        else:
            out = self.grip.targets(reached["pitch_rad"], reached["middle_m"], reached["corners_m"])
        # A grip offset: the sheet sits off-centre in the hand, so the hand (and its pivot) are
        # displaced along x relative to the sheet (and the camera, fixed to the world).
        out[:, 0] += self.config.grip_offset_m
        return out

    @property
    def arm_log(self) -> list[tuple[float, float, float]]:
        """(t s, commanded, reached) arm pitch (rad) of a one-handed trial."""
        return [(t, c.get("pitch_rad", 0.0), r["pitch_rad"]) for t, c, r in self.pose_log if "pitch_rad" in r]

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

    def _check_slip(self, t: float, targets: np.ndarray) -> None:
        """Two hands pulling a straight sheet further apart shear their sponge pads; past the
        friction limit the pad slips and lets go (the paper: overstretching makes the fingers
        slip). The pull comes from the pads' own kinematics (see docs/hand.md)."""
        if not isinstance(self.grip, TwoHandPads) or self.slips:
            return
        n = self.grip.n_left
        rest = self.model.particle_q_rest[self.grip.ids]
        centres_rest = np.stack([rest[:n].mean(axis=0), rest[n:].mean(axis=0)])
        centres_now = np.stack([targets[:n].mean(axis=0), targets[n:].mean(axis=0)])
        k = np.full(2, 2.0 * self.pad.shear_stiffness_n_m)  # two faces per pinch
        pull = float(np.linalg.norm(span_pulls(centres_rest, centres_now, k)[1]))
        if pull > self.pad.friction_limit_n:
            self.slips.append(SlipEvent(t, "right", pull, self.pad.friction_limit_n))
            self._held = self.grip.ids[:n]  # the right hand lets go

    def _hanging_reference(self) -> np.ndarray:
        """The sheet settled in the one-handed grip: the pose the camera is calibrated on."""
        state = SheetState.rest(self.model)
        held = self.grip.targets(0.0, 0.0)
        control = GripControl(self.grip.ids, Keyframes(np.zeros(1), held[None]))
        for _ in range(int(0.5 / self.spec.dt_s)):
            step(self.model, state, state, control)
        return state.particle_q.copy()

    def frames(self, keep_frames: bool = False) -> Iterator[TrialFrame]:
        """Run the trial, yielding at every camera frame; the frame's pixels come with it
        whenever vision rendered them (keep_frames: render them in open-loop mode too)."""
        dt = self.spec.dt_s
        frame_every = max(1, int(round(1.0 / (self.config.fps * dt))))
        state, model = self.state, self.model
        while not self.runner.done:
            t0 = state.time_s
            command = self.runner.targets(t0 + dt)
            reached = self.drive.step(self.runner.targets(t0), command, dt)
            self.pose_log.append((t0 + dt, command, reached))
            a, b = self._held_q, self._targets(reached)
            self.reached, self._held_q = reached, b
            keep = np.isin(self.grip.ids, self._held)
            control = GripControl(self.grip.ids[keep], Keyframes(np.array([t0, t0 + dt]), np.stack([a[keep], b[keep]])))
            step(model, state, state, control)
            self.creases.update(state)
            self._check_slip(state.time_s, b)
            c = edge_curvatures(model, state.particle_q)
            shape = classify_bends(c.alpha_bend, c.beta_bend)
            self._shapes.append((state.time_s, shape))
            straight: set[str] = set()
            vision = frame = None
            if state.step % frame_every == 0:
                if self.config.trigger != "open-loop" or keep_frames:
                    frame = self.renderer.render(state.particle_q, self.occluders(state.time_s))
                    vision = self.pipeline.process(frame, state.time_s)
                    self.frames_seen += 1
                if self.config.trigger == "vision" and vision is not None:
                    straight = {name for name, _ev in vision.triggers}
                elif self.config.trigger == "oracle":
                    for layout in self.layouts:
                        if self.oracle[layout.edge].update(state.time_s, marker_spline_bend(model, state.particle_q, layout)):
                            straight.add(layout.edge)
            phase = self.runner.phase
            switch = self.runner.update(state.time_s, straight)
            if switch is not None and switch.reason in ("trigger", "open-loop", "timeout"):
                self.trigger_times[switch.phase] = switch.time_s
            if state.step % frame_every == 0:
                yield TrialFrame(state.time_s, phase.name if phase else "done", state.particle_q,
                                 vision, shape, frame, c)

    def run(self, record: str | Path | None = None, record_options: "RecordOptions | None" = None) -> TrialResult:
        """Run to the end; record: write the trial's log (MCAP) there as it runs."""
        recorder = None
        if record is not None:
            from paperviz.log.recorder import RecordOptions, TrialRecorder

            recorder = TrialRecorder(self, record, record_options or RecordOptions())
        wall0 = time.perf_counter()
        failure = None
        try:
            for frame in self.frames():
                if recorder is not None:
                    recorder.frame(frame)
        except SimulationDiverged:
            failure = "diverged"
        except BaseException:
            if recorder is not None:
                recorder.abandon()  # the .partial file keeps what was recorded
            raise
        wall = time.perf_counter() - wall0
        result = self._result(failure, wall)
        if recorder is not None:
            recorder.finish(result)
        return result

    def _result(self, failure: str | None, wall_s: float) -> TrialResult:
        changes = shape_changes(self._shapes)
        end = self.state.time_s
        tail = [s for t, s in self._shapes if t >= end - SUCCESS_HOLD_S]
        held_a = bool(tail) and all(s == "A" for s in tail)
        timed_out = any(s.reason == "timeout" for s in self.runner.switches)
        if failure is None:
            if self.creases.creased:
                failure = "crease"
            elif self.slips:
                failure = "slip"
            elif not held_a:
                failure = "marker-lost" if timed_out and self.config.trigger == "vision" else "wrong-final-shape"
        return TrialResult(
            config=self.config,
            success=failure is None,
            failure=failure,
            shape_sequence=[s for s, _ in changes],
            shape_changes=changes,
            trigger_times=dict(self.trigger_times),
            switches=list(self.runner.switches),
            creases=list(self.creases.events),
            slip=bool(self.slips),
            sim_s=end,
            wall_s=wall_s,
            frames=self.frames_seen,
        )


def run_trial(config: TrialConfig, record: str | Path | None = None) -> TrialResult:
    return Trial(config).run(record)
