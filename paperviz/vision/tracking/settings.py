"""What every tracker is given: its settings (sizes in pixels, grey levels) and checked frames.

Coordinates are image pixels ``(u, v)``: ``u`` = column (right), ``v`` = row (down),
with pixel centres at integer coordinates (OpenCV's convention).
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Integral

import numpy as np

from paperviz.errors import FrameError, InvalidParameter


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

