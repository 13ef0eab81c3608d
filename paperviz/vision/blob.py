"""The dark blob at the middle of a tracking window, found by a flood fill (numba).

The self-window's quick path (threshold + cv2.moments over the whole window) fails when
the window also holds dark background past the paper's edge. Growing only the dark blob
nearest the window's centre separates the dot from that background at the cost of a few
microseconds, where a connected-components pass costs tens.
"""

from __future__ import annotations

import math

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
    best = _nearest_dark(roi, cut, cu, cv)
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


@numba.njit(cache=True, boundscheck=False)
def _nearest_dark(roi, cut, cu, cv):
    """y·w + x of the pixel ≤ cut with the least d = (x − cu)² + (y − cv)², the first in
    row-major order among equal d (-1 if none): what a row-major scan keeping d < best finds.

    Rows are visited outward from cv, in order of (y − cv)², and the search stops at a row
    whose (y − cv)² exceeds the best d, since d ≥ (y − cv)² there: a dot under the seed is
    found in a few rows, not the whole window."""
    h, w = roi.shape
    best = -1
    best_d = 1e18
    up = min(max(int(math.floor(cv)), -1), h - 1)  # next row looked at above (going down in y)
    down = up + 1  # and below
    while up >= 0 or down < h:
        if down >= h or (up >= 0 and (up - cv) ** 2 <= (down - cv) ** 2):
            y = up
            up -= 1
        else:
            y = down
            down += 1
        dy2 = (y - cv) ** 2
        if dy2 > best_d:
            break
        for x in range(w):
            if roi[y, x] <= cut:
                d = (x - cu) ** 2 + dy2
                idx = y * w + x
                if d < best_d or (d == best_d and idx < best):
                    best_d = d
                    best = idx
    return best
