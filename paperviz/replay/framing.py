"""Where the 3D view's camera stands to show given points whole, from a chosen angle, and
where a point of the screen is in the scene (to put a title at a screen position).

A perspective camera with a vertical field of view fov_y_rad and an aspect (width / height)
looks at the points' middle from elevation and azimuth (azimuth 0: from −y, the front of
the side-by-side replay; elevation: above the horizon), z up. It stands as close as lets
every point fall inside the picture less its margins (fractions of the width and height
kept free at each side: room for the titles), and the points are centred in what is left.
Nothing here knows of a browser: the page reads the view's fov, aspect and pixels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Margins:
    """Fractions of the picture kept free at each side."""

    left: float = 0.04
    right: float = 0.04
    top: float = 0.04
    bottom: float = 0.04


@dataclass(frozen=True)
class CameraPose:
    """position and look_at (m, world frame); fov_y_rad and aspect as framed."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    fov_y_rad: float
    aspect: float

    def _axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        forward = np.subtract(self.look_at, self.position)
        forward = forward / np.linalg.norm(forward)
        right = np.cross(forward, UP)
        right = right / np.linalg.norm(right)
        return right, np.cross(right, forward), forward

    def project(self, points: np.ndarray) -> np.ndarray:
        """points (N, 3) m → (N, 2) on the picture: x from −1 (left edge) to 1 (right), y from
        −1 (bottom) to 1 (top); beyond ±1 is out of the picture."""
        right, up, forward = self._axes()
        rel = np.asarray(points, dtype=np.float64).reshape(-1, 3) - np.asarray(self.position)
        depth = rel @ forward
        ty = math.tan(self.fov_y_rad / 2)
        return np.stack([(rel @ right) / (depth * ty * self.aspect), (rel @ up) / (depth * ty)], axis=1)

    def point_at(self, x: float, y: float) -> tuple[float, float, float]:
        """The scene point (m) seen at picture position (x, y) (as project's) at the depth of
        look_at."""
        right, up, forward = self._axes()
        depth = float(np.linalg.norm(np.subtract(self.look_at, self.position)))
        ty = math.tan(self.fov_y_rad / 2)
        p = np.asarray(self.position) + depth * (forward + x * ty * self.aspect * right + y * ty * up)
        return (float(p[0]), float(p[1]), float(p[2]))


def frame(points: np.ndarray, fov_y_rad: float, aspect: float, elevation_rad: float = math.radians(35.0),
          azimuth_rad: float = 0.0, margins: Margins = Margins()) -> CameraPose:
    """The camera pose that shows all points (N, 3) m inside the picture less margins,
    centred there, from elevation and azimuth (see the module docstring)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if not len(pts) or not np.isfinite(pts).all():
        raise ValueError("frame needs a finite (N, 3) array of at least one point")
    back = np.array([math.sin(azimuth_rad) * math.cos(elevation_rad), -math.cos(azimuth_rad) * math.cos(elevation_rad),
                     math.sin(elevation_rad)])  # from the middle toward the camera
    right = np.cross(-back, UP)
    right = right / np.linalg.norm(right)
    up = np.cross(right, -back)
    ty = math.tan(fov_y_rad / 2)
    tx = ty * aspect
    half_x = max(1e-3, 1.0 - margins.left - margins.right)  # the free region's half-size, in picture units
    half_y = max(1e-3, 1.0 - margins.top - margins.bottom)
    middle = (pts.min(axis=0) + pts.max(axis=0)) / 2
    for _ in range(3):  # centre the picture of the points (perspective moves it a little as the distance changes)
        rel = pts - middle
        x, y, toward = rel @ right, rel @ up, rel @ back
        distance = float(np.max(np.maximum(toward + np.abs(x) / (tx * half_x), toward + np.abs(y) / (ty * half_y))))
        depth = distance - toward
        px, py = x / (depth * tx), y / (depth * ty)
        shift = (px.max() + px.min()) / 2 * tx * distance * right + (py.max() + py.min()) / 2 * ty * distance * up
        middle = middle + shift
    rel = pts - middle
    x, y, toward = rel @ right, rel @ up, rel @ back
    distance = float(np.max(np.maximum(toward + np.abs(x) / (tx * half_x), toward + np.abs(y) / (ty * half_y))))
    # The free region's centre on the picture: look a little past the points to put them there.
    cx = (margins.left - margins.right)
    cy = (margins.bottom - margins.top)
    look_at = middle - cx * tx * distance * right - cy * ty * distance * up
    position = look_at + distance * back
    return CameraPose(tuple(float(v) for v in position), tuple(float(v) for v in look_at), fov_y_rad, aspect)
