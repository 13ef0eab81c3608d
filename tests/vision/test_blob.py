"""The seeded blob's search for the dark pixel nearest the seed, against a plain scan."""

from __future__ import annotations

import numpy as np

from paperviz.vision.blob import _nearest_dark, seeded_blob


def _scan(roi, cut, cu, cv):
    # Row-major, keeping d < best: the first pixel among equal d.
    best, best_d = -1, 1e18
    h, w = roi.shape
    for y in range(h):
        for x in range(w):
            if roi[y, x] <= cut:
                d = (x - cu) ** 2 + (y - cv) ** 2
                if d < best_d:
                    best, best_d = y * w + x, d
    return best


def test_the_outward_search_finds_what_a_full_scan_finds():
    rng = np.random.default_rng(1)
    for k in range(3000):
        h, w = (int(n) for n in rng.integers(1, 34, 2))
        roi = rng.integers(0, 256, (h, w)).astype(np.uint8)
        cut = int(rng.integers(0, 80))
        cu, cv = rng.uniform(-4, w + 4), rng.uniform(-4, h + 4)
        if k % 3 == 0:  # seeds on half pixels and on pixels: ties between rows and columns
            cu, cv = float(int(cu)) + 0.5, float(int(cv)) + 0.5
        elif k % 3 == 1:
            cu, cv = float(int(cu)), float(int(cv))
        assert _nearest_dark(roi, cut, cu, cv) == _scan(roi, cut, cu, cv)


def test_a_dot_is_grown_from_the_nearest_dark_pixel():
    roi = np.full((32, 32), 200, np.uint8)
    yy, xx = np.mgrid[:32, :32]
    roi[(yy - 12) ** 2 + (xx - 20) ** 2 <= 9] = 20  # the dot
    roi[2:5, 2:5] = 20  # a smaller one farther from the seed
    stack = np.empty((32 * 32, 2), np.int32)
    u, v = seeded_blob(roi, 100, 18.0, 14.0, 6, 900, stack)
    assert (u, v) == (20.0, 12.0)
    assert np.isnan(seeded_blob(roi, 10, 18.0, 14.0, 6, 900, stack)[0])  # nothing that dark
