"""Cold starts: the dots found anywhere in a whole frame, without a last position to start from."""

from __future__ import annotations

from numbers import Integral

import numpy as np

from paperviz.errors import InvalidParameter
from paperviz.vision.tracking.detect import detect
from paperviz.vision.tracking.order import order_along_line
from paperviz.vision.tracking.settings import TrackerSettings, check_frame


def acquire(frame: np.ndarray, count: int, settings: TrackerSettings = TrackerSettings()) -> np.ndarray:
    """Find ``count`` dots anywhere in the frame (a cold start; ≈3 ms, not per frame).

    Thresholds the whole frame (``settings.threshold``, or Otsu's and a lower one, see
    ``detect._find_dots``), labels connected components and keeps the ``count`` most dot-like ones (see ``detect``;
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
    centres = detect(frame, settings)
    if len(centres) < count:
        return np.full((count, 2), np.nan)
    return centres[:count][order_along_line(centres[:count])]


def acquire_edges(frame: np.ndarray, counts: list[int], last_seen: list[np.ndarray],
                  settings: TrackerSettings = TrackerSettings()) -> list[np.ndarray] | None:
    """Each edge's (count, 2) dot centres found anywhere in the frame, or None when not all
    are there; counts: each edge's number of dots; last_seen: each edge's (count, 2) last
    known dots, which say whose a dot is and which way along the edge they run."""
    uv = acquire(frame, sum(counts), settings)
    if np.isnan(uv).any():
        return None
    if len(counts) > 1:  # which dot is whose: the assignment nearest the last known positions
        from scipy.optimize import linear_sum_assignment  # only several edges need it

        known = np.vstack(last_seen)
        rows, cols = linear_sum_assignment(np.linalg.norm(known[:, None, :] - uv[None, :, :], axis=2))
        uv = uv[cols[np.argsort(rows)]]
    out, at = [], 0
    for seen, n in zip(last_seen, counts):
        dots = uv[at:at + n]
        out.append(dots[order_along_line(dots, seen[-1] - seen[0])])  # the way the known dots run
        at += n
    return out
