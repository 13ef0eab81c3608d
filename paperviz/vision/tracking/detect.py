"""Dots found in grey-level pixels: thresholds of a window or a whole frame, and the blobs that count as dots.

What counts as a dot: a blob of pixels darker than the threshold, with an area in
``[min_area_px, max_area_px]``, lying wholly inside the window it was searched in
(background seen past the paper's edge always reaches the window's border; a dot cut
by the border is not measured), and compact (an ellipse up to about 1:4 passes: dots
are foreshortened in perspective). When connected components have to separate it from
other dark pixels, it must also be ``min_contrast`` grey levels darker on average than
the 2 px ring around it (noise specks and shaded facets of the paper are not). So the
window must be larger than a dot plus its motion between two frames:
``window_px`` ≥ dot diameter + 2 × motion + 2.

The names with a leading underscore are the tracking package's own (its trackers use them).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from paperviz.vision.tracking.settings import TrackerSettings

# A blob whose polar second moment exceeds this many times that of a disk of the same
# area is not a dot (scattered noise, a streak): a disk has (mu20+mu02)/A² = 1/(2π); an
# ellipse of axes 1:4 has 2.1 times that.
_MAX_SPREAD = 3.0 / (2.0 * math.pi)
# Bounding-box limits for a connected component to count as a dot: a disk or an ellipse
# fills π/4 ≈ 0.79 of its axis-aligned box (less when tilted: 0.37 for 1:4 at 45°); a
# solid square fills 1.
_MIN_ASPECT = 0.25
_MIN_FILL = 0.35
_MAX_FILL = 0.95
# Where the fallback threshold sits between the dark and the bright level (see _cuts).
_LOW_LEVEL = 0.25
# Full frames are subsampled by this stride to choose their Otsu threshold (speed only).
_OTSU_STRIDE = 2


def _rank(percentile: float, n: int) -> int:
    """0-based nearest-rank (lower) index of a percentile among n sorted values."""
    return int(percentile / 100.0 * (n - 1))


def _cut(dark: float, bright: float, level: float = 0.5) -> int:
    """cv2 threshold value for "grey < dark + level·(bright − dark)": pixels <= it are dark."""
    return math.ceil(dark + level * (bright - dark)) - 1


def _cuts(dark: float, bright: float) -> tuple[int, int]:
    """Midway, and a quarter of the way up from the dark level (see ``_find_dots``)."""
    return _cut(dark, bright), _cut(dark, bright, _LOW_LEVEL)


def _sample_levels(roi: np.ndarray, k_dark: int, bright_percentile: float) -> tuple[int, int]:
    """Grey levels at rank ``k_dark`` and at ``bright_percentile`` of every other row and column."""
    sample = roi[::2, ::2].flatten()
    k_dark = min(k_dark, sample.size - 1)
    k_bright = max(_rank(bright_percentile, sample.size), k_dark)
    sample.partition((k_dark, k_bright))
    return int(sample[k_dark]), int(sample[k_bright])


def _frame_cuts(frame: np.ndarray, settings: TrackerSettings) -> tuple[int, int] | None:
    """Thresholds (cv2 values) for a whole frame: Otsu's, and a quarter of the way up from
    its dark class's mean to its bright class's; None when those means differ by less
    than ``min_contrast``."""
    lo, hi = cv2.minMaxLoc(frame)[:2]
    if hi - lo < settings.min_contrast:
        return None  # blank or nearly so: also keeps cv2's Otsu away from a constant image
    sample = frame
    if frame.size > 65536:
        sample = np.ascontiguousarray(frame[::_OTSU_STRIDE, ::_OTSU_STRIDE])
    cut, dark = cv2.threshold(sample, 0, 1, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
    n_dark = cv2.countNonZero(dark)
    if n_dark == 0 or n_dark == dark.size:
        return None
    mean_all = cv2.mean(sample)[0]
    mean_dark = cv2.mean(sample, dark)[0]
    mean_bright = (mean_all * dark.size - mean_dark * n_dark) / (dark.size - n_dark)
    if mean_bright - mean_dark < settings.min_contrast:
        return None
    return int(cut), _cut(mean_dark, mean_bright, _LOW_LEVEL)


Blob = tuple[float, float, float, int, int, int, int]  # u, v, roundness, box x, y, w, h


def _dot_blobs(roi: np.ndarray, cut: int, settings: TrackerSettings) -> list[Blob]:
    """Dots among the connected components of ``roi <= cut`` (see the module docstring).

    Parameters
    ----------
    roi : (h, w) uint8
        The window (or whole frame) searched.
    cut : int
        Pixels at or below this grey level are dark.

    Returns
    -------
    list of (u, v, roundness, x, y, w, h)
        Centroid in the window's pixel coordinates; roundness in (0, 1] (bounding-box
        aspect × how close the box fill is to a disk's π/4); the bounding box.
    """
    binary = cv2.threshold(roi, cut, 1, cv2.THRESH_BINARY_INV)[1]
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(binary, connectivity=8, ltype=cv2.CV_32S)
    candidates = range(1, n)
    if n > 33:  # many specks (noise, texture): drop those of the wrong size in one go
        area = stats[:, cv2.CC_STAT_AREA]
        candidates = np.flatnonzero((area >= settings.min_area_px) & (area <= settings.max_area_px)).tolist()
    rows, cols = binary.shape
    blobs = []
    for k in candidates:
        x, y, w, h, area = stats[k].tolist()
        if not settings.min_area_px <= area <= settings.max_area_px:
            continue
        if x == 0 or y == 0 or x + w == cols or y + h == rows:
            continue  # cut by the window's border, or background past the paper's edge
        aspect = min(w, h) / max(w, h)
        fill = area / (w * h)
        if aspect < _MIN_ASPECT or not _MIN_FILL <= fill <= _MAX_FILL:
            continue
        # Local contrast: darker than its surroundings, not just below the threshold (noise
        # specks, a shaded facet of the paper are not).
        x0, y0 = max(x - 2, 0), max(y - 2, 0)
        x1, y1 = min(x + w + 2, cols), min(y + h + 2, rows)
        inside = (labels[y0:y1, x0:x1] == k).view(np.uint8)
        patch = roi[y0:y1, x0:x1]
        if cv2.mean(patch, 1 - inside)[0] - cv2.mean(patch, inside)[0] < settings.min_contrast:
            continue
        u, v = centroids[k].tolist()
        blobs.append((u, v, aspect * (1.0 - abs(fill - math.pi / 4) / (math.pi / 4)), x, y, w, h))
    return blobs


def _find_dots(roi: np.ndarray, cuts: tuple[int, ...], settings: TrackerSettings) -> list[tuple[float, float, float]]:
    """Dots of a window: ``(u, v, roundness)`` in its pixel coordinates.

    ``cuts`` is ``(threshold,)`` or ``(midway, low)``. With two, a dot beside a shaded
    facet of the paper that is darker than midway merges with it at midway but stands
    alone at the low threshold: a midway blob holding low-threshold cores none of which
    is at its centre is such a merger and is replaced by its cores; other midway blobs
    are kept (their centroids use the most of the dot's rim), and cores outside any kept
    blob are added.
    """
    blobs = _dot_blobs(roi, cuts[0], settings)
    if len(cuts) == 1:
        return [b[:3] for b in blobs]
    cores = _dot_blobs(roi, cuts[1], settings)
    dots = []
    claimed: set[int] = set()
    for u, v, roundness, x, y, w, h in blobs:
        inside = [k for k, c in enumerate(cores) if x <= c[0] < x + w and y <= c[1] < y + h]
        tolerance = max(1.5, 0.15 * max(w, h))
        if inside and all(math.hypot(cores[k][0] - u, cores[k][1] - v) > tolerance for k in inside):
            continue  # merged with something less dark
        claimed.update(inside)
        dots.append((u, v, roundness))
    dots.extend(c[:3] for k, c in enumerate(cores) if k not in claimed)
    return dots



def detect(frame: np.ndarray, settings: TrackerSettings) -> np.ndarray:
    """Dots of a whole frame, roundest first: ``(K, 2)`` centres (K may be 0)."""
    cuts = (settings.threshold - 1,) if settings.threshold is not None else _frame_cuts(frame, settings)
    if cuts is None:
        return np.empty((0, 2))
    dots = sorted(_find_dots(frame, cuts, settings), key=lambda d: -d[2])
    return np.array([d[:2] for d in dots], dtype=np.float64).reshape(-1, 2)

