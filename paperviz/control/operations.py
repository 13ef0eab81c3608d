"""The seed paper's two operations as phase programs over pad poses.

Two-handed (D→C→B→C→A, switching at the seed's t1 and t2): the hands hold the middle of
the β edges; `inward_m` (how far each hand has moved toward the centre), `tilt_rad` (wrist
tilt, positive lifts the sheet where it leaves the pad) and `lift_m`. Moves scale with the sheet's width (the figures below are for
the 18 cm sheet of the seed paper's simulation and were found with the scripted `staged`
scenario).

One-handed (D→C→E→A, switching at the seed's t): three fingers on an α edge, the arm
pitching about an axis 0.25 m behind the grip (`pitch_rad`, positive up) and the middle
finger pushing (`push_m`); the swing-down lasts until t, so its width adapts to the sheet.

Each program's straight-edge exits carry the fixed time open-loop mode uses instead
(`fallback_s`), tuned once on the nominal trial.
"""

from __future__ import annotations

from paperviz.control.program import Exit, Phase, Program
from paperviz.errors import InvalidParameter
from paperviz.paper.spec import PaperSpec

REFERENCE_WIDTH_M = 0.18  # the sheet the moves were tuned on
SWING_TOP_RAD = 0.4  # the top of the swing-up
SWING_END_RAD = -1.0  # where the swing-down would end if no trigger came (the arm's range is ±1.2)
SWING_DOWN_S = 0.22  # ... at a constant 6.4 rad/s: the free end at ≈ 3 m/s
PUSH_PER_WIDTH = 0.13  # push per metre of gripped edge (3.9 cm on A4's long edge: 2 cm stroke each way)


def two_handed(spec: PaperSpec) -> Program:
    """The seed's procedure: initial grasp; align convex up and press until the long edge β
    goes straight (t1); hold; align convex down and push (B); pull until α is straight (t2,
    C); align convex up and push (A); hold."""
    k = spec.size_x_m / REFERENCE_WIDTH_M
    return Program(
        "two-handed",
        (
            Phase("grasp", {}, Exit.after(0.5), setup=True),
            # The wrists tilt the pads up and press in: α takes a curvature, so the sagging β
            # straightens (a developable sheet cannot curve both ways): t1.
            Phase("press-up", {"tilt_rad": 0.4, "inward_m": 0.01 * k},
                  Exit.on_straight("beta", timeout_s=0.5, fallback_s=0.068, trigger="t1"), ramp_s=0.5),
            Phase("hold-up", {}, Exit.after(0.1)),
            Phase("align-down", {"tilt_rad": -0.4, "inward_m": 0.02 * k}, Exit.after(0.5), ramp_s=0.5),
            Phase("push", {"inward_m": 0.03 * k}, Exit.after(0.3), ramp_s=0.3),
            # Pull slowly enough that the switch has a window of a few ms; the PD-driven hand
            # answers late, so the trigger fires ahead of the straight edge (trial.TRIGGER_LEAD_S).
            Phase("pull", {"inward_m": 0.0, "tilt_rad": -0.2},
                  Exit.on_straight("alpha", timeout_s=0.6, fallback_s=0.246, trigger="t2"), ramp_s=0.25),
            Phase("align-up", {"tilt_rad": 0.4, "inward_m": 0.01 * k}, Exit.after(0.05), ramp_s=0.05),
            Phase("push-up", {"inward_m": 0.03 * k}, Exit.after(0.3), ramp_s=0.3),
            Phase("hold", {}, Exit.after(0.6)),
        ),
        initial={"inward_m": 0.0, "tilt_rad": 0.0, "lift_m": 0.0},
    )


def one_handed(spec: PaperSpec) -> Program:
    """Initial grasp, swing up, stop, swing down fast until β is straight (t: the arm stops
    where the camera said so, so the swing's width adapts to the sheet), middle-finger push,
    return."""
    return Program(
        "one-handed",
        (
            Phase("grasp", {}, Exit.after(0.5), setup=True),
            Phase("swing-up", {"pitch_rad": SWING_TOP_RAD}, Exit.after(0.4), ramp_s=0.4),
            Phase("stop", {}, Exit.after(0.3)),
            # At a constant speed toward SWING_END_RAD; the trigger stops the arm on the way.
            Phase("swing-down", {"pitch_rad": SWING_END_RAD},
                  Exit.on_straight("beta", timeout_s=SWING_DOWN_S, fallback_s=0.155, trigger="t"),
                  ramp_s=SWING_DOWN_S),
            Phase("push", {"push_m": PUSH_PER_WIDTH * spec.size_x_m}, Exit.after(0.1), ramp_s=0.1),
            Phase("return", {"pitch_rad": 0.0}, Exit.after(0.5), ramp_s=0.5),
            Phase("hold", {}, Exit.after(0.6)),
        ),
        initial={"pitch_rad": 0.0, "push_m": 0.0},
    )


OPERATIONS = {"two-handed": two_handed, "one-handed": one_handed}
SCENARIOS: tuple[str, ...] = tuple(OPERATIONS)


def operation(name: str, spec: PaperSpec) -> Program:
    if name not in OPERATIONS:
        raise InvalidParameter("scenario", name, "one of " + ", ".join(OPERATIONS))
    return OPERATIONS[name](spec)
