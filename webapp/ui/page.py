"""What every page does with its viser client: the theme and intro, the status line, the
guard round GUI callbacks, the two docked panels, the camera image and empty plots."""

from __future__ import annotations

import logging
import math
from typing import Any, Callable

import cv2
import numpy as np
import viser

MAIN_WIDTH = 340  # the left panel (the page's controls), px
BLANK_SHAPE = (300, 400, 3)  # the camera image before a trial shows one: (h, w, 3) uint8
BLANK_GREY = 40
FRAME_MARGIN = 0.15  # of the view's half-width, on each side of what frame_view frames
DEFAULT_FOV_RAD = 0.87  # viser's, before the browser reports its own
DEFAULT_ASPECT = 1.6


def open_page(gui: viser.GuiApi, intro: str) -> None:
    """The look both pages share (light, large controls, no logo) and the intro at the top."""
    gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
    gui.add_markdown(intro)


def dock(gui: viser.GuiApi, panel: viser.GuiPanelHandle, width: int, main_width: int = MAIN_WIDTH) -> None:
    """The page's side panel (camera images, plots) on the right at `width` px, its controls
    on the left at `main_width` px; the 3D view has what is left between them."""
    panel.dock_right()
    panel.set_width(width)
    gui.main_panel.dock_left()
    gui.main_panel.set_width(main_width)


def look_from(client: viser.ClientHandle, position: tuple[float, float, float],
              look_at: tuple[float, float, float]) -> None:
    """Where the 3D view's camera starts (m, world frame)."""
    client.camera.position = position
    client.camera.look_at = look_at


def frame_view(client: viser.ClientHandle, low: tuple[float, float, float], high: tuple[float, float, float],
               view: tuple[float, float, float], margin: float = FRAME_MARGIN) -> tuple[float, float, float]:
    """Point the 3D view at the box low–high (m, world frame) from direction `view`, as close
    as keeps every corner of it inside the view's field (its fov and the canvas's aspect),
    with `margin` of the half-width to spare on each side; gives the camera position set."""
    centre = (np.asarray(low, dtype=float) + np.asarray(high, dtype=float)) / 2
    half = (np.asarray(high, dtype=float) - np.asarray(low, dtype=float)) / 2
    back = np.asarray(view, dtype=float) / np.linalg.norm(view)
    right = np.cross(-back, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, -back)
    try:
        fov, aspect = float(client.camera.fov), float(client.camera.aspect)
    except (AssertionError, ZeroDivisionError):  # the browser has not said its canvas yet
        fov, aspect = DEFAULT_FOV_RAD, DEFAULT_ASPECT
    ty = math.tan(fov / 2) / (1.0 + margin)
    tx = ty * aspect
    corners = half * np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    # A corner r from the centre sits at depth d − r·back; it is inside when |r·right| ≤ tx·depth.
    distance = float(np.max(np.maximum(np.abs(corners @ right) / tx, np.abs(corners @ up) / ty) + corners @ back))
    position = tuple((centre + distance * back).tolist())
    look_from(client, position, tuple(centre.tolist()))
    return position


def add_reset_view(gui: viser.GuiApi) -> viser.GuiButtonHandle:
    """A "Reset view" button (its page wires it to SceneView.frame(client, again=True))."""
    return gui.add_button("Reset view", icon=viser.Icon.FOCUS_CENTERED, hint="point the 3D view at the sheet again")


class StatusLine:
    """The line under the intro that says what the page is doing.

    `say(text)` writes it unless the page was closed (`close()`); `content` reads or writes it
    (a page drawing a frame writes it without the check, as it draws everything else)."""

    def __init__(self, gui: viser.GuiApi, text: str) -> None:
        self.handle = gui.add_markdown(text)
        self.closed = False

    @property
    def content(self) -> str:
        return self.handle.content

    @content.setter
    def content(self, text: str) -> None:
        self.handle.content = text

    def say(self, text: str) -> None:
        if not self.closed:
            self.handle.content = text

    def close(self) -> None:
        self.closed = True


class Guard:
    """GUI callbacks run in viser's thread pool: an error becomes a sentence on the page.

    An exception of the `refused` kinds (a bad value, an unreadable file) is said as
    "**That did not work:** …"; any other is logged with its traceback and said as
    "**Something went wrong:** …". `guard(action)` runs action() so; `guard.on(action)` is
    the callback for `handle.on_click` / `on_update` (it drops viser's event)."""

    def __init__(self, say: Callable[[str], None], log: logging.Logger, where: str,
                 refused: tuple[type[BaseException], ...] = ()) -> None:
        self.say = say
        self.log = log
        self.where = where
        self.refused = refused

    def __call__(self, action: Callable[[], Any]) -> None:
        try:
            action()
        except self.refused as err:
            self.say(f"**That did not work:** {' '.join(str(err).split())}")
        except Exception as err:  # noqa: BLE001 - shown to the user, logged for us
            self.log.exception(self.where)
            self.say(f"**Something went wrong:** {err}")

    def on(self, action: Callable[[], Any]) -> Callable[[Any], None]:
        return lambda _event: self(action)


def blank_image() -> np.ndarray:
    """A dark grey (300, 400, 3) uint8 image: the camera view before there is one."""
    return np.full(BLANK_SHAPE, BLANK_GREY, dtype=np.uint8)


def empty_series(n: int) -> tuple[np.ndarray, ...]:
    """Data for a uPlot of n series (time first) that shows nothing yet."""
    return tuple(np.zeros(1) if i == 0 else np.full(1, np.nan) for i in range(n))


def decode_jpeg(data: bytes) -> np.ndarray:
    """(h, w, 3) uint8 RGB pixels of JPEG bytes (for viser's public `GuiImageHandle.image`,
    which takes pixels and encodes them itself)."""
    bgr = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError("not a JPEG image")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
