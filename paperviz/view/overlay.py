"""The camera's view as a person should see it: the frame with what vision found drawn on it.

Found markers get a green ring, lost ones a red ring at their last position (in predictive
mode, a magenta ring where the sheet model puts a hidden one), the fitted spline of each
measured edge a blue line, and the image is scaled down for the
browser and JPEG-encoded.
"""

from __future__ import annotations

import cv2
import numpy as np

from paperviz.errors import InvalidParameter
from paperviz.vision.curvature import sample_spline
from paperviz.vision.pipeline import VisionResult

GREEN = (40, 200, 60)
RED = (230, 40, 30)
BLUE = (40, 110, 255)
AMBER = (250, 170, 20)
MAGENTA = (220, 40, 220)  # a hidden dot where the predictive mode put it


def camera_overlay(frame: np.ndarray, vision: VisionResult | None, scale: float = 0.5) -> np.ndarray:
    """(h, w, 3) uint8 RGB: frame (H, W) uint8 scaled by `scale`, markers and splines drawn."""
    if frame.ndim != 2 or frame.dtype != np.uint8:
        raise InvalidParameter("frame", f"{frame.dtype}{frame.shape}", "an (H, W) uint8 grey frame")
    if not 0.1 <= scale <= 1.0:
        raise InvalidParameter("scale", scale, "a scale from 0.1 to 1")
    h, w = frame.shape
    size = (max(1, int(round(w * scale))), max(1, int(round(h * scale))))
    small = frame if scale == 1.0 else cv2.resize(frame, size, interpolation=cv2.INTER_AREA)
    rgb = cv2.cvtColor(small, cv2.COLOR_GRAY2RGB)
    if vision is None:
        return rgb
    radius = max(3, int(round(9 * scale)))
    for edge in vision.edges:
        if edge.fit is not None and edge.fit.is_valid:
            line = np.round(sample_spline(edge.fit.points) * scale).astype(np.int32)
            cv2.polylines(rgb, [line.reshape(-1, 1, 2)], False, BLUE, 2, cv2.LINE_AA)
        predicted = edge.predicted if edge.predicted is not None else np.zeros(len(edge.track.found), bool)
        for (u, v), found, guessed in zip(edge.uv, edge.track.found, predicted):
            if np.isfinite(u) and np.isfinite(v):
                colour = GREEN if found else MAGENTA if guessed else RED
                cv2.circle(rgb, (int(round(u * scale)), int(round(v * scale))), radius, colour, 2, cv2.LINE_AA)
    if vision.triggers:  # the frame the trigger fired on gets an amber border
        cv2.rectangle(rgb, (1, 1), (rgb.shape[1] - 2, rgb.shape[0] - 2), AMBER, 3)
    return rgb


def encode_jpeg(rgb: np.ndarray, quality: int = 80) -> bytes:
    """JPEG bytes of an (h, w, 3) uint8 RGB image."""
    if not 1 <= quality <= 100:
        raise InvalidParameter("quality", quality, "an integer from 1 to 100")
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:  # pragma: no cover - OpenCV encodes any uint8 image
        raise InvalidParameter("rgb", rgb.shape, "an image OpenCV can encode")
    return buf.tobytes()
