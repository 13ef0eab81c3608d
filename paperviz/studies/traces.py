"""A trace on another's clock: a bend sampled at some times, resampled at others without
drawing a line across missing data. What the fit compares a candidate with its recording
on, and the replay's comparison of two recordings (paperviz.replay.compare)."""

from __future__ import annotations

import numpy as np

GAP_S = 0.02  # wider holes than this in a trace are holes, not something to interpolate over


def resample(t: np.ndarray, y: np.ndarray, at: np.ndarray, gap_s: float = GAP_S) -> np.ndarray:
    """y (sampled at increasing times t) at the times `at`, linearly between samples no more
    than gap_s apart that are both finite; NaN elsewhere."""
    t = np.asarray(t, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    at = np.asarray(at, dtype=np.float64)
    out = np.full(len(at), np.nan)
    ok = np.isfinite(y) & np.isfinite(t)
    t, y = t[ok], y[ok]
    if len(t) == 0:
        return out
    j = np.searchsorted(t, at, side="right")
    lo = np.clip(j - 1, 0, len(t) - 1)
    hi = np.clip(j, 0, len(t) - 1)
    exact = np.abs(t[lo] - at) <= 1e-12
    inside = (j > 0) & (j < len(t)) & (t[hi] - t[lo] <= gap_s)
    w = np.where(inside, (at - t[lo]) / np.where(t[hi] > t[lo], t[hi] - t[lo], 1.0), 0.0)
    out[inside] = ((1.0 - w) * y[lo] + w * y[hi])[inside]
    out[exact] = y[lo][exact]
    return out
