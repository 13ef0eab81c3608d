"""ROS 2 messages decoded by the bag reader → paperviz messages (foxglove and paperviz schemas).

Joint states, header stamps, camera frames (CompressedImage passed through when jpeg or
png, raw Image and other codecs re-encoded as png) and the grey frames the vision reads.
Image sizes are checked against paperviz.log.limits before any pixels are allocated.
"""

from __future__ import annotations

import base64
import math
import re

import cv2
import numpy as np

from paperviz.log.images import image_format, image_problem
from paperviz.log.limits import MAX_IMAGE_BYTES, MAX_IMAGE_PIXELS, size_text
from paperviz.log.messages import vision_edges
from paperviz.log.schema import time_of
from paperviz.vision.pipeline import VisionResult

JOINT_STATE = "sensor_msgs/msg/JointState"
COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"
IMAGE = "sensor_msgs/msg/Image"
JOINT_TYPES = (JOINT_STATE,)
IMAGE_TYPES = (COMPRESSED_IMAGE, IMAGE)

# sensor_msgs/Image encodings read here: (sample type, channels, conversion to OpenCV's order).
RAW_ENCODINGS: dict[str, tuple[type, int, int | None]] = {
    "mono8": (np.uint8, 1, None),
    "8UC1": (np.uint8, 1, None),
    "mono16": (np.uint16, 1, None),
    "16UC1": (np.uint16, 1, None),
    "bgr8": (np.uint8, 3, None),
    "8UC3": (np.uint8, 3, None),
    "rgb8": (np.uint8, 3, cv2.COLOR_RGB2BGR),
    "bgra8": (np.uint8, 4, None),
    "8UC4": (np.uint8, 4, None),
    "rgba8": (np.uint8, 4, cv2.COLOR_RGBA2BGRA),
}


def ros_stamp(message: object, log_time_ns: int) -> dict:
    """{sec, nsec} of the message's header stamp, or of the log time (ns) when it has none."""
    header = getattr(message, "header", None)
    stamp = getattr(header, "stamp", None)
    sec, nsec = getattr(stamp, "sec", 0), getattr(stamp, "nanosec", 0)
    if (sec > 0 or nsec > 0) and sec >= 0 and 0 <= nsec < 1_000_000_000:
        return {"sec": int(sec), "nsec": int(nsec)}
    return time_of(log_time_ns)


def joint_states(message: object, stamp: dict) -> dict:
    """foxglove.JointStates of a sensor_msgs/JointState.

    Position (rad or m), velocity and effort are ROS arrays that may be empty or shorter
    than the names; a joint gets only the values present, and none that are NaN or ±inf
    (ROS's "unknown").
    """
    values = {key: list(getattr(message, key, None) or []) for key in ("position", "velocity", "effort")}
    joints = []
    for i, name in enumerate(message.name):  # type: ignore[attr-defined]
        joint: dict = {"name": str(name)}
        for key, column in values.items():
            if i < len(column) and math.isfinite(column[i]):
                joint[key] = float(column[i])
        joints.append(joint)
    return {"timestamp": stamp, "joints": joints}


def raw_image(message: object) -> np.ndarray:
    """The pixels of a sensor_msgs/Image: (H, W) or (H, W, C) uint8/uint16, colour as BGR(A).

    Honours the row step (padding) and is_bigendian. Raises ValueError for an encoding not
    in RAW_ENCODINGS or data too short for height × step.
    """
    encoding = str(message.encoding)  # type: ignore[attr-defined]
    if encoding not in RAW_ENCODINGS:
        raise ValueError(f"image encoding {encoding!r} is not one of {', '.join(RAW_ENCODINGS)}")
    sample, channels, conversion = RAW_ENCODINGS[encoding]
    height, width, step = int(message.height), int(message.width), int(message.step)  # type: ignore[attr-defined]
    data = bytes(message.data)  # type: ignore[attr-defined]
    row_bytes = width * channels * np.dtype(sample).itemsize
    if height == 0 or width == 0:
        raise ValueError(f"an empty {width}×{height} image")
    decoded = width * height * channels * np.dtype(sample).itemsize
    if width * height > MAX_IMAGE_PIXELS or decoded > MAX_IMAGE_BYTES:
        raise ValueError(f"it declares a {width}×{height} {encoding} image ({size_text(decoded)}), beyond the limit "
                         f"of {MAX_IMAGE_PIXELS} pixels (MAX_IMAGE_PIXELS) or {size_text(MAX_IMAGE_BYTES)} "
                         f"(MAX_IMAGE_BYTES)")
    if step < row_bytes or len(data) < step * height:
        raise ValueError(f"{len(data)} bytes of data for a {width}×{height} {encoding} image with a row step of "
                         f"{step} bytes (needs {row_bytes} bytes a row, {step * height} in all)")
    rows = np.frombuffer(data, np.uint8, count=step * height).reshape(height, step)[:, :row_bytes]
    dtype = np.dtype(sample).newbyteorder(">" if message.is_bigendian else "<")  # type: ignore[attr-defined]
    pixels = np.ascontiguousarray(rows).view(dtype).astype(sample).reshape(height, width, channels)
    pixels = pixels[:, :, 0] if channels == 1 else pixels
    return cv2.cvtColor(pixels, conversion) if conversion is not None else pixels


def compressed_format(ros_format: str) -> str | None:
    """"jpeg" or "png" from a sensor_msgs/CompressedImage format string, None when unknown.

    "jpeg", "png", "rgb8; jpeg compressed bgr8", "bgr8; png compressed bgr8" name their
    codec (after the ';' when there is one); "compressedDepth" data has a header before the
    png, so it counts as unknown.
    """
    text = ros_format.lower()
    if "compresseddepth" in text:
        return None
    words = set(re.split(r"[^a-z0-9]+", text.split(";")[-1]))
    if words & {"jpeg", "jpg"}:
        return "jpeg"
    if "png" in words:
        return "png"
    return None


def decode_image(data: bytes) -> np.ndarray:
    """Compressed image bytes → (H, W) or (H, W, C) pixels as stored; ValueError if not an
    image, or if a jpeg or png header declares more than the limits allow (checked before
    OpenCV allocates the pixels)."""
    if image_format(data) is not None and (problem := image_problem(data)) is not None:
        raise ValueError(problem)
    pixels = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED) if data else None
    if pixels is None:
        raise ValueError(f"its {len(data)} bytes of data are not an image OpenCV can decode")
    return pixels


def png_bytes(pixels: np.ndarray) -> bytes:
    """(H, W) uint8/uint16 or (H, W, 3|4) uint8 BGR(A) pixels → PNG file bytes."""
    ok, buf = cv2.imencode(".png", pixels)
    if not ok:
        raise ValueError(f"pixels of shape {pixels.shape} and type {pixels.dtype} cannot be stored as png")
    return buf.tobytes()


def grey8(pixels: np.ndarray) -> np.ndarray:
    """(H, W) uint8 grey frame for the vision pipeline: colour by luminance, 16-bit by its high byte."""
    if pixels.ndim == 3:
        pixels = cv2.cvtColor(pixels, cv2.COLOR_BGRA2GRAY if pixels.shape[2] == 4 else cv2.COLOR_BGR2GRAY)
    if pixels.dtype == np.uint16:
        pixels = (pixels >> 8).astype(np.uint8)
    return np.ascontiguousarray(pixels)


def frame_of(ros_type: str, message: object, need_pixels: bool) -> tuple[str, bytes, np.ndarray | None]:
    """(format "jpeg"/"png", file bytes, pixels or None) of a CompressedImage or an Image.

    jpeg and png data pass through unchanged; raw images and other codecs become png.
    Pixels are decoded only when need_pixels (or to re-encode). Raises ValueError.
    """
    if ros_type == IMAGE:
        pixels = raw_image(message)
        return "png", png_bytes(pixels), pixels
    data = bytes(message.data)  # type: ignore[attr-defined]
    fmt = compressed_format(str(message.format))  # type: ignore[attr-defined]
    if fmt is None:
        pixels = decode_image(data)
        return "png", png_bytes(pixels), pixels
    if not need_pixels and (problem := image_problem(data)) is not None:  # passed through: its header checked still
        raise ValueError(problem)
    return fmt, data, decode_image(data) if need_pixels else None


def compressed_image(message: object, stamp: dict, fmt: str, data: bytes) -> dict:
    """foxglove.CompressedImage: timestamp, the header's frame_id, format and base64 data."""
    header = getattr(message, "header", None)
    return {"timestamp": stamp, "frame_id": str(getattr(header, "frame_id", "")), "format": fmt,
            "data": base64.b64encode(data).decode("ascii")}


def curvature_message(result: VisionResult) -> dict:
    """paperviz.EdgeCurvature of one processed frame (no true_bend: there is no ground truth)."""
    return {"edges": vision_edges(result)}


def _ros2_type(ros_type: str | None) -> str | None:
    """"sensor_msgs/JointState" (ROS 1 style) → "sensor_msgs/msg/JointState"."""
    if ros_type is None or ros_type.count("/") != 1:
        return ros_type
    package, name = ros_type.split("/")
    return f"{package}/msg/{name}"



def _stamp_ns(stamp: dict) -> int:
    return stamp["sec"] * 1_000_000_000 + stamp["nsec"]

