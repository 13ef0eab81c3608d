"""The whole eye on rendered scenario frames: shapes, triggers, noise, lost markers."""

from __future__ import annotations

import numpy as np
import pytest

from paperviz.vision.trigger import TriggerSettings

SCENARIOS = ["staged", "precurve-up", "precurve-down", "direct", "swing-fast", "swing-slow"]
FRAME_S = 0.002


def agreement(w) -> tuple[float, int]:
    """Share of frames whose vision shape equals the ground truth, away from truth changes."""
    t = np.array(w.times)
    truth = w.truth_shape
    changes = [t[i] for i in range(1, len(truth)) if truth[i] != truth[i - 1]]
    keep = [i for i in range(len(t)) if t[i] >= w.settle_s and all(abs(t[i] - c) > 0.010 for c in changes)]
    same = sum(w.results[i].shape == truth[i] for i in keep)
    return same / len(keep), len(keep)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_shape_from_vision_agrees_with_the_ground_truth(watched, scenario):
    w = watched(scenario)
    share, frames = agreement(w)
    assert frames > 100
    assert share >= 0.95, f"{scenario}: {share:.1%} of {frames} frames"


def zero_crossings(t, bend, arm=TriggerSettings().arm_bend, sustained_frames=1):
    """Times where the bend changes sign after the edge was clearly curved.

    Clearly curved: |bend| > arm with one sign for `sustained_frames` frames in a row.
    """
    out, armed, run, prev = [], 0, 0, 0
    for i in range(len(t)):
        s = int(np.sign(bend[i]))
        if armed and s == -armed:
            u = bend[i - 1] / (bend[i - 1] - bend[i])  # linear between the two frames
            out.append(t[i - 1] + u * (t[i] - t[i - 1]))
            armed, run = 0, 0
            continue
        run = (run + 1 if s == prev else 1) if abs(bend[i]) > arm else 0
        prev = s
        if run >= sustained_frames:
            armed = s
    return out


@pytest.mark.parametrize("scenario, edge", [("staged", "alpha"), ("swing-fast", "beta"), ("direct", "beta")])
def test_the_trigger_fires_within_4_ms_of_the_true_zero_crossing(watched, scenario, edge):
    # Truth: the simulated 3D curvature of the tracked edge, between its first and last marker.
    # Every firing is within 4 ms of a true crossing, and every crossing of an edge that was
    # curved for 30 ms (not a flicker at the start of a move) is caught within 4 ms.
    w = watched(scenario)
    t = np.array(w.times)
    bend = np.array(w.spline_bend[edge])
    any_crossing = [c for c in zero_crossings(t, bend) if c >= w.settle_s]
    sustained = [c for c in zero_crossings(t, bend, sustained_frames=15) if c >= w.settle_s]
    fired = [ev.time_s for ev in w.triggers(edge) if ev.time_s >= w.settle_s]
    assert sustained, "the scenario should straighten this edge"
    for c in sustained:
        nearest = min(fired, key=lambda f: abs(f - c), default=None)
        assert nearest is not None and abs(nearest - c) <= 0.004, (scenario, edge, c, fired)
    for f in fired:
        assert min(abs(f - c) for c in any_crossing) <= 0.004, (scenario, edge, f, any_crossing)


def test_noise_and_blur_keep_the_sign_and_the_trigger_within_two_frames(watched):
    clean, noisy = watched("swing-fast"), watched("swing-fast", noisy=True)
    t_clean = [ev.time_s for ev in clean.triggers("beta")]
    t_noisy = [ev.time_s for ev in noisy.triggers("beta")]
    assert len(t_clean) == len(t_noisy) >= 1
    assert all(abs(a - b) <= 2 * FRAME_S + 1e-9 for a, b in zip(t_clean, t_noisy))
    # Where the edge is clearly curved, the noisy frames give the same sign whenever they
    # give a bend at all, and they give one on at least 90 % of those frames.
    curved = [(rc.edge("beta").bend, rn.edge("beta").bend) for rc, rn in zip(clean.results, noisy.results)
              if rc.edge("beta").bend is not None and abs(rc.edge("beta").bend) > 0.1]
    measured = [(bc, bn) for bc, bn in curved if bn is not None]
    assert len(curved) > 300
    assert len(measured) >= 0.9 * len(curved)
    assert all(np.sign(bn) == np.sign(bc) for bc, bn in measured)


def test_a_hidden_marker_is_reported_lost_and_found_again_within_3_frames():
    from paperviz.control import scripted
    from paperviz.paper.model import build_model
    from paperviz.vision.camera import camera_preset
    from paperviz.vision.markers import MARKER_PRESETS, marker_points
    from paperviz.vision.pipeline import VisionPipeline, calibrate
    from paperviz.vision.render import FrameRenderer, Occluder

    model = build_model(scripted.scenario_spec())
    camera, layouts = camera_preset("one-handed"), MARKER_PRESETS["one-handed"]
    renderer = FrameRenderer(model, camera, layouts)
    pipe = VisionPipeline(calibrate(model, camera, layouts))
    q = model.particle_q_rest
    dot = marker_points(model, q, layouts[0])[2]
    towards = camera.eye - dot
    centre = dot + 0.3 * towards  # a fingertip between the camera and the third dot
    side = np.cross(towards, [0, 0, 1.0])
    side /= np.linalg.norm(side)
    up = np.cross(side, towards / np.linalg.norm(towards))
    finger = Occluder(np.array([centre + 0.01 * (a * side + b * up) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]))
    found = []
    for k in range(30):
        hidden = 10 <= k < 18
        r = pipe.process(renderer.render(q, [finger] if hidden else []), 0.002 * k)
        found.append(bool(r.edges[0].track.found[2]))
        if hidden:
            assert r.shape is None or r.shape_is_held
    assert all(found[:10])
    assert not found[10]  # lost on the first hidden frame
    back = next(k for k in range(18, 30) if found[k])
    assert back - 18 < 3
    assert all(found[back:])


def test_a_blank_frame_says_no_markers_and_a_bad_frame_is_refused():
    from paperviz.control import scripted
    from paperviz.errors import FrameError
    from paperviz.paper.model import build_model
    from paperviz.vision.camera import camera_preset
    from paperviz.vision.markers import MARKER_PRESETS
    from paperviz.vision.pipeline import VisionPipeline, calibrate

    model = build_model(scripted.scenario_spec())
    camera, layouts = camera_preset("two-handed"), MARKER_PRESETS["two-handed"]
    pipe = VisionPipeline(calibrate(model, camera, layouts))
    r = pipe.process(np.full((600, 800), 128, dtype=np.uint8), 0.0)
    assert not r.markers_found and r.shape is None and r.triggers == ()
    for bad in (np.zeros((600, 800), np.float32), np.zeros((600, 800, 3), np.uint8), np.zeros((480, 640), np.uint8),
                np.zeros((0,), np.uint8)):
        with pytest.raises(FrameError):
            pipe.process(bad, 0.0)


def _cylinder_alpha(model, radius_m, up=True):
    q = model.particle_q_rest.copy()
    s = q[:, 0].copy()
    sign = 1.0 if up else -1.0
    q[:, 0] = radius_m * np.sin(s / radius_m)
    q[:, 2] = sign * (radius_m * np.cos(s / radius_m) - radius_m)
    return q


def _projected_circle_curvature(camera, model, layout, radius_m, up):
    """Curvature (1/px) of the projected 3D edge arc at the interior dots, by finite differences."""
    x_rest = layout.rest_positions(model)[:, 0]
    y = layout.rest_positions(model)[0, 1]
    sign = 1.0 if up else -1.0
    out = []
    for s0 in x_rest[1:3]:
        s = s0 + np.array([-1e-3, 0.0, 1e-3])
        pts = np.stack([radius_m * np.sin(s / radius_m), np.full(3, y),
                        sign * (radius_m * np.cos(s / radius_m) - radius_m)], axis=1)
        uv, _ = camera.project(pts)
        d1 = (uv[2] - uv[0]) / 2
        d2 = uv[2] - 2 * uv[1] + uv[0]
        out.append(abs(d1[0] * d2[1] - d1[1] * d2[0]) / np.linalg.norm(d1) ** 3)
    return float(np.mean(out))


@pytest.mark.parametrize("radius_m", [0.15, 0.3])
@pytest.mark.parametrize("up", [True, False])
def test_a_printed_edge_bent_on_a_circle_reads_its_sign_and_projected_curvature(radius_m, up):
    from paperviz.control import scripted
    from paperviz.paper.model import build_model
    from paperviz.vision.camera import camera_preset
    from paperviz.vision.markers import MARKER_PRESETS
    from paperviz.vision.pipeline import VisionPipeline, calibrate
    from paperviz.vision.render import FrameRenderer

    model = build_model(scripted.scenario_spec())
    camera, layouts = camera_preset("two-handed"), MARKER_PRESETS["two-handed"]
    renderer = FrameRenderer(model, camera, layouts)
    calibration = calibrate(model, camera, layouts)
    flat = VisionPipeline(calibration).process(renderer.render(model.particle_q_rest), 0.0).edge("alpha")
    assert abs(flat.bend_3d) < TriggerSettings().straight_bend  # a straight printed edge reads straight

    pipe = VisionPipeline(calibration)
    for k in range(1, 21):  # bend it gradually, as a camera at 500 fps would see it
        bent = pipe.process(renderer.render(_cylinder_alpha(model, radius_m * 20 / k, up)), 0.002 * k)
    edge = bent.edge("alpha")
    assert np.sign(edge.bend) == (1 if up else -1)
    assert bent.shape == ("A" if up else "B")
    seen = float(np.mean(np.abs(edge.fit.curvature_px)))
    expected = _projected_circle_curvature(camera, model, layouts[0], radius_m, up)
    assert seen == pytest.approx(expected, rel=0.05)
