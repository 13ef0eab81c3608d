"""What a trial is before it starts: its parameters, and the rig, camera and calibration they give.

`TrialConfig` holds a trial's parameters (the `paperviz run` options); `TrialSetup` is the
frozen description built from them: the sheet (spec, model), the operation's program, the
hand (rig, grip geometry), the camera with its marker layouts, render options and the
vision calibration. A consumer of a trial's frames (the recorder, the live demo) reads the
setup and the frames, never the running trial. `calibration_for` gives the calibration
alone (the ROS 2 import uses it for recorded frames).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Literal

import numpy as np

from paperviz.control.operations import SCENARIOS, operation
from paperviz.control.program import TRIGGER_MODES, TRIGGER_MODES_ALLOWED, Program, TriggerMode
from paperviz.errors import InvalidParameter
from paperviz.hand.grip import OneHandFingers, TwoHandPads
from paperviz.hand.rig import Rig, rig_preset
from paperviz.paper.control import GripControl, Keyframes
from paperviz.paper.model import SheetModel, build_model
from paperviz.paper.solver import step
from paperviz.paper.spec import PRESETS, PaperSpec, paper_preset
from paperviz.paper.state import SheetState
from paperviz.vision.camera import Camera, CameraPose, camera_preset
from paperviz.vision.markers import MARKER_PRESETS, MarkerLayout
from paperviz.vision.pipeline import Calibration, calibrate
from paperviz.vision.render import RenderOptions

Scenario = Literal["two-handed", "one-handed"]
REFERENCE_SHEET_M = 0.18  # the camera presets frame the seed paper's 18 cm sheet
HANGING_SETTLE_S = 0.5  # the one-handed calibration pose: the sheet settled this long in the grip
# The hand's joints take a few ms to follow a switch, so the triggers fire that much ahead
# of the straight edge by extrapolating its bend (TriggerSettings.lead_s); tuned on A4.
TRIGGER_LEAD_S = {"two-handed": 0.008, "one-handed": 0.004}
MAX_LATENCY_S = 0.05  # TrialConfig.servo_latency_s at most (a trial's switching window is a few ms)
MAX_CURL_1_M = 5.0  # |TrialConfig.curl_per_m| at most (a 20 cm radius: far past any flat-lying sheet)
DRAG_FACTOR_RANGE = (0.25, 4.0)  # TrialConfig.drag_factor: a quarter to four times the preset's air drag


@dataclass(frozen=True)
class TrialConfig:
    """scenario, trigger mode, paper preset and seed; fps of the camera; camera noise (σ grey
    levels); stiffness_factor scales the bending rigidity; grip_offset_m shifts the grip along
    the gripped edge; orientation "short"/"long": which edge lies along x (α).

    The sources of variation of the experiment (docs/experiment.md): servo_latency_s delays
    every command to the hand; swing_time_factor scales the ramp of the moves that end on a
    straight edge; curl_per_m (signed, + when the top side is concave) curls the sheet's rest
    shape, bending the edge curl_axis names; exposure_s blurs each frame over the sheet's
    motion during the exposure (0 s: a still snapshot). drag_factor scales the sheet's linear
    air drag (PaperSpec.drag_kg_s), a parameter `paperviz fit` finds (docs/fit.md)."""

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
    # What a real rig varies from trial to trial (docs/experiment.md); the defaults vary nothing.
    servo_latency_s: float = 0.0  # the hand answers every command this late (a delay line)
    swing_time_factor: float = 1.0  # scales the ramp of the moves that end on a straight edge
    curl_per_m: float = 0.0  # the sheet's natural curvature (1/m), + toward the top side (concave up)
    curl_axis: Literal["alpha", "beta"] = "beta"  # which edge the curl bends
    exposure_s: float = 0.0  # the camera's exposure: frames average the sheet over it (motion blur)
    drag_factor: float = 1.0  # scales the preset's linear air drag (drag_kg_s)

    def __post_init__(self) -> None:
        if self.scenario not in SCENARIOS:
            raise InvalidParameter("scenario", self.scenario, "'two-handed' or 'one-handed'")
        if self.trigger not in TRIGGER_MODES:
            raise InvalidParameter("trigger", self.trigger, TRIGGER_MODES_ALLOWED)
        if self.paper not in PRESETS:
            raise InvalidParameter("paper", self.paper, "one of " + ", ".join(PRESETS))
        if not 50.0 <= self.fps <= 1000.0:
            raise InvalidParameter("fps", self.fps, "a frame rate from 50 to 1000 frames/s")
        if self.occlusion is not None and not (self.occlusion[0] >= 0 and self.occlusion[1] > 0):
            raise InvalidParameter("occlusion", self.occlusion, "(start ≥ 0 s, duration > 0 s)")
        if self.orientation not in (None, "short", "long"):
            raise InvalidParameter("orientation", self.orientation, "'short' or 'long'")
        if not (isinstance(self.servo_latency_s, (int, float)) and 0.0 <= self.servo_latency_s <= MAX_LATENCY_S):
            raise InvalidParameter("servo_latency_s", self.servo_latency_s, f"a latency from 0 to {MAX_LATENCY_S:g} s")
        if not (isinstance(self.swing_time_factor, (int, float)) and 0.5 <= self.swing_time_factor <= 2.0):
            raise InvalidParameter("swing_time_factor", self.swing_time_factor, "a factor from 0.5 to 2")
        if not (isinstance(self.curl_per_m, (int, float)) and abs(self.curl_per_m) <= MAX_CURL_1_M):
            raise InvalidParameter("curl_per_m", self.curl_per_m,
                                   f"a curvature from -{MAX_CURL_1_M:g} to {MAX_CURL_1_M:g} 1/m")
        if self.curl_axis not in ("alpha", "beta"):
            raise InvalidParameter("curl_axis", self.curl_axis, "'alpha' or 'beta'")
        if not (isinstance(self.exposure_s, (int, float)) and 0.0 <= self.exposure_s <= 1.0 / self.fps + 1e-12):
            raise InvalidParameter("exposure_s", self.exposure_s,
                                   f"an exposure from 0 s to one frame ({1.0 / self.fps:g} s)")
        lo, hi = DRAG_FACTOR_RANGE
        if not (isinstance(self.drag_factor, (int, float)) and lo <= self.drag_factor <= hi):
            raise InvalidParameter("drag_factor", self.drag_factor, f"a factor from {lo:g} to {hi:g}")

    @property
    def grip_orientation(self) -> str:
        """Which edge lies along x (α): the two hands hold A4's long sides, bending its short
        edge (the seed paper's experiment); one hand holds the long edge."""
        if self.orientation is not None:
            return self.orientation
        return "short" if self.scenario == "two-handed" else "long"

    def timed(self, program: Program) -> Program:
        """program with swing_time_factor applied: the ramp of every phase that ends on a
        straight edge (the swing down; two hands, the moves until t1 and t2) takes that many
        times as long, as a real hand's fast move repeats only within a few percent."""
        if self.swing_time_factor == 1.0:
            return program
        phases = tuple(replace(p, ramp_s=p.ramp_s * self.swing_time_factor) if p.exit.kind == "straight" else p
                       for p in program.phases)
        return replace(program, phases=phases)

    def spec(self) -> PaperSpec:
        spec = paper_preset(self.paper)
        if spec.bending_model != "physical":
            spec = spec.with_(bending_model="physical", iterations=1, substeps=0)
        if self.grip_orientation == "long":
            spec = spec.rotated()
        return spec.with_(bending_rigidity_nm=spec.bending_rigidity_nm * self.stiffness_factor,
                          drag_kg_s=spec.drag_kg_s * self.drag_factor)


def scaled_camera(preset: str, spec: PaperSpec) -> Camera:
    """The preset camera moved out in proportion to the sheet, so it frames it the same way."""
    cam = camera_preset(preset)
    k = max(spec.size_x_m, spec.size_y_m) / REFERENCE_SHEET_M
    eye = cam.eye * k
    target = eye + cam.pose.optical_axis
    return replace(cam, pose=CameraPose.look_at(eye, target))


def trial_grip(scenario: str, model: SheetModel) -> TwoHandPads | OneHandFingers:
    """The particles a trial's hand holds: two hands the middle half of each β edge
    (narrower pads let A4's long flaps fold), one hand three fingers on the α edge."""
    if scenario == "two-handed":
        return TwoHandPads.on(model, 2, max(3, model.ny // 2))
    return OneHandFingers.on(model)


def hanging_reference(model: SheetModel, grip: OneHandFingers) -> np.ndarray:
    """(N, 3) the sheet settled in the one-handed grip: the pose the camera is calibrated on."""
    state = SheetState.rest(model)
    held = grip.targets(0.0, 0.0)
    control = GripControl(grip.ids, Keyframes(np.zeros(1), held[None]))
    for _ in range(int(HANGING_SETTLE_S / model.spec.dt_s)):
        step(model, state, state, control)
    return state.particle_q.copy()


@lru_cache(maxsize=64)
def calibration_for(scenario: str, paper: str, orientation: str | None = None,
                    stiffness_factor: float = 1.0) -> Calibration:
    """The calibration a trial of this scenario and sheet uses: its camera preset moved out
    for the paper, its marker layout and, one-handed, the sheet hanging in the grip as the
    reference pose (half a second of simulation: kept, as a rig is calibrated once)."""
    config = TrialConfig(scenario=scenario, paper=paper, orientation=orientation,  # type: ignore[arg-type]
                         stiffness_factor=stiffness_factor)
    spec = config.spec()
    model = build_model(spec)
    camera = scaled_camera(scenario, spec)
    grip = trial_grip(scenario, model)
    reference = hanging_reference(model, grip) if scenario == "one-handed" else None
    return calibrate(model, camera, MARKER_PRESETS[scenario], reference)


@dataclass(frozen=True, eq=False)
class TrialSetup:
    """The frozen description of one trial (see the module docstring).

    joint_names: (J,) the hand's joints, in the order of every frame's joint arrays;
    finger_names: (F,) the rig's fingers, in the order of every frame's finger links.
    """

    config: TrialConfig
    spec: PaperSpec
    model: SheetModel
    program: Program
    rig: Rig
    grip: TwoHandPads | OneHandFingers
    camera: Camera
    layouts: tuple[MarkerLayout, ...]
    render_options: RenderOptions
    calibration: Calibration
    joint_names: tuple[str, ...]

    @property
    def finger_names(self) -> tuple[str, ...]:
        return self.rig.finger_names

    @property
    def held_ids(self) -> np.ndarray:
        """(P,) int32 the particles the hand holds at the start."""
        return self.grip.ids

    @property
    def frame_shape(self) -> tuple[int, int]:
        """(H, W) pixels of the camera's frames."""
        return self.camera.frame_shape


def describe(config: TrialConfig, program: Program | None = None, joint_names: tuple[str, ...] = ()) -> TrialSetup:
    """The setup of a trial of config; program: the phases to run (default: the operation's);
    joint_names: the hand drive's joints (the trial fills them in once its drive exists)."""
    spec = config.spec()
    model = build_model(spec)
    scenario = config.scenario
    grip = trial_grip(scenario, model)
    camera = scaled_camera(scenario, spec)
    layouts = MARKER_PRESETS[scenario]
    return TrialSetup(
        config=config,
        spec=spec,
        model=model,
        program=config.timed(program if program is not None else operation(scenario, spec)),
        rig=rig_preset(scenario, spec),
        grip=grip,
        camera=camera,
        layouts=layouts,
        render_options=RenderOptions(noise_sigma=config.noise_sigma),
        calibration=calibration_for(scenario, config.paper, config.orientation, config.stiffness_factor),
        joint_names=joint_names,
    )
