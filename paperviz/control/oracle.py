"""Ground truth for the trigger: the tracked edge's 3D curvature from the simulator.

The `oracle` trigger mode (for diagnosis) and the vision tests use it. It applies the
vision's own estimator in 3D, to the printed dots' simulated positions: a natural cubic
spline through them, its curvature at the interior dots projected on the sheet's top normal.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from paperviz.paper.model import SheetModel
from paperviz.vision.curvature import END_CORRECTION
from paperviz.vision.markers import MarkerLayout, marker_normals, marker_points


def marker_spline_bend(model: SheetModel, q: np.ndarray, layout: MarkerLayout) -> float:
    """3D bend (rad) of the edge between its dots, convex toward the top side positive."""
    p = marker_points(model, q, layout)
    n = marker_normals(model, q, layout)
    t = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    cs = CubicSpline(t, p, bc_type="natural")
    k = []
    for j in range(1, len(t) - 1):
        d1, d2 = cs(t[j], 1), cs(t[j], 2)
        speed2 = float(d1 @ d1)
        kvec = (d2 - d1 * (d1 @ d2) / speed2) / speed2  # curvature vector, toward the centre
        k.append(-float(kvec @ n[j]))
    return float(np.mean(k) * t[-1] * END_CORRECTION)
