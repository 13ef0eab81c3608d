"""The replay's 3D view framed on both sides: the camera in front and above (not edge-on),
seen from where the live page looks at that operation (webapp/ui/scene.py's framing),
every sheet whole over its whole recording and centred below a band kept for the titles,
A's title at the left and B's a line below at the right just above the sheets, each growing
inward from the picture's edge so neither is cut (paperviz.replay.framing does the
geometry). The page frames again when what is open changes, when the view's size changes (the browser's first size is
the whole window, before the docked panels narrow it), and on its "Frame both sheets"
button (after one orbits away).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import viser

from paperviz.replay.framing import Margins, frame
from webapp.ui.scene import SceneView

# Without a built A: from the front, a little above the sheets' plane.
ELEVATION_RAD = math.radians(30.0)
TITLE_LINE_PX = 34  # one title line (screen-scaled label text)
EDGE_PX = 12  # kept free at the picture's edges
EMPTY_HALF_M = 0.2  # the room a side without a sheet (a robot's recording) is given: its note fits


@dataclass(frozen=True)
class Framed:
    """One side as framed: its view, where its root stands (m) and the box its sheet keeps
    to relative to the root ((2, 3) m), None without a sheet."""

    view: SceneView
    offset: tuple[float, float, float]
    bounds: np.ndarray | None


def _direction(sides: list[Framed]) -> tuple[float, float]:
    """(elevation, azimuth) rad to look from: where the live page looks at the first built
    side's operation (SceneView.framing: one hand from the front right, two from the front),
    else from the front, ELEVATION_RAD above."""
    built = next((s.view for s in sides if s.view.setup is not None and s.view.framing is not None), None)
    if built is None:
        return ELEVATION_RAD, 0.0
    x, y, z = built.framing.view
    return math.atan2(z, math.hypot(x, y)), math.atan2(x, -y)


def view_size(client: viser.ClientHandle) -> tuple[int, int]:
    """The 3D view's size in px as the browser last said it (it says it again when the view
    is resized: the docked panels, once laid out, narrow it)."""
    return int(client.camera.image_width or 0), int(client.camera.image_height or 0)


def frame_sides(client: viser.ClientHandle, sides: list[Framed]) -> None:
    """Point the client's camera at every side's box and put the titles in the band above
    (the first side's at the left, the next's a line below at the right), for the view's
    size now (view_size)."""
    cam = client.camera
    width, height = view_size(client)
    if width < 50 or height < 50:
        width, height = 800, 600  # no picture size said yet: a common one
    fov, aspect = float(cam.fov), width / height
    corners = []
    for s in sides:
        box = s.bounds if s.bounds is not None else np.array([[-EMPTY_HALF_M] * 3, [EMPTY_HALF_M] * 3])
        lo, hi = np.asarray(box[0]) + s.offset, np.asarray(box[1]) + s.offset
        corners.extend([x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2]))
    edge_x, edge_y = EDGE_PX / width, EDGE_PX / height
    band = (EDGE_PX + len(sides) * TITLE_LINE_PX) / height
    elevation, azimuth = _direction(sides)
    pose = frame(np.array(corners), fov, aspect, elevation, azimuth, Margins(edge_x, edge_x, band, edge_y))
    cam.up_direction = (0.0, 0.0, 1.0)
    cam.position = pose.position
    cam.look_at = pose.look_at
    top = float(pose.project(np.array(corners))[:, 1].max())  # the sheets' top on the picture
    line = 2 * TITLE_LINE_PX / height
    for k, s in enumerate(sides):
        if s.view.setup is None:  # nothing built: no title
            continue
        label = s.view.label
        left = k % 2 == 0
        x = -1 + 2 * edge_x if left else 1 - 2 * edge_x
        # Just above the sheets (a narrow view has room to spare above them), never above the band.
        y = min(1 - 2 * EDGE_PX / height - k * line, top + (len(sides) - k) * line)
        at = np.subtract(pose.point_at(x, y), s.offset)
        label.anchor = "top-left" if left else "top-right"
        label.position = tuple(float(v) for v in at)
