"""The robot hand: two-link fingers, joint PD servos, sponge pads and slip, rigs, drives, grips."""

from paperviz.hand.finger import (
    HIGH_SPEED_FINGER,
    FingerSpec,
    Pose,
    fingertip,
    fingertip_frame,
    fingertip_jacobian,
    high_speed_finger,
    pad_normal,
    solve_ik,
)
from paperviz.hand.pd import JointServo, JointSet, PDGains, Trajectory
from paperviz.hand.grasp import (
    SPONGE_PAD,
    PadSpec,
    SlipEvent,
    pad_footprint_xy,
    pad_particles,
    span_pulls,
)
from paperviz.hand.rig import RIG_PRESETS, ArmSpec, JigSpec, Rig, rig_preset

__all__ = [
    "HIGH_SPEED_FINGER",
    "FingerSpec",
    "Pose",
    "fingertip",
    "fingertip_frame",
    "fingertip_jacobian",
    "high_speed_finger",
    "pad_normal",
    "solve_ik",
    "JointServo",
    "JointSet",
    "PDGains",
    "Trajectory",
    "SPONGE_PAD",
    "PadSpec",
    "SlipEvent",
    "pad_footprint_xy",
    "pad_particles",
    "span_pulls",
    "RIG_PRESETS",
    "ArmSpec",
    "JigSpec",
    "Rig",
    "rig_preset",
]
