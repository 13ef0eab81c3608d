"""Marker tracking on grey-level pixels: self-window tracking of the printed dots.

The camera sees 4 (in general M) dark dots printed along a paper edge. Each dot is
searched for only in a small *self-window* centred on its last position (the seed
paper's method: at ≈500 fps a dot moves a few pixels between frames), thresholded and
reduced to a centroid with ``cv2.moments``. A dot that is not found is reported lost
and searched for in a wider window until it reappears. Everything here works on pixels
only, so it runs on rendered and on recorded camera frames alike.

Coordinates are image pixels ``(u, v)``: ``u`` = column (right), ``v`` = row (down),
with pixel centres at integer coordinates (OpenCV's convention).

What counts as a dot: a blob of pixels darker than the threshold, with an area in
``[min_area_px, max_area_px]``, lying wholly inside the window it was searched in
(background seen past the paper's edge always reaches the window's border; a dot cut
by the border is not measured), and compact (an ellipse up to about 1:4 passes: dots
are foreshortened in perspective). When connected components have to separate it from
other dark pixels, it must also be ``min_contrast`` grey levels darker on average than
the 2 px ring around it (noise specks and shaded facets of the paper are not). So the
window must be larger than a dot plus its motion between two frames:
``window_px`` ≥ dot diameter + 2 × motion + 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral

import cv2
import numba
import numpy as np

from paperviz.errors import FrameError, InvalidParameter
from paperviz.vision.blob import seeded_blob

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


def check_frame(frame: object, shape: tuple[int, int] | None = (600, 800)) -> np.ndarray:
    """Return ``frame`` as a 2-D uint8 C-contiguous array, or raise FrameError.

    Parameters
    ----------
    frame : (H, W) uint8
        A grayscale camera frame. A non-contiguous array (a crop, a transposed view)
        is copied; nothing else is converted.
    shape : (H, W) or None
        The expected frame shape in pixels (rows, columns); None accepts any size.

    Returns
    -------
    (H, W) uint8 C-contiguous array (``frame`` itself when it already was one).

    Raises
    ------
    FrameError
        Not an ndarray, empty, not 2-D (e.g. an RGB ``(H, W, 3)`` frame), not uint8
        (e.g. float32 or uint16), or not of ``shape``.
    """
    if not isinstance(frame, np.ndarray):
        raise FrameError(f"a {type(frame).__name__}, not a numpy array", "a 2-D uint8 numpy array")
    if frame.size == 0:
        raise FrameError(f"an empty array of shape {frame.shape}", "a non-empty 2-D uint8 image")
    if frame.ndim != 2:
        hint = " (colour? convert with cv2.cvtColor(..., cv2.COLOR_BGR2GRAY))" if frame.ndim == 3 else ""
        raise FrameError(
            f"{frame.ndim}-D array of shape {frame.shape}{hint}", "a 2-D (rows, columns) grayscale image"
        )
    if frame.dtype != np.uint8:
        raise FrameError(f"dtype {frame.dtype}", "uint8 grey levels 0–255 (scale and convert before tracking)")
    if shape is not None and frame.shape != tuple(shape):
        raise FrameError(f"shape {frame.shape}", f"shape {tuple(shape)} (rows, columns)")
    if not frame.flags.c_contiguous:
        frame = np.ascontiguousarray(frame)
    return frame


@dataclass(frozen=True)
class TrackerSettings:
    """How dots are found (all sizes in pixels, grey levels 0–255).

    Attributes
    ----------
    window_px : int
        Side of the self-window centred on a marker's last position.
    search_px : int
        Side of the wider window used to re-acquire a lost marker.
    threshold : int or None
        Fixed threshold: a pixel is dark (dot) when its grey level is below it. None =
        automatic: midway between a dark and a bright grey level of the window, and
        only when they differ by at least ``min_contrast`` (else nothing is found
        there); where connected components are used, a quarter of the way up from the
        dark level too (a dot beside a shaded facet of the paper that is darker than
        midway merges with it at midway). In a self-window the levels are its ``dark_percentile`` and
        ``bright_percentile`` (nearest rank, lower, estimated on every other row and
        column: 256 of a 32×32 window's pixels). In the wider search window the dark
        level is taken at the same pixel count as in a self-window (so the same dot is
        seen in both) and the bright one at ``bright_percentile``. On a full frame
        (``acquire``): Otsu's threshold, if its two classes' means differ by at least
        ``min_contrast``.
    dark_percentile, bright_percentile : float
        Percentiles of a self-window's grey levels taken as its dark (dot) and bright
        (paper) levels. The dot must cover more than ``dark_percentile`` % of the
        window: at 2 %, 20 pixels of a 32×32 window (a 5 px disk, or a foreshortened
        8×3 px ellipse). The seed-style 10 % needs a 12 px dot and loses the virtual
        camera's foreshortened dots.
    min_contrast : int
        Grey levels of contrast needed for an automatic threshold, and by which a dot
        separated by connected components must be darker than its surroundings.
    min_area_px, max_area_px : int
        Area range of a dot's thresholded blob, in pixels.
    frame_shape : (H, W)
        Expected frame shape (rows, columns); frames of another shape are a FrameError.
    """

    window_px: int = 32
    search_px: int = 96
    threshold: int | None = None
    dark_percentile: float = 2.0
    bright_percentile: float = 90.0
    min_contrast: int = 40
    min_area_px: int = 6
    max_area_px: int = 900
    frame_shape: tuple[int, int] = (600, 800)

    def __post_init__(self) -> None:
        if not (isinstance(self.window_px, Integral) and self.window_px >= 4):
            raise InvalidParameter("window_px", self.window_px, "an integer >= 4 pixels")
        if not (isinstance(self.search_px, Integral) and self.search_px >= self.window_px):
            raise InvalidParameter("search_px", self.search_px, f"an integer >= window_px={self.window_px}")
        if self.threshold is not None and not (isinstance(self.threshold, Integral) and 1 <= self.threshold <= 255):
            raise InvalidParameter("threshold", self.threshold, "None (automatic) or an integer in 1..255")
        if not (0.0 <= self.dark_percentile < self.bright_percentile <= 100.0):
            raise InvalidParameter(
                "dark_percentile/bright_percentile",
                (self.dark_percentile, self.bright_percentile),
                "0 <= dark_percentile < bright_percentile <= 100",
            )
        if not (0 <= self.min_contrast <= 255):
            raise InvalidParameter("min_contrast", self.min_contrast, "in 0..255 grey levels")
        if not (1 <= self.min_area_px <= self.max_area_px):
            raise InvalidParameter(
                "min_area_px/max_area_px", (self.min_area_px, self.max_area_px), "1 <= min_area_px <= max_area_px"
            )
        try:
            shape = tuple(int(n) for n in self.frame_shape)
        except (TypeError, ValueError):
            shape = ()
        if len(shape) != 2 or min(shape) < 1:
            raise InvalidParameter("frame_shape", self.frame_shape, "(rows, columns), both >= 1")
        object.__setattr__(self, "frame_shape", shape)  # a tuple, whatever sequence was given
        for name in ("window_px", "search_px", "threshold"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, int(getattr(self, name)))  # numpy integers too


@dataclass(frozen=True)
class TrackResult:
    """The markers after one frame.

    Attributes
    ----------
    uv : (M, 2) float64
        Marker positions in pixels ``(u, v)``; a lost marker keeps its last position.
    found : (M,) bool
        Whether each marker was found in this frame.
    newly_lost : tuple of int
        Markers found in the previous frame (or initially) but not in this one.
    reacquired : tuple of int
        Markers lost in the previous frame and found again in this one.
    """

    uv: np.ndarray
    found: np.ndarray
    newly_lost: tuple[int, ...]
    reacquired: tuple[int, ...]

    @property
    def all_found(self) -> bool:
        """True when every marker was found in this frame."""
        return bool(self.found.all())


def _check_initial_uv(initial_uv: object) -> np.ndarray:
    uv = np.array(initial_uv, dtype=np.float64)
    if uv.ndim != 2 or uv.shape[0] < 1 or uv.shape[1] != 2 or not np.isfinite(uv).all():
        raise InvalidParameter("initial_uv", initial_uv, "a finite (M, 2) array of pixel positions, M >= 1")
    return uv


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


def _order_along_line(uv: np.ndarray) -> np.ndarray:
    """Indices sorting points along their principal axis.

    The axis points toward +u when the line is within 45° of horizontal, else toward +v.
    """
    if len(uv) < 2:
        return np.arange(len(uv))
    centred = uv - uv.mean(axis=0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][0]
    if abs(axis[0]) >= abs(axis[1]):
        axis = axis if axis[0] > 0 else -axis
    else:
        axis = axis if axis[1] > 0 else -axis
    return np.argsort(centred @ axis, kind="stable")


def _detect(frame: np.ndarray, settings: TrackerSettings) -> np.ndarray:
    """Dots of a whole frame, roundest first: ``(K, 2)`` centres (K may be 0)."""
    cuts = (settings.threshold - 1,) if settings.threshold is not None else _frame_cuts(frame, settings)
    if cuts is None:
        return np.empty((0, 2))
    dots = sorted(_find_dots(frame, cuts, settings), key=lambda d: -d[2])
    return np.array([d[:2] for d in dots], dtype=np.float64).reshape(-1, 2)


def acquire(frame: np.ndarray, count: int, settings: TrackerSettings = TrackerSettings()) -> np.ndarray:
    """Find ``count`` dots anywhere in the frame (a cold start; ≈3 ms, not per frame).

    Thresholds the whole frame (``settings.threshold``, or Otsu's and a lower one, see
    ``_find_dots``), labels connected components and keeps the ``count`` most dot-like ones (see the module docstring;
    roundest first), ordered along their principal axis: first = smallest ``u``, or
    smallest ``v`` when the line is steeper than 45°.

    Parameters
    ----------
    frame : (H, W) uint8
    count : int
        Number of dots wanted (>= 1).
    settings : TrackerSettings

    Returns
    -------
    (count, 2) float64
        Dot centres in pixels ``(u, v)``. When fewer than ``count`` dots are visible (a
        blank frame, say) every row is NaN: test with ``np.isnan(uv).any()``.

    Raises
    ------
    FrameError
        The frame is not a 2-D uint8 array of ``settings.frame_shape``.
    InvalidParameter
        ``count`` < 1.
    """
    if not (isinstance(count, Integral) and count >= 1):
        raise InvalidParameter("count", count, "an integer >= 1")
    frame = check_frame(frame, settings.frame_shape)
    centres = _detect(frame, settings)
    if len(centres) < count:
        return np.full((count, 2), np.nan)
    return centres[:count][_order_along_line(centres[:count])]


def _in_order(u: list[float], v: list[float], found: list[bool], coincide_px: float) -> bool:
    """Fast path of ``_offenders``: True when no found markers coincide and all are in order."""
    idx = range(len(found)) if all(found) else [i for i in range(len(found)) if found[i]]
    n = len(idx)
    c2 = coincide_px * coincide_px
    for a in range(n - 1):
        ua = u[idx[a]]
        va = v[idx[a]]
        for b in range(a + 1, n):
            du = ua - u[idx[b]]
            dv = va - v[idx[b]]
            if du * du + dv * dv < c2:
                return False
    if n < 3:
        return True
    u0 = u[idx[0]]
    v0 = v[idx[0]]
    du = u[idx[-1]] - u0
    dv = v[idx[-1]] - v0
    last = -math.inf
    for i in idx:
        proj = (u[i] - u0) * du + (v[i] - v0) * dv
        if proj <= last:
            return False
        last = proj
    return True


def _offenders(
    u: list[float], v: list[float], found: list[bool], jump: list[float], coincide_px: float
) -> list[int]:
    """Markers to drop so that no two found markers share a dot and order is kept.

    Two found markers closer than ``coincide_px``: the one that jumped farther this frame
    is the offender. Order: the projections of found markers on the line through the
    first and last found ones must increase with the marker index; the largest ordered
    subset is kept (ties: the one whose markers jumped least) and the rest are offenders.
    """
    if _in_order(u, v, found, coincide_px):
        return []
    m = len(u)
    ok = list(found)
    out: list[int] = []
    c2 = coincide_px * coincide_px
    for i in range(m):
        for j in range(i + 1, m):
            if ok[i] and ok[j]:
                du = u[i] - u[j]
                dv = v[i] - v[j]
                if du * du + dv * dv < c2:
                    bad = i if jump[i] > jump[j] else j
                    ok[bad] = False
                    out.append(bad)
    while True:
        idx = [i for i in range(m) if ok[i]]
        if len(idx) < 3:
            return out
        a, b = idx[0], idx[-1]
        du, dv = u[b] - u[a], v[b] - v[a]
        s = [(u[i] - u[a]) * du + (v[i] - v[a]) * dv for i in idx]
        if all(s[k] < s[k + 1] for k in range(len(s) - 1)):
            return out
        # Longest increasing run of projections, ties broken by the smaller total jump.
        best: list[tuple[int, float, int]] = []  # (length, -jump sum, previous position)
        for k in range(len(idx)):
            cand = (1, -jump[idx[k]], -1)
            for p in range(k):
                if s[p] < s[k]:
                    c = (best[p][0] + 1, best[p][1] - jump[idx[k]], p)
                    if c[:2] > cand[:2]:
                        cand = c
            best.append(cand)
        k = max(range(len(idx)), key=lambda q: best[q][:2])
        kept = set()
        while k >= 0:
            kept.add(idx[k])
            k = best[k][2]
        for i in idx:
            if i not in kept:
                ok[i] = False
                out.append(i)


class _MarkerState:
    """Per-marker bookkeeping shared by the trackers (plain Python lists: tiny M, hot path)."""

    def __init__(self, initial_uv: object, settings: TrackerSettings) -> None:
        uv = _check_initial_uv(initial_uv)
        self.settings = settings
        self.count = len(uv)
        self.u = [float(x) for x in uv[:, 0]]
        self.v = [float(x) for x in uv[:, 1]]
        self.du = [0.0] * self.count  # last velocity, px/frame (0 when unknown)
        self.dv = [0.0] * self.count
        self.found = [True] * self.count
        self.frames_lost = [0] * self.count
        self.hinted = [False] * self.count  # a lost marker's position is a model's prediction

    def finish(self, nu: list[float], nv: list[float], nfound: list[bool], jump: list[float]) -> TrackResult:
        """Apply the order rules to this frame's detections and update the state."""
        for i in _offenders(nu, nv, nfound, jump, self.settings.window_px / 2):
            nfound[i] = False
        found = self.found
        u, v = self.u, self.v
        newly_lost = ()
        reacquired = ()
        for i in range(self.count):
            if nfound[i]:
                if found[i]:
                    self.du[i] = nu[i] - u[i]
                    self.dv[i] = nv[i] - v[i]
                else:
                    reacquired += (i,)
                    self.du[i] = self.dv[i] = 0.0
                    self.frames_lost[i] = 0
                u[i] = nu[i]
                v[i] = nv[i]
            else:
                if found[i]:
                    newly_lost += (i,)
                self.frames_lost[i] += 1
        self.found = nfound
        return TrackResult(np.array((u, v)).T.copy(), np.array(nfound), newly_lost, reacquired)

    def finish_in_order(self, nu: list[float], nv: list[float], uv: np.ndarray) -> TrackResult:
        """finish() when every marker was found before and now, none coinciding and all in
        order (_in_order): velocities and positions move on, nothing is lost or reacquired.
        uv: (M, 2) the same positions, owned by the result."""
        u, v, du, dv = self.u, self.v, self.du, self.dv
        for i in range(self.count):
            du[i] = nu[i] - u[i]
            dv[i] = nv[i] - v[i]
            u[i] = nu[i]
            v[i] = nv[i]
        self.found = [True] * self.count
        return TrackResult(uv, np.ones(self.count, dtype=bool), (), ())

    def predicted(self, i: int) -> tuple[float, float]:
        """Where lost marker ``i`` should be now: last position + last velocity × frames lost.

        The extrapolated displacement is capped at ``search_px`` pixels.
        """
        n = self.frames_lost[i] + 1
        du, dv = self.du[i] * n, self.dv[i] * n
        d = math.hypot(du, dv)
        cap = self.settings.search_px
        if d > cap:
            du, dv = du * cap / d, dv * cap / d
        return self.u[i] + du, self.v[i] + dv


def _overlapping(u: list[float], v: list[float], found: list[bool], win: int) -> dict[int, list[int]]:
    """For each found marker, the other markers (found, or lost at their last position)
    whose windows overlap its own (closer than a window side in both u and v)."""
    shared: dict[int, list[int]] = {}
    m = len(u)
    for i in range(m - 1):
        ui = u[i]
        vi = v[i]
        for j in range(i + 1, m):
            if (found[i] or found[j]) and -win < u[j] - ui < win and -win < v[j] - vi < win:
                shared.setdefault(i, []).append(j)
                shared.setdefault(j, []).append(i)
    return shared


class SelfWindowTracker:
    """Track M dots, each in a small window centred on its last position.

    Per frame and marker: cut the ``window_px`` window (a view, clipped to the frame),
    threshold it (dark pixels are the dot), take the binary centroid with
    ``cv2.moments``, and accept it when the dark pixels form one dot inside the window
    (area, compactness, not reaching the window's border). Otherwise (background in
    the window past the paper's edge, another dot, noise), and whenever another
    marker's window overlaps this one, connected components split the dark pixels and
    the marker takes the dot nearest its own last position, never one nearer another
    marker's (found, or last seen there). A marker not found is reported lost, keeps its last position, and
    from the next frame on is searched for in ``search_px`` windows until it is found
    again: first where this frame's found markers put it (the dots are printed at equal
    intervals along the edge), then around its own extrapolated position (last
    position + last velocity × frames lost). After each frame, a marker that lands
    within ``window_px / 2`` of another, or out of order along the line through the
    first and last found markers, is marked lost.

    Parameters
    ----------
    initial_uv : (M, 2) float64
        Starting positions in pixels ``(u, v)``, ordered along the edge (see ``acquire``).
    settings : TrackerSettings
    """

    def __init__(self, initial_uv: object, settings: TrackerSettings = TrackerSettings()) -> None:
        self._state = _MarkerState(initial_uv, settings)
        self._settings = settings
        win = settings.window_px
        sub = (win + 1) // 2
        self._binary = np.empty((win, win), np.uint8)
        self._stack = np.empty((win * win, 2), np.int32)
        # Every other row and column of each full window, for its grey-level percentiles.
        self._samples = np.empty((self._state.count, sub, sub), np.uint8)
        self._sample_views = list(self._samples)
        self._sample_ranks = (_rank(settings.dark_percentile, sub * sub), _rank(settings.bright_percentile, sub * sub))
        self._hits = np.empty((self._state.count, 2))

    @property
    def settings(self) -> TrackerSettings:
        return self._settings

    def hint(self, i: int, uv: object) -> None:
        """Lost marker ``i`` should be at ``uv`` (px) now, as a model of the sheet predicts:
        the next frame searches for it there first, and the other markers leave a dot there
        to it. Ignored for a marker that is found."""
        st = self._state
        if not 0 <= i < st.count or st.found[i]:
            return
        u, v = (float(x) for x in np.asarray(uv, dtype=np.float64).reshape(2))
        if math.isfinite(u) and math.isfinite(v):
            st.u[i], st.v[i] = u, v
            st.du[i] = st.dv[i] = 0.0
            st.hinted[i] = True

    def lose(self, i: int, uv: object) -> None:
        """Marker ``i``'s dot in the last frame was not its own (it lies too far from where a
        model of the sheet puts it): the marker is lost again, expected at ``uv`` (px)."""
        st = self._state
        if 0 <= i < st.count and st.found[i]:
            st.found = list(st.found)
            st.found[i] = False
            st.frames_lost[i] = 1
            self.hint(i, uv)

    def update(self, frame: np.ndarray) -> TrackResult:
        """Track the markers in one frame.

        Parameters
        ----------
        frame : (H, W) uint8
            Grayscale frame of ``settings.frame_shape``. A blank frame gives a result
            with every marker not found.

        Returns
        -------
        TrackResult

        Raises
        ------
        FrameError
            Wrong type, dimensions, dtype or shape, or empty.
        """
        s = self._settings
        if not (
            type(frame) is np.ndarray
            and frame.dtype == np.uint8
            and frame.shape == s.frame_shape
            and frame.flags.c_contiguous
        ):
            frame = check_frame(frame, s.frame_shape)
        st = self._state
        rows, cols = frame.shape
        win = s.window_px
        half = win // 2
        u, v, found = st.u, st.v, st.found
        m = st.count
        if s.threshold is None and all(found):
            # The usual frame in one kernel call: every window inside the frame and apart from
            # the others, contrast enough, the seeded blob found. Anything else: the steps below.
            hits = self._hits
            got = _all_windows_hit(frame, np.array(u), np.array(v), win, self._sample_ranks[0], self._sample_ranks[1],
                                   s.min_contrast, s.min_area_px, s.max_area_px, self._stack, hits, s.window_px / 2)
            if got:
                nu = hits[:, 0].tolist()
                nv = hits[:, 1].tolist()
                if got == _HIT_IN_ORDER:  # finish() would drop nobody
                    return st.finish_in_order(nu, nv, hits.copy())
                return st.finish(nu, nv, [True] * m, [math.hypot(nu[i] - u[i], nv[i] - v[i]) for i in range(m)])
        return self._update_steps(frame)

    def _update_steps(self, frame: np.ndarray) -> TrackResult:
        # update() step by step, for a checked frame (the kernel's shortcut is the same as these
        # steps whenever it applies: tests compare the two).
        s = self._settings
        st = self._state
        rows, cols = frame.shape
        win = s.window_px
        half = win // 2
        u, v, found = st.u, st.v, st.found
        m = st.count
        nu = list(u)
        nv = list(v)
        nfound = [False] * m
        jump = [0.0] * m

        # 1. Windows (clipped to the frame) and, in one call, their dark and bright levels.
        windows = []
        sample_views = self._sample_views
        n_full = 0
        auto = s.threshold is None
        for i in range(m):
            if not found[i]:
                continue
            x0 = math.floor(u[i] + 0.5) - half
            y0 = math.floor(v[i] + 0.5) - half
            x1 = x0 + win
            y1 = y0 + win
            full = True
            if x0 < 0 or y0 < 0 or x1 > cols or y1 > rows:
                x0 = x0 if x0 > 0 else 0
                y0 = y0 if y0 > 0 else 0
                x1 = x1 if x1 < cols else cols
                y1 = y1 if y1 < rows else rows
                if x1 - x0 < 3 or y1 - y0 < 3:
                    continue  # the window left the frame
                full = False
            roi = frame[y0:y1, x0:x1]
            if full and auto:
                np.copyto(sample_views[n_full], roi[::2, ::2])
                windows.append((i, x0, y0, roi, n_full, True))
                n_full += 1
            else:
                windows.append((i, x0, y0, roi, -1, full))
        if auto and n_full:
            k_dark, k_bright = self._sample_ranks
            flat = self._samples[:n_full].reshape(n_full, -1)
            flat.partition((k_dark, k_bright), axis=1)
            darks = flat[:, k_dark].tolist()
            brights = flat[:, k_bright].tolist()

        # 2. Threshold and centroid in each window.
        threshold, moments, bounding, inverse = cv2.threshold, cv2.moments, cv2.boundingRect, cv2.THRESH_BINARY_INV
        min_area, max_area, min_contrast = s.min_area_px, s.max_area_px, s.min_contrast
        shared = _overlapping(u, v, found, win)
        for i, x0, y0, roi, k, full in windows:
            if auto:
                if k >= 0:
                    dark, bright = darks[k], brights[k]
                else:
                    n = roi[::2, ::2].size
                    dark, bright = _sample_levels(roi, _rank(s.dark_percentile, n), s.bright_percentile)
                if bright - dark < min_contrast:
                    continue
                cut = (dark + bright + 1) // 2 - 1  # _cut(dark, bright) for integer levels
            else:
                dark = cut = s.threshold - 1
            neighbours = shared.get(i) if shared else None
            hit = None
            if not neighbours:
                # The blob of dark pixels nearest the last position, grown by a flood fill: its
                # first moments are cv2.moments' of the dot alone, even with dark background
                # past the paper's edge in the window (which made whole-window moments fail).
                bu, bv = seeded_blob(roi, cut, u[i] - x0, v[i] - y0, min_area, max_area, self._stack)
                if bu == bu:  # not NaN
                    hit = (x0 + bu, y0 + bv)
            if hit is None and not neighbours:
                if full:
                    binary = threshold(roi, cut, 1, inverse, self._binary)[1]
                    h = w = win
                else:
                    binary = threshold(roi, cut, 1, inverse)[1]
                    h, w = roi.shape
                mom = moments(binary, True)
                area = mom["m00"]
                if min_area <= area <= max_area and mom["mu20"] + mom["mu02"] <= _MAX_SPREAD * area * area:
                    # Inside the window: background past the paper's edge always reaches its border.
                    bx, by, bw, bh = bounding(binary)
                    if bx > 0 and by > 0 and bx + bw < w and by + bh < h:
                        hit = (x0 + mom["m10"] / area, y0 + mom["m01"] / area)
            if hit is None:
                cuts = _cuts(dark, bright) if auto else (cut,)
                hit = self._nearest_dot(roi, cuts, x0, y0, i, neighbours or ())
                if hit is None:
                    continue
            nu[i], nv[i] = hit
            nfound[i] = True
            jump[i] = math.hypot(hit[0] - u[i], hit[1] - v[i])

        # 3. Lost markers: the wide search window around the predicted position.
        if len(windows) < m:
            for i in range(m):
                if not found[i]:
                    searched = self._search(frame, i, nu, nv, nfound)
                    if searched is not None:
                        (nu[i], nv[i]), guess = searched
                        nfound[i] = True
                        jump[i] = math.dist((nu[i], nv[i]), guess)
        return st.finish(nu, nv, nfound, jump)

    def _nearest_dot(
        self, roi: np.ndarray, cuts: tuple[int, ...], x0: int, y0: int, i: int, neighbours
    ) -> tuple[float, float] | None:
        """The dot in marker ``i``'s window nearest its last position and not nearer a neighbour's."""
        st = self._state
        best = None
        best_d = math.inf
        for cu, cv, _ in _find_dots(roi, cuts, self._settings):
            cu += x0
            cv += y0
            d = math.hypot(cu - st.u[i], cv - st.v[i])
            if d >= best_d or any(math.hypot(cu - st.u[j], cv - st.v[j]) < d for j in neighbours):
                continue  # farther, or nearer another marker (found, or where it was lost): its dot
            best, best_d = (cu, cv), d
        return best

    def _search(
        self, frame: np.ndarray, i: int, nu: list[float], nv: list[float], nfound: list[bool]
    ) -> tuple[tuple[float, float], tuple[float, float]] | None:
        """Look for lost marker ``i`` in the wide window; return (where found, where predicted).

        Searched around where this frame's found markers put it (``_from_neighbours``),
        then around its own extrapolated position if that is elsewhere; a dot farther
        from the guess than half the markers' spacing would be a neighbour's.
        """
        s = self._settings
        st = self._state
        if st.hinted[i]:  # a model's prediction (hint) beats interpolating the neighbours
            # It is within a few px: a self-window there is enough (and as cheap as tracking).
            st.hinted[i] = False
            reach = min(s.window_px / 2, 0.5 * _spacing(nu, nv, nfound))
            hit = self._search_at(frame, st.u[i], st.v[i], reach, nu, nv, nfound, s.window_px)
            return None if hit is None else (hit, (st.u[i], st.v[i]))
        guesses = []
        by_neighbours = _from_neighbours(i, nu, nv, nfound)
        if by_neighbours is not None:
            guesses.append(by_neighbours)
        by_velocity = self._state.predicted(i)
        if not guesses or math.dist(by_velocity, guesses[0]) > s.search_px / 4:
            guesses.append(by_velocity)
        reach = min(s.search_px / 2, 0.5 * _spacing(nu, nv, nfound))
        for pu, pv in guesses:
            hit = self._search_at(frame, pu, pv, reach, nu, nv, nfound)
            if hit is not None:
                return hit, (pu, pv)
        return None

    def _search_at(
        self,
        frame: np.ndarray,
        pu: float,
        pv: float,
        reach: float,
        nu: list[float],
        nv: list[float],
        nfound: list[bool],
        size: int | None = None,
    ) -> tuple[float, float] | None:
        """The dot nearest (pu, pv), within ``reach`` px, in the ``size`` window there (default
        ``search_px``), and not another found marker's."""
        s = self._settings
        size = s.search_px if size is None else size
        rows, cols = frame.shape
        x0 = math.floor(pu + 0.5) - size // 2
        y0 = math.floor(pv + 0.5) - size // 2
        x1 = min(x0 + size, cols)
        y1 = min(y0 + size, rows)
        x0 = max(x0, 0)
        y0 = max(y0, 0)
        if x1 - x0 < 3 or y1 - y0 < 3:
            return None
        roi = frame[y0:y1, x0:x1]
        if s.threshold is None:
            # The dark level at a self-window's pixel count, so the same dot is seen here.
            sub = (s.window_px + 1) // 2
            dark, bright = _sample_levels(roi, _rank(s.dark_percentile, sub * sub), s.bright_percentile)
            if bright - dark < s.min_contrast:
                return None
            cuts = _cuts(dark, bright)
        else:
            cuts = (s.threshold - 1,)
        taken = s.window_px / 2
        best = None
        best_d = math.inf
        for cu, cv, _ in _find_dots(roi, cuts, s):
            cu += x0
            cv += y0
            if any(nfound[j] and math.hypot(cu - nu[j], cv - nv[j]) < taken for j in range(len(nu))):
                continue  # another marker's dot
            d = math.hypot(cu - pu, cv - pv)
            if d < best_d and d <= reach:
                best, best_d = (cu, cv), d
        return best


_HIT_IN_ORDER, _HIT = 1, 2


@numba.njit(cache=True, boundscheck=False)
def _all_windows_hit(frame, u, v, win, k_dark, k_bright, min_contrast, min_area, max_area, stack, hits, coincide_px):
    """SelfWindowTracker.update's first two steps for M found markers at (u, v) (M,), when
    they go the usual way: no two windows overlap, each win×win window lies inside the frame,
    its dark and bright levels (ranks k_dark, k_bright of every other row and column, as the
    partition finds them) differ by min_contrast, and seeded_blob finds the dot. Then hits
    (M, 2) gets the centres and it returns _HIT_IN_ORDER when _in_order(coincide_px) holds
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


def _spacing(u: list[float], v: list[float], found: list[bool]) -> float:
    """Smallest image distance per marker-index step between found markers (inf if < 2)."""
    idx = [j for j in range(len(u)) if found[j]]
    return min(
        (math.hypot(u[b] - u[a], v[b] - v[a]) / (b - a) for a, b in zip(idx, idx[1:])),
        default=math.inf,
    )


def _from_neighbours(i: int, u: list[float], v: list[float], found: list[bool]) -> tuple[float, float] | None:
    """Where marker ``i`` should be, given the found ones: the markers are printed at equal
    intervals, so interpolate (or extrapolate) their positions in the marker index, through
    the 3 found markers nearest in index (a parabola) or 2 (a line). None with fewer."""
    near = sorted((j for j in range(len(u)) if found[j] and j != i), key=lambda j: abs(j - i))[:3]
    if len(near) < 2:
        return None
    pu = pv = 0.0
    for j in near:
        weight = 1.0
        for k in near:
            if k != j:
                weight *= (i - k) / (j - k)
        pu += weight * u[j]
        pv += weight * v[j]
    return pu, pv


class ConnectedComponentsTracker:
    """Baseline tracker: full-frame dot detection every frame, matched by nearest neighbour.

    Same interface and order rules as ``SelfWindowTracker``; each frame costs a whole
    frame's thresholds and connected-component labelling (≈3 ms instead of ≈40 µs).
    Detections are assigned greedily, closest pair first, to the markers' last
    positions (predicted ones for lost markers), within ``search_px / 2`` pixels.

    Parameters
    ----------
    initial_uv : (M, 2) float64
        Starting positions in pixels ``(u, v)``, ordered along the edge.
    settings : TrackerSettings
    """

    def __init__(self, initial_uv: object, settings: TrackerSettings = TrackerSettings()) -> None:
        self._state = _MarkerState(initial_uv, settings)
        self._settings = settings

    @property
    def settings(self) -> TrackerSettings:
        return self._settings

    def update(self, frame: np.ndarray) -> TrackResult:
        """Detect dots in the whole frame and match them to the markers (see ``SelfWindowTracker.update``)."""
        frame = check_frame(frame, self._settings.frame_shape)
        st = self._state
        m = st.count
        nu, nv = list(st.u), list(st.v)
        nfound = [False] * m
        jump = [0.0] * m
        centres = _detect(frame, self._settings)
        if len(centres):
            prev = np.array([(st.u[i], st.v[i]) if st.found[i] else st.predicted(i) for i in range(m)])
            dist = np.linalg.norm(prev[:, None, :] - centres[None, :, :], axis=2)
            gate = self._settings.search_px / 2
            used = set()
            for flat in np.argsort(dist, axis=None):
                i, k = divmod(int(flat), len(centres))
                if dist[i, k] > gate:
                    break
                if nfound[i] or k in used:
                    continue
                nfound[i] = True
                used.add(k)
                nu[i], nv[i] = float(centres[k, 0]), float(centres[k, 1])
                jump[i] = float(dist[i, k])
        return st.finish(nu, nv, nfound, jump)
