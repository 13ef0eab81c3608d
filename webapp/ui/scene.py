"""One browser tab's 3D scene: the sheet coloured by curvature, the hand, the camera, the
markers and their spline, creases, a slipped pad and a label with the phase and the shape.

`SceneView` owns its handles in a client's scene (viser's per-client API); `build(setup)`
lays out a trial's scene, `show(frame)` moves it to a DisplayFrame, `frame(client)` points
the 3D view at the sheet (the box its operation's `Sweep` moves it in). Assigning a handle's
property is viser's update: only that property goes over the wire.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import viser

from paperviz.view.display import DisplayFrame, SceneSetup
from paperviz.view.sheet import BAND_COLORS
from paperviz.view.story import camera_sees
from webapp.ui.hand import HandDrawing
from webapp.ui.page import frame_view

FOUND_COLOR = (40, 200, 60)
LOST_COLOR = (230, 40, 30)
SPLINE_COLOR = (40, 110, 255)
CREASE_COLOR = (20, 20, 20)  # ink: a colour the curvature bands never take
CREASE_THICKNESS_PX = 5.0
CREASE_LIFT_M = 0.0015
CAMERA_COLOR = (90, 40, 130)
CAMERA_THICKNESS_PX = 2.5
# Toon shading: a few steps of light, no specular sheen, so a band keeps the colour of its key
# (a standard material's highlight turns a flat sheet seen from above white).
SHEET_MATERIAL = "toon5"
NO_VERTICES = np.zeros((3, 3), dtype=np.float32)
NO_FACES = np.zeros((1, 3), dtype=np.uint32)


@dataclass(frozen=True)
class Sweep:
    """Where an operation's sheet and hand go, and where to watch them from: the sheet starts
    flat, centred on the origin; beyond_low / beyond_high: how far past that flat box (x, y, z)
    they reach on the low and high side, in the sheet's shorter side's lengths (read off the
    A4 trials, with the label above them); view: the direction (x, y, z) from the sheet to the
    3D view's camera."""

    beyond_low: tuple[float, float, float]
    beyond_high: tuple[float, float, float]
    view: tuple[float, float, float]


# One-handed: the hand grips the −y edge and swings the free end down and up; seen from the
# free end's side, the hand behind the sheet. Two-handed: the sheet arches between the hands
# (x ends); seen from the front. Both views stay ≥ 45° from the vision camera's direction, so
# the 3D view's camera never sits beside its frustum (a frustum cut by the view's near plane).
SWEEPS = {
    "one-handed": Sweep(beyond_low=(0.0, 0.35, 1.05), beyond_high=(0.0, 0.0, 0.55), view=(0.35, 0.75, 0.55)),
    "two-handed": Sweep(beyond_low=(0.0, 0.0, 0.4), beyond_high=(0.0, 0.0, 0.8), view=(0.45, -0.8, 0.4)),
}


@dataclass(frozen=True)
class Framing:
    """The box (m, world frame) the 3D view frames, and the direction it is seen from."""

    low: tuple[float, float, float]
    high: tuple[float, float, float]
    view: tuple[float, float, float]


def framing_of(setup: SceneSetup, offset: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Framing:
    """The box a trial's sheet moves in (its operation's Sweep), shifted by offset (m)."""
    sweep = SWEEPS[setup.config["scenario"]]
    sx, sy = setup.sheet_size_m
    short = min(sx, sy)
    low = np.array([-sx / 2, -sy / 2, 0.0]) - short * np.asarray(sweep.beyond_low) + offset
    high = np.array([sx / 2, sy / 2, 0.0]) + short * np.asarray(sweep.beyond_high) + offset
    return Framing(tuple(low.tolist()), tuple(high.tolist()), sweep.view)


def _both_sides(f: DisplayFrame) -> np.ndarray:
    """(2K, 2, 3) float32: each crease lifted off the sheet on its top and its bottom side, so
    the sheet's own surface never hides half of the line."""
    lift = CREASE_LIFT_M * f.crease_normals[:, None, :]
    return np.concatenate([f.creases + lift, f.creases - lift]).astype(np.float32)


class SceneView:
    """The 3D scene of one client: build() once per trial, show() every display frame (the
    caller keeps the two from running at once: each page draws under a lock of its own)."""

    def __init__(self, scene: viser.SceneApi, root: str = "", offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 title: str = "", floor: bool = True, camera_scale: float = 0.25) -> None:
        """root: the scene-tree node everything hangs from ("" for the top), placed at offset
        (m), so two views can stand side by side; title: put before the label's text;
        camera_scale: the camera frustum's size relative to the sheet."""
        self.scene = scene
        self.root = root
        self.offset = offset
        self.title = title
        self.camera_scale = camera_scale
        self._handles: list = []
        self.setup: SceneSetup | None = None
        self.framing: Framing | None = None  # of the trial built, in the world frame
        self._framed: Framing | None = None
        self._aimed: tuple[tuple[int, int], tuple[float, float, float]] | None = None  # canvas size, camera position
        self._following_canvas = False
        scene.set_up_direction("+z")
        if root:
            scene.add_frame(root, show_axes=False, position=offset)
        if floor:
            scene.add_grid("/floor", width=1.4, height=1.0, cell_size=0.05, position=(0.0, 0.0, -0.35),
                           cell_color=(210, 210, 215), section_color=(170, 170, 180))

    def clear(self) -> None:
        for h in self._handles:
            h.remove()
        self._handles = []
        self.setup = None
        self.framing = None

    def note(self, text: str) -> None:
        """A label where the sheet would be (for a view with nothing to draw)."""
        self._handles.append(self.scene.add_label(f"{self.root}/note", text, position=(0.0, 0.0, 0.05),
                                                  anchor="bottom-center"))

    def build(self, setup: SceneSetup, first: DisplayFrame | None = None) -> None:
        """Lay out the scene of a trial (its sheet, hand and camera)."""
        self.clear()
        s = self.scene
        self.bands = [s.add_mesh_simple(f"{self.root}/sheet/band{i}", NO_VERTICES, NO_FACES, color=c, side="double",
                                        material=SHEET_MATERIAL, flat_shading=False, cast_shadow=False,
                                        receive_shadow=False, visible=False)
                      for i, c in enumerate(BAND_COLORS)]
        self.hand = HandDrawing(s, self.root, setup)
        self.markers = s.add_point_cloud(f"{self.root}/vision/markers", np.zeros((1, 3), dtype=np.float32), FOUND_COLOR,
                                         point_size=0.009, point_shape="circle", precision="float32")
        self.splines: dict[str, viser.SplineCatmullRomHandle] = {}
        size = max(setup.sheet_size_m)
        self.framing = framing_of(setup, offset=self.offset)
        # The vision camera as a frustum, in a colour of its own (not the creases' ink); no
        # label of its own floats beside it: the page's legend and colour bar name it.
        self.camera = s.add_camera_frustum(f"{self.root}/camera", fov=setup.camera_fov_rad, aspect=setup.camera_aspect,
                                           scale=self.camera_scale * size, thickness=CAMERA_THICKNESS_PX,
                                           thickness_units="screen", color=CAMERA_COLOR, wxyz=setup.camera_wxyz,
                                           position=setup.camera_position)
        top = self.framing.high[2] - self.offset[2]  # the label above all the trial's motion
        self.label = s.add_label(f"{self.root}/label", "", position=(0.0, 0.0, top),
                                 anchor="bottom-center", font_screen_scale=1.4)
        self.creases = None
        self._crease_count = 0
        self._handles = [*self.bands, *self.hand.handles, self.markers, self.camera, self.label]
        self.setup = setup  # last: show() draws only a scene that is all there
        if first is not None:
            self.show(first)

    def frame(self, client: viser.ClientHandle, again: bool = False) -> None:
        """Point the client's 3D view at this trial's sheet: when the framing differs from the
        one last set (another operation or paper: a viewer's own camera is left alone
        otherwise), or again (the page's reset-view button)."""
        if self.framing is None or (self.framing == self._framed and not again):
            return
        self._framed = self.framing
        self._aim(client)
        if not self._following_canvas:
            self._following_canvas = True
            client.camera.on_update(lambda _camera: self._canvas_changed(client))

    def _aim(self, client: viser.ClientHandle) -> None:
        size = (client.camera.image_width, client.camera.image_height)
        self._aimed = (size, frame_view(client, self.framing.low, self.framing.high, self.framing.view))

    def _canvas_changed(self, client: viser.ClientHandle) -> None:
        """The browser said its camera: when its canvas changed shape (the page docked its side
        panels after the first framing, a window resized) while the view is still where frame()
        put it, frame again for the new shape; a view the person moved is left alone."""
        aimed, framing = self._aimed, self.framing
        if aimed is None or framing is None or framing != self._framed:
            return
        size, position = aimed
        camera = client.camera
        if (camera.image_width, camera.image_height) != size and np.allclose(camera.position, position, atol=1e-4):
            self._aim(client)

    def show(self, f: DisplayFrame) -> None:
        """Move the scene to a display frame."""
        if self.setup is None:
            return
        s = self.scene
        for band, (vertices, faces) in zip(self.bands, f.sheet_bands):
            if len(faces):  # both go in the same window (the page draws a frame atomically)
                band.vertices = vertices
                band.faces = faces
                if not band.visible:
                    band.visible = True
            elif band.visible:
                band.visible = False
        self.hand.show(f)  # a recording keeps the pads' poses only: the rest of the hand is hidden
        self.markers.points = f.markers
        colors = np.where(f.marker_found[:, None], FOUND_COLOR, LOST_COLOR).astype(np.uint8)
        if colors.shape != self.markers.colors.shape or not np.array_equal(colors, self.markers.colors):
            self.markers.colors = colors
        self._show_splines(f)
        if len(f.creases) != self._crease_count:
            if self.creases is not None:
                self.creases.remove()
                self._handles = [h for h in self._handles if h is not self.creases]
            self.creases = s.add_line_segments(f"{self.root}/sheet/creases", _both_sides(f), CREASE_COLOR,
                                               thickness=CREASE_THICKNESS_PX, thickness_units="screen")
            self._handles.append(self.creases)
            self._crease_count = len(f.creases)
        elif self.creases is not None:
            self.creases.points = _both_sides(f)
        sees = camera_sees(f.seen_shape, tuple(dict.fromkeys(f.marker_edge))) if f.seen_shape != f.shape else None
        seen = f" (camera: {sees})" if sees else ""
        if f.phase in self.setup.setup_phases:  # the flat sheet being taken: not yet a shape of the trial
            text = f"{self.title}set-up: the hand takes the flat sheet · {f.phase}"
        else:
            text = f"{self.title}shape {f.shape}{seen} · {f.phase}"
        text += (" · CREASED" if len(f.creases) else "") + (" · CREASED" if len(f.creases) else "") + (
            " · SLIPPED" if f.slipped else "")
        if text != self.label.text:
            self.label.text = text

    def _show_splines(self, f: DisplayFrame) -> None:
        edges = np.asarray(f.marker_edge)
        for edge in dict.fromkeys(f.marker_edge):
            pts = f.markers[edges == edge]
            seen = bool(f.marker_found[edges == edge].all())
            h = self.splines.get(edge)
            if h is None:
                h = self.scene.add_spline_catmull_rom(f"{self.root}/vision/spline/{edge}", pts, thickness=0.003,
                                                      color=SPLINE_COLOR)
                self.splines[edge] = h
                self._handles.append(h)
            else:
                h.points = pts
            h.visible = seen
