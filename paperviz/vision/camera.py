"""A pinhole camera as data: intrinsics (pixels), a pose (world → camera) and named presets.

Conventions (OpenCV): camera axes x right, y down, z forward along the optical axis; pixel
coordinates u right, v down, with the *centre* of pixel (row r, column c) at (u, v) = (c, r),
so a centroid computed over pixel indices (cv2.moments, connectedComponentsWithStats) is
directly comparable with `Camera.project`. World frame: z up, the flat sheet in x–y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from paperviz.errors import InvalidParameter


def _finite(name: str, value: object) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidParameter(name, value, "a finite number")
    if not math.isfinite(float(value)):
        raise InvalidParameter(name, value, "a finite number")
    return float(value)


def _size(name: str, value: object) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not 1 <= value <= 16384:
        raise InvalidParameter(name, value, "an integer number of pixels from 1 to 16384")
    return int(value)


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of a frame of width × height pixels.

    fx, fy: focal lengths (pixels); cx, cy: principal point (pixels, u right, v down, pixel
    centres at integers: the geometric image centre is ((width − 1)/2, (height − 1)/2)).
    The defaults are the seed paper's 800 × 600 sensor with a 50° horizontal field of view.
    """

    width: int = 800
    height: int = 600
    fx: float = 857.8028  # 400 / tan(25°)
    fy: float = 857.8028
    cx: float = 399.5
    cy: float = 299.5

    def __post_init__(self) -> None:
        _size("width", self.width)
        _size("height", self.height)
        for name in ("fx", "fy"):
            if _finite(name, getattr(self, name)) <= 0.0:
                raise InvalidParameter(name, getattr(self, name), "a finite focal length > 0 pixels")
        for name in ("cx", "cy"):
            _finite(name, getattr(self, name))

    @classmethod
    def from_fov(cls, hfov_deg: float, width: int = 800, height: int = 600) -> "Intrinsics":
        """Square pixels, principal point at the image centre, horizontal field of view hfov_deg (°)."""
        hfov = _finite("hfov_deg", hfov_deg)
        if not 0.0 < hfov < 180.0:
            raise InvalidParameter("hfov_deg", hfov_deg, "a field of view between 0 and 180 degrees")
        w, h = _size("width", width), _size("height", height)
        f = 0.5 * w / math.tan(math.radians(0.5 * hfov))
        return cls(width=w, height=h, fx=f, fy=f, cx=0.5 * (w - 1), cy=0.5 * (h - 1))

    @property
    def matrix(self) -> np.ndarray:
        """(3, 3) float64 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def hfov_deg(self) -> float:
        """Horizontal field of view (°)."""
        return math.degrees(2.0 * math.atan(0.5 * self.width / self.fx))


def _vector3(name: str, value: object) -> np.ndarray:
    try:
        v = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        v = None
    if v is None or v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InvalidParameter(name, value, "a finite 3-vector (m)")
    return v


@dataclass(frozen=True, eq=False)
class CameraPose:
    """Where the camera is and where it looks.

    position: (3,) float64, the optical centre in world coordinates (m).
    rotation: (3, 3) float64 world → camera; its rows are the camera axes x (right), y (down)
        and z (forward, the optical axis) in world coordinates, so p_cam = R · (p − position).
    Both are stored as read-only copies.
    """

    position: np.ndarray
    rotation: np.ndarray

    def __post_init__(self) -> None:
        p = _vector3("position", self.position)
        r = np.array(self.rotation, dtype=np.float64)
        if r.shape != (3, 3) or not np.all(np.isfinite(r)):
            raise InvalidParameter("rotation", self.rotation, "a finite (3, 3) rotation matrix")
        if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0.0:
            raise InvalidParameter("rotation", self.rotation, "a proper rotation (orthonormal rows, det +1)")
        p.setflags(write=False)
        r.setflags(write=False)
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "rotation", r)

    @classmethod
    def look_at(cls, eye, target, up=(0.0, 0.0, 1.0)) -> "CameraPose":
        """A camera at eye (3,) m looking at target (3,) m, with world `up` pointing up in the image."""
        e = _vector3("eye", eye)
        forward = _vector3("target", target) - e
        up_v = _vector3("up", up)
        n = np.linalg.norm(forward)
        if n < 1e-9:
            raise InvalidParameter("target", target, "a point away from the eye")
        z = forward / n
        x = np.cross(z, up_v)  # right = forward × up (image v grows downward)
        if np.linalg.norm(x) < 1e-9 * max(np.linalg.norm(up_v), 1e-300):
            raise InvalidParameter("up", up, "a direction not parallel to the line of sight")
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        return cls(e, np.stack([x, y, z]))

    @property
    def optical_axis(self) -> np.ndarray:
        """(3,) unit vector: the viewing direction in world coordinates."""
        return self.rotation[2].copy()


@dataclass(frozen=True, eq=False)
class Camera:
    """A pinhole camera: intrinsics, pose and an optional name."""

    intrinsics: Intrinsics
    pose: CameraPose
    name: str = ""

    @property
    def frame_shape(self) -> tuple[int, int]:
        """(height, width) of its frames, as numpy arrays are shaped."""
        return (self.intrinsics.height, self.intrinsics.width)

    @property
    def eye(self) -> np.ndarray:
        """(3,) optical centre in world coordinates (m)."""
        return self.pose.position

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world points (m) → (N, 3) camera coordinates (m; x right, y down, z forward)."""
        p = np.asarray(points, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 3:
            raise InvalidParameter("points", p.shape, "an (N, 3) array of world points (m)")
        return (p - self.pose.position) @ self.pose.rotation.T

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project world points into the image.

        points: (N, 3) float64 world coordinates (m).
        Returns uv: (N, 2) float64 pixels (u right, v down; NaN for points at or behind the
        camera) and depth: (N,) float64, the distance along the optical axis (m).
        """
        pc = self.to_camera(points)
        depth = pc[:, 2].copy()
        k = self.intrinsics
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = np.stack([k.fx * pc[:, 0] / depth + k.cx, k.fy * pc[:, 1] / depth + k.cy], axis=1)
        uv[depth <= 0.0] = np.nan
        return uv, depth

    def inside(self, uv: np.ndarray, margin_px: float = 0.0) -> np.ndarray:
        """(N,) bool: which image points (N, 2) lie at least margin_px inside the frame."""
        uv = np.asarray(uv, dtype=np.float64)
        k = self.intrinsics
        with np.errstate(invalid="ignore"):
            return (
                (uv[:, 0] >= margin_px - 0.5)
                & (uv[:, 0] <= k.width - 0.5 - margin_px)
                & (uv[:, 1] >= margin_px - 0.5)
                & (uv[:, 1] <= k.height - 0.5 - margin_px)
            )


@dataclass(frozen=True)
class CameraSetup:
    """A camera preset as data: where it stands (m), what it looks at (m) and its hfov (°)."""

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    hfov_deg: float
    note: str = ""

    def camera(self, name: str = "") -> Camera:
        return Camera(Intrinsics.from_fov(self.hfov_deg), CameraPose.look_at(self.eye, self.target), name)


# Chosen by running the scripted scenarios (paperviz.control.scripted, paper-sim sheet, seeds
# 0–3) and checking every tracked marker of vision.markers.MARKER_PRESETS at every step:
#
# two-handed  ≥ 73 px inside the frame, pairs ≥ 29.6 px apart (the far β dots in the D sag),
#             every dot's printed side facing the camera (cos ≥ 0.17) at every step.
# one-handed  ≥ 55 px inside the frame, pairs ≥ 58 px apart; in swing-fast 1 % of dot-frames
#             face away (the free end whips over at the bottom of the fast swing, turning its
#             printed side through more than 180°: no single camera sees it all).
#
# The first guesses were lower (two-handed eye (0.12, −0.42, 0.22) → (0.02, 0, −0.03), 50°;
# one-handed a pure side view from (0.55, −0.05, 0.02)): the first put the far β dots 7 px
# apart in D and turned the dots on the steep ends of the A arch away from the camera; the
# second saw the hanging sheet edge-on, its dots at a grazing 0–7°.
CAMERA_SETUPS: dict[str, CameraSetup] = {
    "two-handed": CameraSetup(
        eye=(-0.063, -0.198, 0.32),
        target=(0.007, -0.007, -0.005),
        hfov_deg=45.0,
        note="in front (−y), a little to −x and high (58° up, 20° round from the front, "
        "0.38 m away, the whole sheet in view): the α edge at y min and the β edge at x max "
        "are each seen about 20° off the plane they bend in, while the dots on the steep ends "
        "of the A arch and on the far, sagging end of β in D still face the camera",
    ),
    "one-handed": CameraSetup(
        eye=(0.392, 0.112, 0.193),
        target=(0.0, -0.032, -0.049),
        hfov_deg=55.0,
        note="from +x, a little in front (+y) and 30° up, 0.48 m away, the whole swing in "
        "view: 55° off the y–z plane the β edge at x max swings and bends in, and facing the "
        "printed side of the hanging sheet, which a pure side view from +x sees edge-on",
    ),
}

CAMERA_PRESETS: dict[str, Camera] = {name: s.camera(name) for name, s in CAMERA_SETUPS.items()}


def camera_preset(name: str) -> Camera:
    """The preset camera for an operation: "two-handed" or "one-handed"."""
    if name not in CAMERA_PRESETS:
        raise InvalidParameter("camera", name, "one of " + ", ".join(CAMERA_PRESETS))
    return CAMERA_PRESETS[name]
