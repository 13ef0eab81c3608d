"""What an import is told (ImportOptions, VisionSetup) and what it reports (ImportReport).

What the import needs of a trial's set-up is passed in: a calibration, or ``calibrate``,
the function giving the calibration a trial of a scenario and paper uses (the caller's
``paperviz.sim.setup.calibration_for``; this package does not import the simulator).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from paperviz.errors import InvalidParameter
from paperviz.log.errors import BagImportError, LogError
from paperviz.log.ros2.bag import BagTopic
from paperviz.paper.spec import PRESETS
from paperviz.vision.pipeline import Calibration

JOINTS_OUT = "/hand/joints"
IMAGE_OUT = "/camera/image"
CURVATURE_OUT = "/vision/curvature"

CLOCKS = ("log", "stamp")  # a message's time in the log: its bag log time, or its header stamp

Progress = Callable[[int, int], None]  # (messages done, messages to do)
Calibrate = Callable[[str, str], Calibration]  # (scenario, paper) → the calibration a trial of them uses


@dataclass(frozen=True)
class VisionSetup:
    """Calibrate the vision pipeline for imported frames exactly as a trial would: the
    scenario's camera preset moved out for the paper, its marker layout, and (one-handed)
    the hanging sheet as the reference pose. scenario: "two-handed" or "one-handed";
    paper: a paper preset (A4, A5, B5, Letter, paper-sim). The calibration itself comes
    from ImportOptions.calibrate (the caller's paperviz.sim.setup.calibration_for)."""

    scenario: str = "two-handed"
    paper: str = "A4"

    def __post_init__(self) -> None:
        if self.scenario not in ("two-handed", "one-handed"):
            raise InvalidParameter("scenario", self.scenario, "'two-handed' or 'one-handed'")
        if self.paper not in PRESETS:
            raise InvalidParameter("paper", self.paper, "one of " + ", ".join(PRESETS))


@dataclass(frozen=True)
class ImportOptions:
    """How a bag becomes a paperviz log.

    joints_topic / image_topic: the bag topics to import as /hand/joints and /camera/image;
        None finds the one topic of the right type (JointState; CompressedImage or Image).
    vision: calibrate as a trial would and add /vision/curvature from the frames; or give
        calibration directly. Without either, no curvature is added (the report says why).
    calibrate: with vision, the function giving the calibration a trial of its scenario and
        paper uses (paperviz.sim.setup.calibration_for); called only when the bag has frames.
    skip_undecodable: import the mapped topics even when other topics cannot be decoded
        (by default any undecodable topic with messages stops the import).
    clock: "log" places each message at its bag log time (when the recorder received it);
        "stamp" at its header stamp (when the sensor took it; the log time when the stamp
        is zero), so a frame lands where it was exposed, not where it arrived.
    start_ns: the instant on that clock (ns, ROS time) that becomes t = 0 in the log; None:
        the bag's first message (its log time; with "stamp", the earliest first stamp of
        the imported topics). A message before it is an error.
    joint_names: (bag name, log name) pairs renaming joints (a driver's names → paperviz's);
        joints not named keep their bag name.
    """

    joints_topic: str | None = None
    image_topic: str | None = None
    vision: VisionSetup | None = None
    calibration: Calibration | None = None
    skip_undecodable: bool = False
    clock: str = "log"
    start_ns: int | None = None
    joint_names: tuple[tuple[str, str], ...] = ()
    calibrate: Calibrate | None = None

    def __post_init__(self) -> None:
        if self.vision is not None and self.calibration is not None:
            raise InvalidParameter("vision", self.vision, "None when a calibration is given")
        if self.vision is not None and not callable(self.calibrate):
            raise InvalidParameter("calibrate", self.calibrate, "with vision, a function (scenario, paper) → "
                                   "Calibration, such as paperviz.sim.setup.calibration_for")
        for name in ("joints_topic", "image_topic"):
            value = getattr(self, name)
            if value is not None and (not isinstance(value, str) or not value):
                raise InvalidParameter(name, value, "a topic name of the bag, or None to find it by type")
        if self.clock not in CLOCKS:
            raise InvalidParameter("clock", self.clock, "'log' (bag log times) or 'stamp' (header stamps)")
        if self.start_ns is not None and (isinstance(self.start_ns, bool) or not isinstance(self.start_ns, int)
                                          or self.start_ns < 0):
            raise InvalidParameter("start_ns", self.start_ns, "integer ns ≥ 0 on the chosen clock, or None")
        if not all(isinstance(p, tuple) and len(p) == 2 and all(isinstance(n, str) for n in p)
                   for p in self.joint_names):
            raise InvalidParameter("joint_names", self.joint_names, "(bag name, log name) pairs of strings")


@dataclass(frozen=True)
class ImportReport:
    """What import_bag (or convert_for_replay) did.

    topics: every topic of the bag; mapping: paperviz topic → bag topic imported;
    counts: messages written per paperviz topic; skipped: bag topics not imported;
    duration_ns: from the first to the last message of the bag (log times);
    curvature: "added", "no-frames" (nothing to run vision on) or "no-calibration";
    clock, start_ns: the log's time base ("log" or "stamp") and the bag instant (ns) that
    is its t = 0; acquired_frames: frames (0-based among the images) where the dots were
    found by searching the whole frame (the sheet away from its calibrated pose, or dots
    the tracker had lost); vision: the calibration used, if any; synthetic: the bag
    says it was made from a simulation; notes: what a person should know, one sentence each.
    """

    bag: Path
    out: Path
    topics: tuple[BagTopic, ...]
    mapping: dict[str, str]
    counts: dict[str, int]
    skipped: tuple[str, ...]
    duration_ns: int
    curvature: str
    frames_tracked: int = 0  # frames in which every marker was found
    clock: str = "log"
    start_ns: int = 0
    acquired_frames: tuple[int, ...] = ()
    vision: VisionSetup | None = None
    synthetic: bool = False
    notes: tuple[str, ...] = ()

    @property
    def curvature_note(self) -> str:
        return {
            "added": f"added by the vision pipeline ({self.frames_tracked} of {self.counts.get(IMAGE_OUT, 0)} frames "
                     "with every marker found)",
            "no-frames": "not added: the bag has no camera frames",
            "no-calibration": "not added: the frames need a calibration (a scenario and a paper, as a trial calibrates)",
        }[self.curvature]

    def to_dict(self) -> dict:
        return {"bag": str(self.bag), "out": str(self.out), "topics": [t.to_dict() for t in self.topics],
                "mapping": self.mapping, "counts": self.counts, "skipped": list(self.skipped),
                "duration_ns": self.duration_ns, "curvature": self.curvature, "frames_tracked": self.frames_tracked,
                "clock": self.clock, "start_ns": self.start_ns, "acquired_frames": list(self.acquired_frames),
                "vision": None if self.vision is None else {"scenario": self.vision.scenario,
                                                            "paper": self.vision.paper},
                "synthetic": self.synthetic, "notes": list(self.notes)}


class NothingToImport(BagImportError):
    """A bag without a joint-state or camera topic: what it holds, and how a bag that has
    them converts by hand."""

    def __init__(self, path: str | Path, cause: str, hint: str) -> None:
        self.topic = ""
        self.cause = cause
        LogError.__init__(self, path, cause, hint)
