"""A crease event carries its fold in the log: the replay draws the crease at that fold, and
a log written before the field was there (its fold only in the message) draws the same one."""

from __future__ import annotations

import json
from dataclasses import replace

import jsonschema
import pytest

from paperviz.sim.what_if import what_if
from paperviz.log.reader import LogReader
from paperviz.log.recorder import RecordOptions
from paperviz.log.schema import TOPICS
from paperviz.recording import record_trial
from paperviz.replay.display import RecordingScene
from paperviz.replay.recording import Recording
from paperviz.sim.trial import Trial


@pytest.fixture(scope="module")
def creased(tmp_path_factory):
    preset = what_if("skip-flat")
    config = preset.trial_config()
    trial = Trial(config, preset.program(config.spec()))
    path = tmp_path_factory.mktemp("crease") / "creased.mcap"
    result = record_trial(trial, path, RecordOptions(image_fps=10.0))
    return result, Recording(path)


def test_the_crease_events_fold_is_read_from_the_log(creased):
    result, rec = creased
    assert result.failure == "crease"
    marks = [m for m in rec.marks if m.kind == "crease"]
    assert [m.fold for m in marks] == [c.fold for c in result.creases]
    last = RecordingScene(rec).at(rec.end_s)
    assert last.creases.shape == (len(result.creases), 2, 3)


def test_a_crease_without_its_fold_an_older_log_is_drawn_at_the_same_fold(creased):
    _, rec = creased
    scene = RecordingScene(rec)
    for m in (m for m in rec.marks if m.kind == "crease"):
        assert scene._fold(replace(m, fold=None)) == m.fold


def test_a_crease_event_with_its_fold_is_still_a_foxglove_log(creased, shared_data):
    _, rec = creased
    foxglove = json.loads((shared_data / "foxglove-schemas" / "Log.json").read_text())
    creases = [m.data for m in LogReader(rec.path).messages("/events") if m.data["name"] == "crease"]
    assert creases and all(isinstance(d["fold"], int) for d in creases)
    for d in creases:
        jsonschema.Draft202012Validator(foxglove).validate(d)
        jsonschema.validate(d, TOPICS["/events"].schema)
