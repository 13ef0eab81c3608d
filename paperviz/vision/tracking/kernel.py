"""The self-window tracker's usual frame in one numba call (SelfWindowTracker.update's fast path)."""

from __future__ import annotations

import math

import numba
import numpy as np

from paperviz.vision.blob import seeded_blob

_HIT_IN_ORDER, _HIT = 1, 2


@numba.njit(cache=True, boundscheck=False)
def _all_windows_hit(frame, u, v, win, k_dark, k_bright, min_contrast, min_area, max_area, stack, hits, coincide_px):
    """SelfWindowTracker.update's first two steps for M found markers at (u, v) (M,), when
    they go the usual way: no two windows overlap, each win×win window lies inside the frame,
    its dark and bright levels (ranks k_dark, k_bright of every other row and column, as the
    partition finds them) differ by min_contrast, and seeded_blob finds the dot. Then hits
    (M, 2) gets the centres and it returns _HIT_IN_ORDER when order._in_order(coincide_px) holds
    for them, _HIT when not; else 0, and the caller does it all."""
    m = u.shape[0]
    rows, cols = frame.shape
    half = win // 2
    for i in range(m - 1):
        for j in range(i + 1, m):
            if -win < u[j] - u[i] < win and -win < v[j] - v[i] < win:
                return 0
    hist = np.empty(256, dtype=np.int64)
    for i in range(m):
        x0 = math.floor(u[i] + 0.5) - half
        y0 = math.floor(v[i] + 0.5) - half
        if x0 < 0 or y0 < 0 or x0 + win > cols or y0 + win > rows:
            return 0
        hist[:] = 0
        for y in range(y0, y0 + win, 2):
            for x in range(x0, x0 + win, 2):
                hist[frame[y, x]] += 1
        dark = -1
        bright = -1
        count = 0
        for level in range(256):
            count += hist[level]
            if dark < 0 and count > k_dark:
                dark = level
            if count > k_bright:
                bright = level
                break
        if bright - dark < min_contrast:
            return 0
        cut = (dark + bright + 1) // 2 - 1
        bu, bv = seeded_blob(frame[y0:y0 + win, x0:x0 + win], cut, u[i] - x0, v[i] - y0, min_area, max_area, stack)
        if bu != bu:  # NaN: no dot there by the quick test
            return 0
        hits[i, 0] = x0 + bu
        hits[i, 1] = y0 + bv
    # _in_order with every marker found, the same operations.
    c2 = coincide_px * coincide_px
    for a in range(m - 1):
        for b in range(a + 1, m):
            du = hits[a, 0] - hits[b, 0]
            dv = hits[a, 1] - hits[b, 1]
            if du * du + dv * dv < c2:
                return _HIT
    if m < 3:
        return _HIT_IN_ORDER
    u0 = hits[0, 0]
    v0 = hits[0, 1]
    du = hits[m - 1, 0] - u0
    dv = hits[m - 1, 1] - v0
    last = -math.inf
    for i in range(m):
        proj = (hits[i, 0] - u0) * du + (hits[i, 1] - v0) * dv
        if proj <= last:
            return _HIT
        last = proj
    return _HIT_IN_ORDER
