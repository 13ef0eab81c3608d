"""A trial recorded as it runs: the one place where the simulator (paperviz.sim) meets the
log (paperviz.log.recorder), which know nothing of each other.

    result = record_trial(make_trial(config), "trial.mcap")

The log is written to `<path>.partial` while the trial runs and moved to path once it has
finished; a trial that stops on an exception leaves the .partial file with what was recorded.
"""

from __future__ import annotations

from pathlib import Path

from paperviz.log.recorder import RecordOptions, TrialRecorder
from paperviz.sim.result import TrialResult
from paperviz.sim.trial import Trial


def record_trial(trial: Trial, path: str | Path | None, options: RecordOptions | None = None) -> TrialResult:
    """Run trial to its end, writing its log (MCAP) to path as it runs with options (default
    RecordOptions()); path None: run it without a log."""
    if path is None:
        return trial.run()
    recorder = TrialRecorder(trial.setup, path, options or RecordOptions())
    try:
        for frame in trial.frames():
            recorder.frame(frame)
    except BaseException:
        recorder.abandon()  # the .partial file keeps what was recorded
        raise
    recorder.finish(trial.result)
    return trial.result
