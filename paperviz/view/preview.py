"""A trial's set-up before it runs, for a page to draw as soon as it opens: its scene (the
sheet, the hand, the camera) and its first display frame (the sheet flat in its grips).

Building a trial takes about a second; a page's default trial is the same for every tab, so
the set-ups are kept, one per configuration, and built once however many tabs ask at once.
"""

from __future__ import annotations

import dataclasses
import threading
from collections import OrderedDict

from paperviz.sim.config import TrialConfig
from paperviz.sim.trial import Trial
from paperviz.view.display import DisplayFrame, DisplayFrames, SceneSetup

KEPT = 8  # set-ups kept (the trial panel's few operations × papers)

_kept: OrderedDict[TrialConfig, tuple[SceneSetup, DisplayFrame]] = OrderedDict()
_lock = threading.Lock()


def preview(config: TrialConfig) -> tuple[SceneSetup, DisplayFrame]:
    """The scene and the first frame of a trial of `config` (not run further). A predictive
    trial is shown as its vision twin: the set-up is the same, and its predictor (built from
    a whole nominal run) is not needed to draw it."""
    with _lock:
        if config not in _kept:
            shown = dataclasses.replace(config, trigger="vision") if config.trigger == "predictive" else config
            trial = Trial(shown)
            frames = DisplayFrames(trial.setup)
            frames.add(next(trial.frames()))
            _kept[config] = (SceneSetup.of(trial.setup), frames.emit(with_image=False))
            while len(_kept) > KEPT:
                _kept.popitem(last=False)
        _kept.move_to_end(config)
        return _kept[config]
