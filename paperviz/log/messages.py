"""Message builders shared by the trial recorder and the bag importer (one place per schema)."""

from __future__ import annotations

import math

import numpy as np

from paperviz.vision.pipeline import VisionResult


def finite_or_none(x: float | None) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def vision_edges(result: VisionResult) -> list[dict]:
    """The `edges` of a paperviz.EdgeCurvature message for one processed frame: markers_uv
    in vision px rounded to 0.01 (a predicted dot where it was predicted), bend and bend_3d
    None when the edge was not seen, sign the sign of the calibrated image bend (+1 convex
    toward the printed side, 0 not seen); markers_predicted only when a dot was predicted."""
    edges = []
    for e in result.edges:
        bend = finite_or_none(e.bend)
        curvature = None
        if e.fit is not None and np.all(np.isfinite(e.fit.curvature_px)):
            curvature = [float(k) for k in e.fit.curvature_px]
        edge = {
            "edge": e.name,
            "markers_found": [bool(f) for f in e.track.found],
            "markers_uv": [[round(u, 2), round(v, 2)] for u, v in e.uv.tolist()],
            "bend": bend,
            "bend_3d": finite_or_none(e.bend_3d),
            "curvature_px": curvature,
            "sign": 0 if bend is None else (1 if bend > 0 else -1 if bend < 0 else 0),
        }
        if e.predicted is not None:
            edge["markers_predicted"] = [bool(x) for x in e.predicted]
        edges.append(edge)
    return edges
