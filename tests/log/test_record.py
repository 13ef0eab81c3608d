"""A recorded trial: what a presenter replaying it, or Foxglove opening it, would find."""

from __future__ import annotations

import base64
import json

import cv2
import jsonschema
import numpy as np
import pytest

from paperviz.log.reader import LogReader
from paperviz.log.schema import TOPICS
from paperviz.log.writer import LogWriter, partial_path
from paperviz.errors import InvalidParameter
from paperviz.sim.config import TrialConfig
from paperviz.recording import record_trial
from paperviz.sim.trial import Trial
from tests.sequences import swing_locked_a

@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "one-handed.mcap"
    trial = Trial(TrialConfig("one-handed", "vision", "A4"))
    result = record_trial(trial, path)
    return path, trial, result


def all_messages(path):
    return list(LogReader(path).messages())


def test_the_recording_is_one_finished_indexed_mcap_with_every_topic(recorded):
    path, trial, result = recorded
    assert path.exists() and not partial_path(path).exists()
    s = LogReader(path).summary()
    assert s.indexed and not s.recovered
    assert {t.name for t in s.topics} == set(TOPICS)
    for t in s.topics:
        assert t.schema == TOPICS[t.name].schema_name and t.messages > 0
    assert s.topic("/trial/outcome").messages == 1
    assert s.topic("/vision/curvature").messages == result.frames  # one per vision frame
    assert s.duration_s == pytest.approx(result.sim_s, abs=0.01)
    assert s.messages == sum(t.messages for t in s.topics) == len(all_messages(path))


def test_timestamps_are_integer_nanoseconds_from_trial_start(recorded):
    path, _, result = recorded
    times = [m.time_ns for m in all_messages(path)]
    assert all(isinstance(t, int) for t in times)
    assert min(times) == 2_000_000  # the first camera frame, 2 ms in at 500 fps
    assert max(times) == round(result.sim_s * 1e9)
    phase = [m.time_ns for m in LogReader(path).messages("/trial/phase")]
    assert np.all(np.diff(phase) == 2_000_000)


def test_the_metadata_holds_the_trials_parameters_and_that_it_is_simulated(recorded):
    path, trial, _ = recorded
    meta = LogReader(path).summary().metadata
    assert meta["source"] == "simulator" and meta["seed"] == "0"
    assert meta["scenario"] == "one-handed" and meta["trigger"] == "vision" and meta["paper"] == "A4"
    assert json.loads(meta["config"])["fps"] == 500.0
    assert meta["software_version"] and meta["format_version"] == "1"
    # camera frames are stored smaller and less often than the vision ran: said in the metadata
    assert json.loads(meta["image_size_px"]) == [400, 300] and meta["image_fps"] == "50.0"
    assert json.loads(meta["vision_size_px"]) == [800, 600]


def test_the_outcome_message_is_the_trials_result(recorded):
    path, _, result = recorded
    (outcome,) = [m.data for m in LogReader(path).messages("/trial/outcome")]
    assert outcome["success"] is result.success is True
    assert outcome["shape_sequence"] == result.shape_sequence and swing_locked_a(outcome["shape_sequence"])
    assert outcome["trigger_times"] == pytest.approx({k: round(v, 4) for k, v in result.trigger_times.items()})
    (trigger,) = [m.data for m in LogReader(path).messages("/trial/trigger")]
    assert trigger["phase"] == "swing-down" and trigger["edge"] == "beta" and trigger["reason"] == "trigger"
    events = [m.data["message"] for m in LogReader(path).messages("/events")]
    assert any("swing-down ended" in e for e in events) and events[-1] == "success"


def test_the_sheet_state_decodes_to_the_simulated_positions(recorded):
    path, trial, _ = recorded
    last = list(LogReader(path).messages("/sheet/state"))[-1].data
    q = np.frombuffer(base64.b64decode(last["positions"]), dtype="<f4").reshape(-1, 3)
    model = trial.setup.model
    assert last["grid"] == [model.nx, model.ny] and len(q) == model.particle_count
    np.testing.assert_allclose(q, trial.state.particle_q, atol=2e-3)  # the last stored state, ≤ 10 ms before the end


def test_camera_images_decode_and_show_the_dark_dots_where_the_annotations_put_them(recorded):
    path, _, _ = recorded
    reader = LogReader(path)
    image = next(iter(reader.messages("/camera/image", start_s=1.0)))
    notes = reader.at(image.time_s, ["/camera/annotations"])["/camera/annotations"]
    assert notes.time_ns == image.time_ns
    pixels = cv2.imdecode(np.frombuffer(base64.b64decode(image.data["data"]), np.uint8), cv2.IMREAD_GRAYSCALE)
    assert pixels.shape == (300, 400) and image.data["format"] == "jpeg"
    found = [c for c in notes.data["circles"] if c["outline_color"]["g"] > 0.5]
    assert len(found) >= 4
    for c in found:
        u, v = int(round(c["position"]["x"])), int(round(c["position"]["y"]))
        sheet = np.percentile(pixels[v - 8:v + 9, u - 8:u + 9], 90)  # the bright paper around the dot
        assert pixels[v - 1:v + 2, u - 1:u + 2].mean() < sheet - 40  # a dark dot under each circle


def test_curvature_messages_carry_the_vision_bend_and_the_ground_truth(recorded):
    path, _, result = recorded
    # The swing down straightens β (the trigger) and bends it the other way.
    t = result.trigger_times["swing-down"]
    reader = LogReader(path)
    seen = []
    for dt in (-0.01, 0.01):
        msg = reader.at(t + dt, ["/vision/curvature"])["/vision/curvature"].data
        beta = next(e for e in msg["edges"] if e["edge"] == "beta")
        assert all(beta["markers_found"]) and set(msg["true_bend"]) == {"alpha", "beta"}
        seen.append((beta["sign"], beta["bend_3d"]))
    assert seen[0][0] == 1 and seen[0][1] > 0.2
    assert seen[1][0] == -1 and seen[1][1] < -0.2


def test_every_message_on_a_well_known_topic_validates_against_foxglove_schemas(recorded, shared_data):
    path, _, _ = recorded
    folder = shared_data / "foxglove-schemas"
    validators = {}
    own = {}
    counts = {}
    for m in all_messages(path):
        topic = TOPICS[m.topic]
        if topic.well_known:
            name = topic.schema_name.split(".", 1)[1]
            if name not in validators:
                validators[name] = jsonschema.Draft202012Validator(json.loads((folder / f"{name}.json").read_text()))
            validators[name].validate(m.data)
            counts[name] = counts.get(name, 0) + 1
        if m.topic not in own:  # and every message against the schema in the file (checked once, as validate() does)
            cls = jsonschema.validators.validator_for(topic.schema)
            cls.check_schema(topic.schema)
            own[m.topic] = cls(topic.schema)
        own[m.topic].validate(m.data)
    assert set(counts) == {"CompressedImage", "ImageAnnotations", "FrameTransforms", "JointStates", "Log"}


def test_joint_states_name_every_joint_of_the_rig_and_move(recorded):
    path, trial, _ = recorded
    states = [m.data for m in LogReader(path).messages("/hand/joints")]
    names = [j["name"] for j in states[0]["joints"]]
    assert names == list(trial.setup.joint_names) and "arm" in names and "middle/0" in names
    arm = np.array([next(j["position"] for j in s["joints"] if j["name"] == "arm") for s in states])
    assert arm.max() == pytest.approx(0.4, abs=0.05) and arm.min() < -0.3  # swing up, then down


def test_a_trial_that_raises_leaves_the_partial_file_for_the_reader(tmp_path, monkeypatch):
    path = tmp_path / "broken.mcap"
    trial = Trial(TrialConfig("one-handed", "open-loop", "A4"))
    frames = trial.frames

    def failing(*a, **k):
        for i, f in enumerate(frames(*a, **k)):
            if i == 400:
                raise KeyboardInterrupt  # the user pressed Ctrl-C mid-trial
            yield f

    monkeypatch.setattr(trial, "frames", failing)
    with pytest.raises(KeyboardInterrupt):
        record_trial(trial, path)
    assert not path.exists() and partial_path(path).exists()
    s = LogReader(partial_path(path)).summary()
    assert s.recovered and not s.indexed and "recovered" in s.note
    assert 0 < s.topic("/trial/phase").messages <= 400


def test_the_writer_refuses_unknown_topics_bad_times_and_names(tmp_path):
    with LogWriter(tmp_path / "a.mcap", {"seed": 1}) as w:
        with pytest.raises(InvalidParameter, match="topic"):
            w.write("/not/a/topic", 0, {})
        with pytest.raises(InvalidParameter, match="time_ns"):
            w.write("/events", -5, {})
    with pytest.raises(InvalidParameter, match=".mcap"):
        LogWriter(tmp_path / "a.txt", {})
    with pytest.raises(InvalidParameter, match="source"):
        LogWriter(tmp_path / "b.mcap", {}, source="dream")


def test_recording_does_not_change_the_trial_even_with_camera_noise(tmp_path):
    config = TrialConfig("one-handed", "vision", "A4", noise_sigma=4.0)
    plain = Trial(config).run().to_dict()
    recorded = record_trial(Trial(config), tmp_path / "noisy.mcap").to_dict()
    for r in (plain, recorded):
        r.pop("timings")
    assert recorded == plain


def test_an_open_loop_recording_still_stores_camera_images(tmp_path):
    path = tmp_path / "open.mcap"
    record_trial(Trial(TrialConfig("two-handed", "open-loop", "A4")), path)
    s = LogReader(path).summary()
    assert s.topic("/camera/image").messages >= 50 * s.duration_s - 2
    assert s.topic("/camera/annotations") is None  # no vision ran: nothing to annotate
    curv = next(iter(LogReader(path).messages("/vision/curvature", start_s=1.0))).data
    assert curv["edges"] == [] and "alpha" in curv["true_bend"]


def test_the_outcome_is_also_a_metadata_record_the_summary_finds_without_a_chunk(recorded, monkeypatch):
    import paperviz.log.records as records_module

    path, _, result = recorded
    (message,) = [m.data for m in LogReader(path).messages("/trial/outcome")]

    def never(*args, **kwargs):
        raise AssertionError("a chunk was decompressed")

    monkeypatch.setattr(records_module, "decompress_chunk", never)
    meta = LogReader(path).summary().metadata
    record = {k.removeprefix("paperviz.outcome."): json.loads(v) for k, v in meta.items()
              if k.startswith("paperviz.outcome.")}
    assert record == message  # field for field, each value its JSON
    assert record["success"] is result.success and record["shape_sequence"] == result.shape_sequence


def test_the_writer_adds_metadata_records_once_per_name(tmp_path):
    from mcap.reader import make_reader

    path = tmp_path / "meta.mcap"
    with LogWriter(path, {"seed": 1}) as w:
        w.add_metadata("paperviz.outcome", {"success": "true", "frames": 3})
        for name in ("paperviz.outcome", "paperviz.trial", "", None):
            with pytest.raises(InvalidParameter, match="name"):
                w.add_metadata(name, {})
    with pytest.raises(Exception, match="closed"):
        w.add_metadata("later", {})
    with open(path, "rb") as f:
        reader = make_reader(f)
        indexed = [m.name for m in reader.get_summary().metadata_indexes]
        records = {m.name: m.metadata for m in reader.iter_metadata()}
    assert indexed == ["paperviz.trial", "paperviz.outcome"]
    assert records["paperviz.outcome"] == {"success": "true", "frames": "3"}  # strings kept, the rest JSON


def test_the_spline_is_an_open_line_strip_as_foxglove_draws_it(recorded):
    path, _, _ = recorded
    notes = next(iter(LogReader(path).messages("/camera/annotations", start_s=1.0))).data
    assert notes["points"] and all(p["type"] == 3 for p in notes["points"])  # LINE_STRIP, not 2 (LINE_LOOP: closed)
