"""A fit's target read from a recording: a paperviz log, a robot's raw ROS 2 bag (converted
first, as the replay page converts it) or an open Recording, as the plain data
paperviz.studies.fit fits (its traces, its switches and the set-up its candidates share)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from paperviz.errors import InvalidParameter
from paperviz.log.reader import LogReader
from paperviz.log.ros2.upload import convert_for_replay
from paperviz.paper.spec import PRESETS
from paperviz.replay.recording import Recording
from paperviz.sim.config import TrialConfig, config_from_dict
from paperviz.sim.setup import calibration_for
from paperviz.studies.fit.target import FitError, Target, recorded_switches


def target_of(recording: str | Path | Recording) -> Target:
    """The fit's target from a recording: a paperviz log, a robot's raw ROS 2 bag (converted
    first, as the replay page converts it), or an open Recording. LogError for a file that
    cannot be read; FitError for one that cannot be fitted."""
    if isinstance(recording, Recording):
        return _target(recording, recording.path)
    path = Path(recording)
    if LogReader(path, cache_bytes=0).summary().profile != "ros2":
        return _target(Recording(path), path)
    with tempfile.TemporaryDirectory(prefix="paperviz-fit-") as folder:
        converted = Path(folder) / (path.stem + ".mcap")
        convert_for_replay(path, converted, calibrate=calibration_for)
        return _target(Recording(converted), path)


def _target(rec: Recording, path: Path) -> Target:
    what = str(path)
    if rec.config:
        try:
            base = config_from_dict(rec.config, ignore_unknown=True)
        except (InvalidParameter, TypeError) as err:
            raise FitError(what, f"its config cannot be simulated: {err}") from None
    else:  # a robot's recording: the set-up its metadata names, the rest the simulator's
        op, paper = rec.summary.operation, rec.summary.paper
        if op not in ("one-handed", "two-handed"):
            raise FitError(what, "it does not say which operation it recorded (one-handed or two-handed); convert "
                                 "its bag with `paperviz convert BAG OUT --scenario … --paper …`")
        if paper not in PRESETS:
            raise FitError(what, f"its paper {paper!r} is not a preset ({', '.join(PRESETS)})")
        base = TrialConfig(scenario=op, trigger="vision", paper=paper)
    tr = rec.traces
    seen = {e: tr.seen[e] for e in tr.watched}
    if seen:
        quantity, bends = "seen", seen
    else:
        bends = {e: tr.true[e] for e in ("alpha", "beta") if np.isfinite(tr.true[e]).any()}
        quantity = "true"
    if not bends:
        raise FitError(what, "it holds no curvature to fit (no /vision/curvature with a measured bend)")
    t = np.asarray(tr.time_s, dtype=np.float64)
    # A simulated recording's switches are its events; a robot's are found by its trigger.
    logged = ({m.phase: (m.time_s, m.reason) for m in rec.marks if m.kind == "switch" and m.phase}
              if rec.config is not None else None)
    switches = recorded_switches(base, t, bends, quantity, logged, what)
    return Target(Path(path), rec.label, rec.summary.source or "simulator", base, quantity, t,
                  {e: np.asarray(b, dtype=np.float64) for e, b in bends.items()}, switches,
                  float(t[-1]) if len(t) else float(rec.end_s))
