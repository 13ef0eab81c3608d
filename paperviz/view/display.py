"""Display frames: what a browser needs of a trial, a few dozen times a second.

A trial yields a frame every 2 ms of sim time; a browser redraws 30–60 times a second of
wall time. `DisplayFrames` takes every TrialFrame (add) and, when the page is due a redraw
(emit), gives a `DisplayFrame`: the latest sheet and hand in compact arrays, the 3D marker
positions, creases so far, the camera image with what vision found (when asked for), and
every plot sample and event since the previous emit, so plots and timelines miss nothing.
A DisplayFrame is plain numbers, arrays and bytes: it pickles small, to cross from a
simulation process to the web server. `DisplayFrameBuilder` is the one maker of them, for
a running trial here and for a recording played back (paperviz.replay.display).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from paperviz.hand.grasp import SPONGE_PAD
from paperviz.paper.shapes import top_normals
from paperviz.rotation import quaternion
from paperviz.sim.frames import TrialFrame
from paperviz.sim.setup import TrialSetup
from paperviz.view.bends import frame_bends
from paperviz.view.hand_geometry import HandLayout
from paperviz.vision.markers import marker_points
from paperviz.vision.render import FrameRenderer
from paperviz.vision.trigger import TriggerSettings
from paperviz.view.overlay import camera_overlay, encode_jpeg
from paperviz.view.sheet import SheetColouring

SHAPES = "ABCDE"


@dataclass(frozen=True)
class PlotSamples:
    """Samples at every camera frame since the previous display frame, each (S,) float64:
    time_s; seen_*: the bend (rad) vision measured on each edge, calibrated to 3D (NaN when
    the edge is not tracked or vision is off); true_*: the simulator's edge bends; shape:
    index of the ground-truth shape in "ABCDE"."""

    time_s: np.ndarray
    seen_alpha: np.ndarray
    seen_beta: np.ndarray
    true_alpha: np.ndarray
    true_beta: np.ndarray
    shape: np.ndarray

    def __len__(self) -> int:
        return len(self.time_s)


@dataclass(frozen=True)
class DisplayFrame:
    """The trial at time_s as a page draws it (see the module docstring).

    particle_q: (N, 3) float32; sheet_bands: one (vertices (V_b, 3) float32, faces (F_b, 3)
    uint32) mesh per curvature band, empty where the sheet does not reach it (view.sheet);
    markers: (M, 3) float32 dot centres of every tracked edge, edge by edge,
    with marker_edge (M,) the edge of each and marker_found (M,) whether vision found it
    this frame; pads: finger name → ((w, x, y, z), (x, y, z)); fingers: (F, 3, 3) float32
    joint 0, joint 1 and tip of each finger; creases: (K, 2, 3) float32 creased grid edges,
    crease_normals: (K, 3) float32 the sheet's top normal at each (to draw it on both sides);
    slipped: the pads that slipped so far; image_jpeg: the camera view (view.overlay) when
    asked for, of the latest frame the camera took (rendered here when vision did not render
    it: open loop); seen_shape:
    the shape vision classified (None without vision).
    """

    time_s: float
    phase: str
    shape: str
    seen_shape: str | None
    particle_q: np.ndarray
    sheet_bands: tuple[tuple[np.ndarray, np.ndarray], ...]
    markers: np.ndarray
    marker_edge: tuple[str, ...]
    marker_found: np.ndarray
    pads: dict[str, tuple[tuple[float, ...], tuple[float, ...]]]
    fingers: np.ndarray
    creases: np.ndarray
    crease_normals: np.ndarray
    slipped: tuple[str, ...]
    samples: PlotSamples
    events: tuple[dict, ...]
    image_jpeg: bytes | None = None


@dataclass
class _Pending:
    rows: list[tuple[float, float, float, float, float, float]] = field(default_factory=list)
    events: list[dict] = field(default_factory=list)


class DisplayFrameBuilder:
    """The one place a DisplayFrame is made, for the live page (DisplayFrames) and the
    replay (replay.display): from the sheet's particles q it adds what the model of `setup`
    gives (the curvature bands' meshes, the markers' 3D positions, the creased grid edges)."""

    def __init__(self, setup: TrialSetup) -> None:
        self.model = setup.model
        self.layouts = setup.layouts
        self.colouring = SheetColouring(self.model)
        # Each fold's grid edge: its hinge's edge particles (hinge_ids columns 0 and 1).
        self._fold_edges = self.model.hinge_ids[self.model.fold_hinges[:, 0], :2]
        self.marker_edge = tuple(layout.edge for layout in self.layouts for _ in range(layout.count))

    def build(self, *, time_s: float, phase: str, shape: str, seen_shape: str | None, particle_q: np.ndarray,
              marker_found: np.ndarray | None, folds: list[int], slipped: tuple[str, ...],
              pads: dict[str, tuple[tuple[float, ...], tuple[float, ...]]], fingers: np.ndarray,
              samples: PlotSamples, events: tuple[dict, ...], image_jpeg: bytes | None = None) -> DisplayFrame:
        """particle_q: (N, 3) positions; marker_found: (M,) whether vision found each dot (None:
        all drawn as found); folds: the creased folds so far. Every array is a copy."""
        q = np.asarray(particle_q, dtype=np.float64)
        markers = np.concatenate([marker_points(self.model, q, layout) for layout in self.layouts])
        found = np.ones(len(markers), dtype=bool) if marker_found is None else np.asarray(marker_found, dtype=bool)
        folds = np.asarray(folds, dtype=np.int64)
        creases = q[self._fold_edges[folds]] if len(folds) else np.zeros((0, 2, 3))
        normals = top_normals(self.model, q)[self._fold_edges[folds]].mean(axis=1) if len(folds) else np.zeros((0, 3))
        return DisplayFrame(
            time_s=time_s,
            phase=phase,
            shape=shape,
            seen_shape=seen_shape,
            particle_q=q.astype(np.float32),
            sheet_bands=self.colouring.bands(q),
            markers=markers.astype(np.float32),
            marker_edge=self.marker_edge,
            marker_found=found,
            pads=pads,
            fingers=np.asarray(fingers, dtype=np.float32).copy(),
            creases=np.asarray(creases, dtype=np.float32),
            crease_normals=np.asarray(normals, dtype=np.float32),
            slipped=tuple(slipped),
            samples=samples,
            events=tuple(events),
            image_jpeg=image_jpeg,
        )


class DisplayFrames:
    """add() every TrialFrame of a trial of `setup`; emit() a DisplayFrame when one is due.

    image_scale: the camera image's size relative to the vision frames; jpeg_quality 1–100.
    """

    def __init__(self, setup: TrialSetup, image_scale: float = 0.5, jpeg_quality: int = 75) -> None:
        self.setup = setup
        self.image_scale = image_scale
        self.jpeg_quality = jpeg_quality
        self._pending = _Pending()
        self._last: TrialFrame | None = None
        self._last_camera: TrialFrame | None = None  # the latest frame the camera took
        self._renderer: FrameRenderer | None = None  # for frames vision did not render (open loop)
        self._creased: list[int] = []  # folds, in the order they creased
        self._slipped: list[str] = []
        self._builder = DisplayFrameBuilder(setup)

    def add(self, frame: TrialFrame) -> None:
        if frame.camera:
            seen, true = frame_bends(frame)
            self._pending.rows.append((frame.time_s, seen["alpha"], seen["beta"], true["alpha"], true["beta"],
                                       float(SHAPES.index(frame.shape))))
        for e in frame.events:
            self._pending.events.append({"message": e.message, **e.to_dict()})
            if e.kind == "crease":
                self._creased.append(int(e.detail["fold"]))
            elif e.kind == "slip":
                self._slipped.append(str(e.detail["pad"]))
        self._last = frame
        if frame.camera:
            self._last_camera = frame

    @property
    def has_frame(self) -> bool:
        return self._last is not None

    def emit(self, with_image: bool = True) -> DisplayFrame:
        """The latest state and everything since the previous emit; with_image: encode the
        camera view of the latest frame that has pixels."""
        f = self._last
        if f is None:
            raise ValueError("no frame added yet")
        found = np.concatenate([obs.track.found for obs in f.vision.edges]) if f.vision is not None else None
        rows = np.asarray(self._pending.rows, dtype=np.float64).reshape(-1, 6)
        samples = PlotSamples(*(rows[:, i].copy() for i in range(6)))
        image = None
        shot = self._last_camera
        if with_image and shot is not None:
            pixels = shot.frame if shot.frame is not None else self._render(shot)
            image = encode_jpeg(camera_overlay(pixels, shot.vision, self.image_scale), self.jpeg_quality)
        out = self._builder.build(
            time_s=f.time_s,
            phase=f.phase,
            shape=f.shape,
            seen_shape=f.vision.shape if f.vision is not None else None,
            particle_q=f.particle_q,
            marker_found=found,
            folds=self._creased,
            slipped=tuple(self._slipped),
            pads={name: (_wxyz(p.rotation), tuple(float(x) for x in p.translation)) for name, p in f.pads.items()},
            fingers=f.fingers,
            samples=samples,
            events=tuple(self._pending.events),
            image_jpeg=image,
        )
        self._pending = _Pending()
        return out

    def _render(self, f: TrialFrame) -> np.ndarray:
        """The camera's view of a frame vision did not render, with a renderer of our own (so
        drawing it never draws from the trial's camera noise)."""
        if self._renderer is None:
            s = self.setup
            self._renderer = FrameRenderer(s.model, s.camera, s.layouts, s.render_options, seed=s.config.seed)
        return self._renderer.render(f.particle_q, f.occluders)


def _wxyz(rotation: np.ndarray) -> tuple[float, float, float, float]:
    x, y, z, w = quaternion(rotation)
    return (w, x, y, z)


@dataclass(frozen=True)
class SceneSetup:
    """What a page draws once per trial: the sheet's grid and size, the camera (optical
    centre, (w, x, y, z) of its frame — x right, y down, z forward — and vertical field of
    view, rad), the fingers' names and pad boxes (width, depth, thickness m), the program's
    phases, the edges the camera tracks for the trigger (none unless the trigger is the
    camera's), the trigger's straight threshold (rad), the trial's parameters, what the
    hand is made of to draw it as solids (view.hand_geometry), and the set-up phases (their
    sheet is not yet a shape of the trial: the pages say "set-up" and plot no shape)."""

    grid: tuple[int, int]
    sheet_size_m: tuple[float, float]
    camera_position: tuple[float, float, float]
    camera_wxyz: tuple[float, float, float, float]
    camera_fov_rad: float
    camera_aspect: float
    finger_names: tuple[str, ...]
    pad_size_m: tuple[float, float, float]
    phases: tuple[str, ...]
    watched_edges: tuple[str, ...]
    straight_bend_rad: float
    frame_s: float
    config: dict
    hand: HandLayout | None = None
    setup_phases: tuple[str, ...] = ()  # the phases that set the trial up (the hand takes the flat sheet)

    @classmethod
    def of(cls, setup: TrialSetup) -> "SceneSetup":
        cam = setup.camera
        k = cam.intrinsics
        # The camera frame's axes in the world are the rows of the world → camera rotation.
        return cls(
            grid=(setup.model.nx, setup.model.ny),
            sheet_size_m=(setup.spec.size_x_m, setup.spec.size_y_m),
            camera_position=tuple(float(x) for x in cam.pose.position),
            camera_wxyz=_wxyz(np.asarray(cam.pose.rotation).T),
            camera_fov_rad=float(2.0 * math.atan2(0.5 * k.height, k.fy)),
            camera_aspect=float(k.width / k.height),
            finger_names=setup.finger_names,
            pad_size_m=(SPONGE_PAD.width_m, SPONGE_PAD.depth_m, SPONGE_PAD.thickness_m),
            phases=tuple(p.name for p in setup.program.phases),
            watched_edges=tuple(layout.edge for layout in setup.layouts) if setup.config.trigger in ("vision", "predictive") else (),
            straight_bend_rad=TriggerSettings().straight_bend,
            frame_s=1.0 / setup.config.fps,
            config=asdict(setup.config),
            hand=HandLayout.of(setup.rig),
            setup_phases=tuple(p.name for p in setup.program.phases if p.setup),
        )
