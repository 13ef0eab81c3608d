"""Vision speed on one core: the per-frame pipeline, its full-frame baseline, and rendering.

The scene: the seed paper's sheet in the one-handed swing, seen by the one-handed camera
preset (4 markers on β, 800×600). Frames are rendered once up front; the pipeline
(self-window tracking + spline + curvature + trigger) and the baseline (full-frame
connected components + the same spline and trigger) then run over them.

The predictive pipeline runs over the frames of a real trial instead: the one-handed A4
trial with a fingertip over a dot for 200 ms through the switching moment, from its start to
the end of the push, told of every phase switch as the trial tells it, with the sheet
model's template built up front (as a trial builds it once). `predictive_hz` is its rate
over those frames; `predictive_hidden_hz` over the frames in which it predicted a dot. The
baseline, on the same frames: the vision pipeline (`vision_trial_hz`, and `vision_lost_hz`
over the frames in which it had lost a dot).

    .venv/bin/python bench/vision.py          # a table
    .venv/bin/python bench/vision.py --json   # one JSON object, last line of stdout
"""

from __future__ import annotations

import os

os.environ["NUMBA_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from paperviz.control import scripted  # noqa: E402
from paperviz.paper.model import build_model  # noqa: E402
from paperviz.paper.runner import iter_steps, perturbed_rest  # noqa: E402
from paperviz.vision.camera import camera_preset  # noqa: E402
from paperviz.vision.curvature import fit_spline  # noqa: E402
from paperviz.vision.markers import MARKER_PRESETS  # noqa: E402
from paperviz.vision.pipeline import VisionPipeline, calibrate  # noqa: E402
from paperviz.vision.render import FrameRenderer  # noqa: E402
from paperviz.vision.tracking.baseline import ConnectedComponentsTracker  # noqa: E402
from paperviz.vision.trigger import StraightnessTrigger  # noqa: E402

REPEATS = 3
# The predictive scene: tests/vision/test_predictive.py's trial.
HIDDEN = (1.24, 0.20)
LAST_PHASE = "push"


def hidden_dot_frames() -> tuple:
    """The calibration, template, (time, frame) pairs and phase starts of the hidden-dot trial."""
    from paperviz.sim.template import marker_template
    from paperviz.sim.config import TrialConfig
    from paperviz.sim.run import make_trial

    config = TrialConfig("one-handed", "predictive", "A4", occlusion=HIDDEN, occluded_marker=1)
    trial = make_trial(config)
    names = [p.name for p in trial.program.phases]
    until = names.index(LAST_PHASE)
    frames = [(f.time_s, f.frame) for f in trial.frames() if f.frame is not None and f.phase in names[:until + 1]]
    starts = {}
    for sw in trial.result.switches:
        i = names.index(sw.phase)
        if i + 1 < len(names):
            starts[round(sw.time_s, 6)] = names[i + 1]
    return trial.setup.calibration, marker_template(config), frames, starts, names[0], trial.parts.vision.pipeline.trigger_settings


def scenario_states(preset: str = "one-handed", scenario: str = "swing-fast") -> tuple:
    """Model, camera, layouts and sheet positions every 2 ms through the scenario."""
    script = scripted.ONE_HAND_SCRIPTS[scenario]
    model = build_model(scripted.scenario_spec())
    control = scripted.one_hand_control(model, script)
    state = perturbed_rest(model, np.random.default_rng(0), scripted.PERTURBATION_M, scripted.BOW_M)
    qs = [st.particle_q.copy() for st in iter_steps(model, state, control, script.poses[-1].time_s) if st.step % 2 == 0]
    return model, camera_preset(preset), MARKER_PRESETS[preset], qs


def best_per_call(fn, items, repeats: int = REPEATS) -> float:
    """Best-of-repeats mean seconds per call of fn over items."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for it in items:
            fn(it)
        best = min(best, (time.perf_counter() - t0) / len(items))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    args = parser.parse_args()

    model, camera, layouts, qs = scenario_states()
    renderer = FrameRenderer(model, camera, layouts)
    renderer.render(qs[0])  # compile
    render_s = best_per_call(lambda q: renderer.render(q), qs)
    frames = [renderer.render(q).copy() for q in qs]
    times = [0.002 * i for i in range(len(frames))]

    calibration = calibrate(model, camera, layouts)

    def run_pipeline() -> float:
        pipe = VisionPipeline(calibration)
        t0 = time.perf_counter()
        for f, t in zip(frames, times):
            pipe.process(f, t)
        return (time.perf_counter() - t0) / len(frames)

    def run_baseline() -> float:
        edge = calibration.edges[0]
        tracker, trigger = ConnectedComponentsTracker(edge.initial_uv), StraightnessTrigger()
        t0 = time.perf_counter()
        for f, t in zip(frames, times):
            tr = tracker.update(f)
            bend = edge.sign * fit_spline(tr.uv).bend if tr.all_found else None
            trigger.update(t, bend)
        return (time.perf_counter() - t0) / len(frames)

    run_pipeline()
    pipeline_s = min(run_pipeline() for _ in range(REPEATS))
    baseline_s = min(run_baseline() for _ in range(REPEATS))

    from paperviz.vision.predictor import MarkerPredictor

    hidden_cal, template, hidden, starts, first, trigger_settings = hidden_dot_frames()

    def run_predictive() -> tuple[float, float, int]:
        predictor = MarkerPredictor(template)
        pipe = VisionPipeline(hidden_cal, trigger_settings=trigger_settings, predictor=predictor)
        predictor.begin_phase(first, 0.0)
        predicted, hidden_s, clock = 0, 0.0, time.perf_counter
        t0 = clock()
        for t, f in hidden:
            t1 = clock()
            guessed = pipe.process(f, t).predicted
            if guessed:
                predicted += 1
                hidden_s += clock() - t1
            nxt = starts.get(round(t, 6))
            if nxt is not None:
                predictor.begin_phase(nxt, t)
        return (clock() - t0) / len(hidden), hidden_s / max(predicted, 1), predicted

    def run_vision_trial() -> tuple[float, float]:
        pipe = VisionPipeline(hidden_cal, trigger_settings=trigger_settings)
        lost, lost_s, clock = 0, 0.0, time.perf_counter
        t0 = clock()
        for t, f in hidden:
            t1 = clock()
            if pipe.process(f, t).markers_lost:
                lost += 1
                lost_s += clock() - t1
        return (clock() - t0) / len(hidden), lost_s / max(lost, 1)

    run_predictive()
    predictive_s, hidden_frame_s, predicted = min(run_predictive() for _ in range(REPEATS))
    vision_trial_s, vision_lost_s = min(run_vision_trial() for _ in range(REPEATS))

    out = {
        "pipeline_us": round(pipeline_s * 1e6, 2),
        "pipeline_hz": round(1.0 / pipeline_s, 1),
        "baseline_us": round(baseline_s * 1e6, 2),
        "baseline_hz": round(1.0 / baseline_s, 1),
        "render_us": round(render_s * 1e6, 2),
        "render_hz": round(1.0 / render_s, 1),
        "predictive_us": round(predictive_s * 1e6, 2),
        "predictive_hz": round(1.0 / predictive_s, 1),
        "predictive_hidden_us": round(hidden_frame_s * 1e6, 2),
        "predictive_hidden_hz": round(1.0 / hidden_frame_s, 1),
        "predictive_frames": len(hidden),
        "vision_trial_us": round(vision_trial_s * 1e6, 2),
        "vision_trial_hz": round(1.0 / vision_trial_s, 1),
        "vision_lost_us": round(vision_lost_s * 1e6, 2),
        "vision_lost_hz": round(1.0 / vision_lost_s, 1),
        "predicted_frames": predicted,
        "frames": len(frames),
        "markers": sum(layout.count for layout in layouts),
        "frame_size": list(camera.frame_shape[::-1]),
        "targets": {"pipeline_hz": 10_000, "render_hz": 1_000, "predictive_hz": 5_000},
        "baseline": "full-frame threshold + connected components every frame, same spline and trigger",
    }
    if args.json:
        print(json.dumps(out))
        return
    print(f"vision on {out['frames']} frames of {out['frame_size'][0]}x{out['frame_size'][1]}, {out['markers']} markers, one core")
    print(f"  pipeline (self-window + spline + trigger): {out['pipeline_us']:8.1f} µs  {out['pipeline_hz']:9.0f} Hz  (target ≥ 10 kHz)")
    print(f"  baseline (full-frame connected comps.)   : {out['baseline_us']:8.1f} µs  {out['baseline_hz']:9.0f} Hz")
    print(f"  render one frame                         : {out['render_us']:8.1f} µs  {out['render_hz']:9.0f} Hz  (target ≥ 1 kHz)")
    print(f"  predictive, a trial with a dot hidden      : {out['predictive_us']:8.1f} µs  {out['predictive_hz']:9.0f} Hz"
          f"  (target ≥ 5 kHz; {out['predictive_frames']} frames)")
    print(f"    the {out['predicted_frames']} frames with a dot predicted : {out['predictive_hidden_us']:8.1f} µs  "
          f"{out['predictive_hidden_hz']:9.0f} Hz")
    print(f"  vision on the same trial's frames         : {out['vision_trial_us']:8.1f} µs  {out['vision_trial_hz']:9.0f} Hz"
          f"  (frames with a dot lost: {out['vision_lost_us']:.1f} µs)")


if __name__ == "__main__":
    main()
