"""One browser tab's 3D scene: the sheet coloured by curvature, the hand, the camera, the
markers and their spline, creases, a slipped pad and a label with the phase and the shape.

`SceneView` owns its handles in a client's scene (viser's per-client API); `build(setup)`
lays out a trial's scene, `show(frame)` moves it to a DisplayFrame. Assigning a handle's
property is viser's update: only that property goes over the wire.
"""

from __future__ import annotations

import numpy as np
import viser

from paperviz.view.display import DisplayFrame, SceneSetup
from paperviz.view.sheet import BAND_COLORS

FINGER_COLOR = (90, 90, 100)
PAD_COLOR = (250, 200, 60)
SLIPPED_COLOR = (230, 30, 30)
FOUND_COLOR = (40, 200, 60)
LOST_COLOR = (230, 40, 30)
SPLINE_COLOR = (40, 110, 255)
CREASE_COLOR = (200, 0, 0)
NO_FACES = np.zeros((1, 3), dtype=np.uint32)


def _box(width: float, depth: float, thickness: float) -> tuple[np.ndarray, np.ndarray]:
    """A pad's sponge in its frame: columns (depth, width, normal), the body behind the face."""
    x, y = depth / 2, width / 2
    v = np.array([[sx * x, sy * y, z] for z in (-thickness, 0.0) for sx in (-1, 1) for sy in (-1, 1)], dtype=np.float32)
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], dtype=np.uint32)
    return v, f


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
        self.title = title
        self.camera_scale = camera_scale
        self._handles: list = []
        self.setup: SceneSetup | None = None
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

    def note(self, text: str) -> None:
        """A label where the sheet would be (for a view with nothing to draw)."""
        self._handles.append(self.scene.add_label(f"{self.root}/note", text, position=(0.0, 0.0, 0.05),
                                                  anchor="bottom-center"))

    def build(self, setup: SceneSetup, first: DisplayFrame | None = None) -> None:
        """Lay out the scene of a trial (its sheet, fingers and camera)."""
        self.clear()
        s = self.scene
        nx, ny = setup.grid
        q = np.zeros((nx * ny, 3), dtype=np.float32)
        self.bands = [s.add_mesh_simple(f"{self.root}/sheet/band{i}", q, NO_FACES, color=c, side="double", flat_shading=False,
                                        cast_shadow=False, receive_shadow=False, visible=False)
                      for i, c in enumerate(BAND_COLORS)]
        self._faces = [NO_FACES] * len(self.bands)
        n = len(setup.finger_names)
        self.links = s.add_line_segments(f"{self.root}/hand/links", np.zeros((2 * n, 2, 3), dtype=np.float32), FINGER_COLOR,
                                         thickness=0.006)
        verts, faces = _box(*setup.pad_size_m)
        self.pads = s.add_batched_meshes_simple(
            f"{self.root}/hand/pads", verts, faces, np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)), np.zeros((n, 3)),
            batched_colors=np.tile(PAD_COLOR, (n, 1)).astype(np.uint8), cast_shadow=False, receive_shadow=False)
        self.markers = s.add_point_cloud(f"{self.root}/vision/markers", np.zeros((1, 3), dtype=np.float32), FOUND_COLOR,
                                         point_size=0.009, point_shape="circle", precision="float32")
        self.splines: dict[str, viser.SplineCatmullRomHandle] = {}
        size = max(setup.sheet_size_m)
        self.camera = s.add_camera_frustum(f"{self.root}/camera", fov=setup.camera_fov_rad, aspect=setup.camera_aspect,
                                           scale=self.camera_scale * size, thickness=0.003, color=(60, 60, 70),
                                           wxyz=setup.camera_wxyz, position=setup.camera_position)
        self.camera_label = s.add_label(f"{self.root}/camera/label", "camera (500 fps)", position=setup.camera_position,
                                        anchor="bottom-center")
        self.label = s.add_label(f"{self.root}/label", "", position=(0.0, 0.0, 0.6 * size), anchor="bottom-center",
                                 font_screen_scale=1.4)
        self.creases = None
        self._crease_count = 0
        self._slipped: tuple[str, ...] = ()
        self._handles = [*self.bands, self.links, self.pads, self.markers, self.camera, self.camera_label, self.label]
        self.setup = setup  # last: show() draws only a scene that is all there
        if first is not None:
            self.show(first)

    def show(self, f: DisplayFrame) -> None:
        """Move the scene to a display frame."""
        if self.setup is None:
            return
        s = self.scene
        for i, (band, faces) in enumerate(zip(self.bands, f.band_faces)):
            if len(faces):
                band.vertices = f.particle_q
                if not np.array_equal(faces, self._faces[i]):  # a band's triangles change slowly
                    band.faces = faces
                    self._faces[i] = faces
                if not band.visible:
                    band.visible = True
            elif band.visible:
                band.visible = False
        names = self.setup.finger_names
        if len(f.fingers) == len(names):
            self.links.points = np.concatenate([f.fingers[:, 0:2], f.fingers[:, 1:3]]).astype(np.float32)
        elif self.links.visible:
            self.links.visible = False  # a recording keeps the pads' poses, not the links
        if all(n in f.pads for n in names):
            self.pads.batched_wxyzs = np.array([f.pads[n][0] for n in names], dtype=np.float32)
            self.pads.batched_positions = np.array([f.pads[n][1] for n in names], dtype=np.float32)
        if f.slipped != self._slipped:
            self._slipped = f.slipped
            self.pads.batched_colors = np.array([SLIPPED_COLOR if n.startswith(tuple(f.slipped)) else PAD_COLOR
                                                 for n in names], dtype=np.uint8)
        self.markers.points = f.markers
        colors = np.where(f.marker_found[:, None], FOUND_COLOR, LOST_COLOR).astype(np.uint8)
        if colors.shape != self.markers.colors.shape or not np.array_equal(colors, self.markers.colors):
            self.markers.colors = colors
        self._show_splines(f)
        if len(f.creases) != self._crease_count:
            if self.creases is not None:
                self.creases.remove()
                self._handles.remove(self.creases)
            self.creases = s.add_line_segments(f"{self.root}/sheet/creases", f.creases, CREASE_COLOR, thickness=0.004)
            self._handles.append(self.creases)
            self._crease_count = len(f.creases)
        elif self.creases is not None:
            self.creases.points = f.creases
        seen = f" (the camera sees {f.seen_shape})" if f.seen_shape and f.seen_shape != f.shape else ""
        text = f"{self.title}shape {f.shape}{seen} · {f.phase}" + (" · CREASED" if len(f.creases) else "") + (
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
