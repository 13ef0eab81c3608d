"""The dark blob at the middle of a tracking window, found by a flood fill (numba).

The self-window's quick path (threshold + cv2.moments over the whole window) fails when
the window also holds dark background past the paper's edge. Growing only the dark blob
nearest the window's centre separates the dot from that background at the cost of a few
microseconds, where a connected-components pass costs tens.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, boundscheck=False)
def seeded_blob(roi, cut, cu, cv, min_area, max_area, stack):
    """Centroid (u, v) in window pixels of the 4-connected blob of pixels ≤ cut nearest (cu, cv).

    roi: (h, w) uint8 window; stack: (h·w, 2) int32 scratch. Returns (nan, nan) when there
    is no dark pixel, when the blob touches the window's border (it may be background or a
    dot cut by the border) or when its area is outside [min_area, max_area].
    """
    h, w = roi.shape
    best = -1
    best_d = 1e18
    for y in range(h):
        for x in range(w):
            if roi[y, x] <= cut:
                d = (x - cu) ** 2 + (y - cv) ** 2
                if d < best_d:
                    best_d = d
                    best = y * w + x
    if best < 0:
        return np.nan, np.nan
    seen = np.zeros((h, w), dtype=np.bool_)
    top = 0
    stack[0, 0] = best // w
    stack[0, 1] = best % w
    seen[best // w, best % w] = True
    top = 1
    area = 0
    su = 0.0
    sv = 0.0
    touches = False
    while top > 0:
        top -= 1
        y = stack[top, 0]
        x = stack[top, 1]
        area += 1
        su += x
        sv += y
        if y == 0 or x == 0 or y == h - 1 or x == w - 1:
            touches = True
        for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            ny = y + dy
            nx = x + dx
            if 0 <= ny < h and 0 <= nx < w and not seen[ny, nx] and roi[ny, nx] <= cut:
                seen[ny, nx] = True
                stack[top, 0] = ny
                stack[top, 1] = nx
                top += 1
    if touches or area < min_area or area > max_area:
        return np.nan, np.nan
    return su / area, sv / area
