"""One replay page: pick recordings, play them on one clock, compare them.

The page (a viser client of its own view, webapp/replay/views.py) lists the sessions with
filters, opens a recording as A and, as B, a second recording or a simulation run with A's
parameters (adjustable before it runs). One Player clock (paperviz/replay/player.py) drives
both: B follows A's time through the chosen alignment (start, the trigger, a phase switch,
a shape change) and a fine offset. It shows each one's camera frame with its dots and
spline, phase and shape, the 3D sheet and pads (simulated recordings) side by side, the
tracked edge's bend of both on one plot with their difference, the joints, the time between
the two triggers, and the link that reopens this very view. Space plays and pauses, the
arrows step a frame. "Simulate with fitted parameters" fits the simulator to A first
(webapp/fits.py, paperviz/studies/fit: a job on the server, its progress and residuals shown)
and shows the simulation with the fitted parameters as B.

Here: the page's parts put together, what is open (A, B, the alignment), and the drawing
loop. Its parts: recordings.py (the list, a session opened as a side), playback.py (the
clock and the alignment), simulated.py (B as a simulation, fitted or not, run once per
parameters: reuse.py), framing.py (the 3D view on both sheets), plots.py.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import TYPE_CHECKING, Any
from urllib.parse import urlencode

import numpy as np
import viser

from paperviz.errors import PaperVizError
from paperviz.log.errors import LogError
from paperviz.replay.align import Alignment
from paperviz.replay.export import comparison_png
from paperviz.replay.player import Player
from paperviz.view.story import camera_sees
from webapp.replay.framing import Framed, frame_sides, view_size
from webapp.replay.playback import AlignmentPanel, PlayerPanel
from webapp.replay.plots import ComparisonPlots
from webapp.replay.recordings import FITTED, SIMULATION, RecordingsPanel, Side, open_side
from webapp.replay.simulated import SimulatedB
from webapp.ui.page import Guard, StatusLine, blank_image, dock, look_from, open_page
from webapp.ui.scene import SceneView

if TYPE_CHECKING:
    from webapp.sessions import Session, SessionStore

log = logging.getLogger("paperviz.replay")

TICK_S = 1 / 30
PLOT_EVERY_S = 0.2
SIDE_M = 0.3  # how far A and B stand from the middle of the 3D view (m)
A_AT, B_AT = (-SIDE_M, 0.0, 0.0), (SIDE_M, 0.0, 0.0)
PANEL_WIDTH = 420  # the side panel with the camera frames and the plots, px
INTRO = """### paperviz · replay
Play a recorded trial — simulated, or a robot's — beside a simulation with the same parameters
or beside another recording, on one clock, aligned at an event."""


class ReplayPage:
    def __init__(self, client: viser.ClientHandle, state: dict, app_state: Any) -> None:
        self.client = client
        self.app = app_state
        self.store: SessionStore = app_state.sessions
        self._lock = threading.RLock()
        self._drawing = threading.Lock()
        self.a: Side | None = None
        self.b: Side | None = None
        self.alignment: Alignment | None = None
        self.b_is: str | None = None  # "sim": the simulation made for A; "fit": with fitted parameters
        self.closed = False
        # What was last drawn: (time, revision). Every change of A, B, the alignment or the time
        # bumps the revision under _lock, so a change made while a tick is drawing the old state
        # (a fit's B arrives on its own thread) is drawn by the next tick, never skipped.
        self._revision = 0
        self._drawn: tuple[float, int] | None = None
        self._plotted: tuple[float, int] | None = None  # what the plots last showed, the same way
        self._next_plot = 0.0
        self._image_time = {"a": None, "b": None}
        self._framed_size: tuple[int, int] | None = None  # the 3D view's size (px) the camera was framed for
        self._build()
        self._apply_state(state)
        self._thread = threading.Thread(target=self._loop, daemon=True, name="paperviz-replay")
        self._thread.start()

    @property
    def player(self) -> Player | None:
        return self.playback.player

    # ----------------------------------------------------------------------- the page

    def _build(self) -> None:
        gui = self.client.gui
        open_page(gui, INTRO)
        self.status = StatusLine(gui, "Pick a recording under **Recordings** and open it.")
        self.say = self.status.say
        self.guard = Guard(self.say, log, "replay page", refused=(PaperVizError, LogError, ValueError))
        self.recordings = RecordingsPanel(gui, self.store)
        self.simulated = SimulatedB(self)
        self.playback = PlayerPanel(self.client, self.guard, self._redraw_now)
        self.alignment_panel = AlignmentPanel(gui)
        self.link = gui.add_markdown("")
        self.export_button = gui.add_button("Export PNG", icon=viser.Icon.PHOTO, hint="both frames and the plot")
        self.frame_button = gui.add_button("Frame both sheets", icon=viser.Icon.FOCUS_CENTERED,
                                           hint="the 3D view back on A and B, titles at the top")
        panel = gui.add_panel()
        with panel.add_tab("A and B", viser.Icon.CAMERA):
            self.a_status = gui.add_markdown("**A** —")
            self.a_image = gui.add_image(blank_image(), format="jpeg")
            self.b_status = gui.add_markdown("**B** —")
            self.b_image = gui.add_image(blank_image(), format="jpeg")
            self.plots = ComparisonPlots(gui)
        dock(gui, panel, PANEL_WIDTH)
        on = self.guard.on
        for handle in self.recordings.filters:
            handle.on_update(on(self.recordings.refresh))
        self.recordings.open_button.on_click(on(self.open_selected))
        self.recordings.upload.on_upload(lambda e: self.guard(lambda: self._uploaded(e.target.value)))
        self.simulated.wire()
        self.playback.wire()
        self.alignment_panel.align_choice.on_update(on(self._realign))
        self.alignment_panel.offset.on_update(on(self._realign))
        self.export_button.on_click(on(self.export))
        self.frame_button.on_click(on(self.frame))
        self.client.camera.on_update(on(self._resized))
        self.scene_a = SceneView(self.client.scene, "/a", A_AT, title="A: ", camera_scale=0.08)
        self.scene_b = SceneView(self.client.scene, "/b", B_AT, title="B: ", floor=False, camera_scale=0.08)
        look_from(self.client, (0.0, -0.8, 0.5), (0.0, 0.0, -0.05))
        self.recordings.refresh()

    def _uploaded(self, file) -> None:
        self.say(f"Checking {file.name} …")
        session = self.recordings.store_upload(file)
        self.say(f"Stored **{session.summary.label}** ({session.kind}). Open it, or compare it with another.")

    # ----------------------------------------------------------------------- opening

    def _apply_state(self, state: dict) -> None:
        """A link's view: a, b ("sim", "fit" or an id), t, align, offset, fit."""
        a = state.get("a")
        if not a:
            return
        sa = self.store.get(a)
        if sa is None:
            self.say(f"The link names a recording that is not here: {a!r}.")
            return
        b = state.get("b")
        sb = None
        if b == "fit" and state.get("fit"):
            self.simulated.check_fit_boxes(str(state["fit"]))
        if b and b not in ("sim", "fit"):
            sb = self.store.get(b)
            if sb is None:
                self.say(f"The link names a second recording that is not here: {b!r}.")
        self.open(sa, sb, align=state.get("align") or "start", offset=_float(state.get("offset"), 0.0),
                  t=_float(state.get("t"), None), simulate=b == "sim", fitted=b == "fit")

    def open_selected(self) -> None:
        sa, sb, choice = self.recordings.chosen()
        if sa is None:
            self.say("Pick a recording first.")
            return
        self.open(sa, sb, simulate=choice == SIMULATION, fitted=choice == FITTED)

    def open(self, sa: "Session", sb: "Session | None", *, align: str = "start", offset: float = 0.0,
             t: float | None = None, simulate: bool = False, fitted: bool = False) -> None:
        self.say(f"Opening **{sa.summary.label}** …")
        side_a = self._side(sa)
        with self._lock:
            self.a, self.b = side_a, None
            self.playback.new_player(side_a.recording)
        self._show_side(self.scene_a, side_a)
        self.scene_b.clear()
        self.b_is = None
        self.simulated.fit_status.content = ""
        self.recordings.show_a(sa)
        self.playback.reset(side_a.recording)
        self.simulated.prefill(side_a.recording)
        if sb is not None:
            self.set_b(self._side(sb), align, offset)
        elif simulate:
            self.simulated.simulate(align=align, offset=offset)
        elif fitted:
            self.simulated.simulate_fitted(align=align, offset=offset, t=t)
        else:
            self.alignment_panel.set_choices(side_a.recording, None)
        if self.b is None:
            self.frame()  # A alone (with B, set_b framed both)
        if t is not None:
            self.player.seek(t)
        self.changed()
        if self.b is not None:
            self.say(f"**A:** {side_a.recording.label} · **B:** "
                     + ("the simulation with A's parameters: " if self.b_is == "sim" else "")
                     + f"{self.b.recording.label}. Press **Play** (or space).")
        elif not simulate and not fitted:
            self.say(f"**A:** {side_a.recording.label}. Press **Play** (or space).")

    def _side(self, session: "Session") -> Side:
        return open_side(self.store, session)

    def _show_side(self, view: SceneView, side: Side) -> None:
        if side.scene is not None:
            view.build(side.scene.setup)
        else:
            view.clear()
            view.note(f"{view.title}no 3D sheet (robot)")

    def set_b(self, side_b: Side, align: str = "start", offset: float = 0.0) -> None:
        """Show side_b as B, aligned to A at `align` (if both have it) plus offset (s)."""
        with self._lock:
            self.b = side_b
        self.recordings.show_b(self.store.get(side_b.session_id))
        self._show_side(self.scene_b, side_b)
        self.alignment_panel.set_choices(self.a.recording, side_b.recording, align)
        self.alignment_panel.set_offset(offset)
        self._realign()
        self.frame()

    def frame(self) -> None:
        """The 3D view on what is open: both sheets whole, their titles at the top (framing.py)."""
        with self._lock:
            a, b = self.a, self.b
        if a is None:
            return
        sides = [Framed(self.scene_a, A_AT, a.scene.bounds if a.scene is not None else None)]
        if b is not None:
            sides.append(Framed(self.scene_b, B_AT, b.scene.bounds if b.scene is not None else None))
        self._framed_size = view_size(self.client)
        frame_sides(self.client, sides)

    def _resized(self) -> None:
        """The browser said a new size of the 3D view: frame what is open for it."""
        if view_size(self.client) != self._framed_size:
            self.frame()


    def _realign(self) -> None:
        if self.a is None or self.b is None:
            self.alignment = None
            self.alignment_panel.gap.content = ""
            return
        self.alignment = self.alignment_panel.align(self.a.recording, self.b.recording)
        self.changed()

    # ----------------------------------------------------------------------- drawing

    def _loop(self) -> None:
        while not self.closed:
            start = time.monotonic()
            try:
                self._tick()
            except Exception:  # keep playing; say it once in the log
                log.exception("replay: drawing failed")
            time.sleep(max(0.0, TICK_S - (time.monotonic() - start)))

    def _tick(self) -> None:
        with self._drawing:  # the loop's ticks and a seek's redraw, one at a time
            self._draw_tick()

    def _redraw_now(self) -> None:
        """Draw the new time at once, plots too (a seek should not wait for the next tick)."""
        self._next_plot = 0.0
        self._tick()

    def changed(self) -> None:
        """What the page shows changed: the next tick draws everything again, plots too."""
        with self._lock:
            self._revision += 1
            self._next_plot = 0.0

    def _draw_tick(self) -> None:
        with self._lock:
            player, a, b, alignment, revision = self.player, self.a, self.b, self.alignment, self._revision
        if player is None or a is None:
            return
        t = player.time_s()
        now = time.monotonic()
        play_button = self.playback.play_button
        if not player.playing and play_button.label != "Play":
            play_button.label = "Play"  # it stopped at the end
        fresh = self._drawn != (t, revision)
        # Plots at most every PLOT_EVERY_S, and once for what stands still: a paused page sends
        # nothing (8 idle pages redrawing theirs 5 times a second took a tenth of a core, ~150 KB/s each).
        plot = self._plotted != (t, revision) and now >= self._next_plot
        if not fresh and not plot:
            return
        with self.client.atomic():
            if fresh:
                self.playback.show_time(t)
                self._draw_side("a", a, t, self.scene_a, self.a_image, self.a_status)
                if b is not None and alignment is not None:
                    t_b = alignment.b_shown(t, b.recording.start_s, b.recording.end_s)
                    self._draw_side("b", b, t_b, self.scene_b, self.b_image, self.b_status)
                self.link.content = f"**Link to this view:** `{self.link_to(t)}`"
            if plot:
                self._next_plot = now + PLOT_EVERY_S
                self.plots.draw(a.recording, b.recording if b is not None else None, alignment, t)
                self._plotted = (t, revision)
        self._drawn = (t, revision)

    def _draw_side(self, key: str, side: Side, t: float, view: SceneView, image, status) -> None:
        rec = side.recording
        phase, seen, true = rec.state_at(t)
        shown = rec.image_at(t)
        if shown is not None and shown[1] != self._image_time[key]:
            image.image = shown[0]
            self._image_time[key] = shown[1]
        frame = side.scene.at(t) if side.scene is not None else None
        if frame is not None:
            view.show(frame)
        before = [m for m in rec.marks if m.time_s <= t and m.kind in ("switch", "crease", "slip")]
        last = f" · last: {before[-1].label} at {before[-1].time_s:.3f} s" if before else ""
        shape = true or seen or "—"
        status.content = (f"**{key.upper()}** {rec.label} · t = {t:.3f} s · phase **{phase or '—'}** · "
                          f"shape **{shape}**" + (f" (camera: {self._camera_words(seen, frame)})"
                                                  if seen and true and seen != true else "") + last)

    @staticmethod
    def _camera_words(seen: str, frame) -> str:
        """What the camera can know (the edges it tracks, in words), not a shape letter it cannot."""
        edges = tuple(dict.fromkeys(frame.marker_edge)) if frame is not None else ()
        return camera_sees(seen, edges) or seen

    def link_to(self, t: float) -> str:
        q = {"a": self.a.session_id if self.a else None}
        if self.b is not None:
            q["b"] = self.b_is or self.b.session_id
            if self.b_is == "fit":
                q["fit"] = ",".join(self.simulated.fitted_params())
            q.update(self.alignment_panel.link_query())
        q["t"] = f"{t:.3f}"
        return "/replay?" + urlencode({k: v for k, v in q.items() if v is not None})

    # ----------------------------------------------------------------------- export

    def export(self) -> None:
        if self.a is None or self.player is None:
            self.say("Open a recording first.")
            return
        t = self.player.time_s()
        png = comparison_png(self.a.recording, self.b.recording if self.b else None, self.alignment, t)
        self.client.send_file_download(f"paperviz-{self.a.session_id}-{t:.3f}s.png", png, save_immediately=True)
        self.say(f"Exported the comparison at t = {t:.3f} s.")

    def close(self) -> None:
        self.closed = True
        self.status.close()


def _float(text, default):
    try:
        value = float(text)
    except (TypeError, ValueError):
        return default
    return value if np.isfinite(value) else default
