"""Run a scripted scenario with the camera watching: frames, vision results and ground truth.

A helper for the vision tests (imported through conftest's fixture), not a test itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from paperviz.control import scripted
from paperviz.control.oracle import marker_spline_bend
from paperviz.paper.model import build_model
from paperviz.paper.runner import iter_steps, perturbed_rest, simulate
from paperviz.paper.state import SheetState
from paperviz.paper.shapes import classify_bends, edge_curvatures, signed_edge_curvature, top_normals
from paperviz.vision.camera import camera_preset
from paperviz.vision.markers import MARKER_PRESETS
from paperviz.vision.pipeline import VisionPipeline, calibrate
from paperviz.vision.render import FrameRenderer, RenderOptions


@dataclass
class Watched:
    times: list[float] = field(default_factory=list)
    results: list = field(default_factory=list)
    truth_shape: list[str] = field(default_factory=list)
    truth_bend: dict[str, list[float]] = field(default_factory=lambda: {"alpha": [], "beta": []})
    span_bend: dict[str, list[float]] = field(default_factory=lambda: {"alpha": [], "beta": []})
    spline_bend: dict[str, list[float]] = field(default_factory=lambda: {"alpha": [], "beta": []})
    frames: list[np.ndarray] = field(default_factory=list)
    settle_s: float = 0.0

    def triggers(self, edge: str) -> list:
        return [ev for r in self.results for name, ev in r.triggers if name == edge]


def span_bend(model, q, layout) -> float:
    """True 3D bend (rad) of the marked stretch of an edge: the first to the last marker.

    Signed as the shapes are (convex toward the top side positive), from the edge polyline
    between the markers' rest positions. This is the edge the camera tracks.
    """
    rest = layout.rest_positions(model)
    if layout.edge == "alpha":
        ids = model.edge_alpha(layout.side)
        coord, lo, hi = model.particle_q_rest[ids, 0], rest[0, 0], rest[-1, 0]
    else:
        ids = model.edge_beta(layout.side)
        coord, lo, hi = model.particle_q_rest[ids, 1], rest[0, 1], rest[-1, 1]
    inside = ids[(coord >= lo - 1e-9) & (coord <= hi + 1e-9)]
    normals = top_normals(model, q)
    pts = q[inside]
    length = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    return signed_edge_curvature(pts, normals[inside]) * length


def watch(scenario: str, seed: int = 0, options: RenderOptions | None = None, keep_frames: bool = False,
          frame_every: int = 2) -> Watched:
    """Simulate `scenario` and run the vision pipeline on every camera frame (500 fps)."""
    two = scenario in scripted.TWO_HAND_SCRIPTS
    script = (scripted.TWO_HAND_SCRIPTS if two else scripted.ONE_HAND_SCRIPTS)[scenario]
    preset = "two-handed" if two else "one-handed"
    model = build_model(scripted.scenario_spec())
    control = (scripted.two_hand_control if two else scripted.one_hand_control)(model, script)
    state = perturbed_rest(model, np.random.default_rng(seed), scripted.PERTURBATION_M, scripted.BOW_M)
    camera = camera_preset(preset)
    layouts = MARKER_PRESETS[preset]
    renderer = FrameRenderer(model, camera, layouts, options or RenderOptions(), seed=seed)
    reference = None
    if not two:
        # Calibrate on the sheet hanging in the grip before the swing, as the rig would be.
        ref_state = SheetState.rest(model)
        for _ in iter_steps(model, ref_state, control, script.settle_s):
            pass
        reference = ref_state.particle_q.copy()
    pipeline = VisionPipeline(calibrate(model, camera, layouts, reference))
    out = Watched(settle_s=script.settle_s)
    sides = {layout.edge: layout.side for layout in layouts}

    def on_step(st):
        if st.step % frame_every:
            return
        frame = renderer.render(st.particle_q)
        out.results.append(pipeline.process(frame, st.time_s))
        out.times.append(st.time_s)
        c = edge_curvatures(model, st.particle_q)
        out.truth_shape.append(classify_bends(c.alpha_bend, c.beta_bend))
        out.truth_bend["alpha"].append(c.alpha_edges[sides.get("alpha", 0)] * c.alpha_length_m)
        out.truth_bend["beta"].append(c.beta_edges[sides.get("beta", 1)] * c.beta_length_m)
        for layout in layouts:
            out.span_bend[layout.edge].append(span_bend(model, st.particle_q, layout))
            out.spline_bend[layout.edge].append(marker_spline_bend(model, st.particle_q, layout))
        if keep_frames:
            out.frames.append(frame.copy())

    simulate(model, state, control, script.poses[-1].time_s, sample_every=10**9, on_step=on_step)
    return out
