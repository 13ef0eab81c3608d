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
(webapp/fits.py, paperviz/fit.py: a job on the server, its progress and residuals shown)
and shows the simulation with the fitted parameters as B.
"""

from __future__ import annotations

import dataclasses
import io
import logging
import threading
import time
from typing import TYPE_CHECKING, Any
from urllib.parse import urlencode

import numpy as np
import viser

from paperviz.errors import PaperVizError
from paperviz.fit import DEFAULT_PARAMS, MAX_ITERATIONS, PARAMETERS, FitResult
from paperviz.log.errors import LogError
from paperviz.replay.align import anchor_time, anchors
from paperviz.replay.align import align as align_at
from paperviz.replay.compare import compare
from paperviz.replay.display import RecordingScene, trial_config
from paperviz.replay.export import comparison_png
from paperviz.replay.player import Player, Span
from paperviz.replay.recording import Recording
from paperviz.trial_setup import TRIGGER_MODES
from paperviz.paper.spec import PRESETS
from webapp.live.scene import SceneView
from webapp.fits import FitJob, FitsBusy
from webapp.runs import RunFailed, run_now
from webapp.simulations import AtCapacity

if TYPE_CHECKING:
    from webapp.sessions import Session, SessionStore

log = logging.getLogger("paperviz.replay")

TICK_S = 1 / 30
PLOT_EVERY_S = 0.2
PLOT_POINTS = 400
NOTHING, SIMULATION = "(nothing)", "a simulation with A's parameters"
FITTED = "a simulation with fitted parameters"
FIT_FOLLOW_S = 0.5  # how often the page reads a running fit's progress
ANY = "any"
SIDE_M = 0.3  # how far A and B stand from the middle of the 3D view (m)
BEND_SERIES = (
    {"label": "t (s, A's time)"},
    {"label": "A", "stroke": "#1f77b4", "width": 2},
    {"label": "B", "stroke": "#d62728", "width": 2},
    {"label": "A − B", "stroke": "#555555", "width": 1, "dash": [4, 3]},
    {"label": "now", "stroke": "#111111", "width": 0, "points": {"show": True, "size": 9, "fill": "#f5a623"}},
    {"label": "A switched", "stroke": "#1f77b4", "width": 0, "points": {"show": True, "size": 12, "fill": "#1f77b4"}},
    {"label": "B switched", "stroke": "#d62728", "width": 0, "points": {"show": True, "size": 12, "fill": "#d62728"}},
)
BEND_SCALES = {"x": {"time": False}, "y": {"range": [-3.0, 3.0], "auto": False}}
JOINT_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f")
INTRO = """### paperviz · replay
Play a recorded trial — simulated, or a robot's — beside a simulation with the same parameters
or beside another recording, on one clock, aligned at an event."""


@dataclasses.dataclass
class Side:
    """A recording shown on one side: its view in 3D (simulated ones) and its session."""

    recording: Recording
    session_id: str
    scene: RecordingScene | None


class ReplayPage:
    def __init__(self, client: viser.ClientHandle, state: dict, app_state: Any) -> None:
        self.client = client
        self.app = app_state
        self.store: SessionStore = app_state.sessions
        self._lock = threading.RLock()
        self._drawing = threading.Lock()
        self.a: Side | None = None
        self.b: Side | None = None
        self.player: Player | None = None
        self.alignment = None
        self.closed = False
        # What was last drawn: (time, revision). Every change of A, B, the alignment or the time
        # bumps the revision under _lock, so a change made while a tick is drawing the old state
        # (a fit's B arrives on its own thread) is drawn by the next tick, never skipped.
        self._revision = 0
        self._drawn: tuple[float, int] | None = None
        self._next_plot = 0.0
        self._image_time = {"a": None, "b": None}
        self._setting_time = False
        self._b_is_sim = False  # B is the simulation made for A (a link says b=sim)
        self._b_is_fit = False  # B is the simulation with parameters fitted to A (b=fit)
        self._build()
        self._apply_state(state)
        self._thread = threading.Thread(target=self._loop, daemon=True, name="paperviz-replay")
        self._thread.start()

    # ----------------------------------------------------------------------- the page

    def _build(self) -> None:
        gui = self.client.gui
        gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
        gui.add_markdown(INTRO)
        self.status = gui.add_markdown("Pick a recording under **Recordings** and open it.")
        with gui.add_folder("Recordings"):
            self.f_operation = gui.add_dropdown("Operation", (ANY, "two-handed", "one-handed"), initial_value=ANY)
            self.f_outcome = gui.add_dropdown("Outcome", (ANY, "success", "failure"), initial_value=ANY)
            self.f_source = gui.add_dropdown("Source", (ANY, "simulator", "hardware"), initial_value=ANY)
            self.pick_a = gui.add_dropdown("A", ("(none)",), initial_value="(none)")
            self.pick_b = gui.add_dropdown("Compare with", (NOTHING, SIMULATION, FITTED), initial_value=NOTHING)
            self.open_button = gui.add_button("Open", icon=viser.Icon.PLAYER_PLAY)
            self.upload = gui.add_upload_button("Upload .mcap", icon=viser.Icon.UPLOAD, mime_type=".mcap")
            self.listing = gui.add_markdown("")
        with gui.add_folder("Simulation for B", expand_by_default=False) as self.sim_folder:
            gui.add_markdown("The simulation for B takes A's parameters; change them here before it runs.")
            self.sim_paper = gui.add_dropdown("Paper", tuple(PRESETS), initial_value="A4")
            self.sim_trigger = gui.add_dropdown("Trigger", TRIGGER_MODES, initial_value="vision")
            self.sim_stiffness = gui.add_slider("Bending stiffness ×", 0.3, 3.0, 0.05, 1.0)
            self.sim_seed = gui.add_number("Seed", 0, min=0, max=2**31 - 1, step=1)
            self.sim_button = gui.add_button("Run the simulation", icon=viser.Icon.PLAYER_PLAY)
        with gui.add_folder("Fit the simulator to A"):
            gui.add_markdown("Finds the parameters whose simulation matches A's bends and trigger best "
                             "(docs/fit.md), then shows that simulation as B.")
            self.fit_boxes = {name: gui.add_checkbox(f"Fit {name}", name in DEFAULT_PARAMS, hint=p.description)
                              for name, p in PARAMETERS.items()}
            self.fit_iterations = gui.add_number("Max evaluations", MAX_ITERATIONS, min=1, max=100, step=1)
            self.fit_button = gui.add_button("Simulate with fitted parameters", icon=viser.Icon.CHART_LINE)
            self.fit_status = gui.add_markdown("")
        with gui.add_folder("Player") as self.player_folder:
            self.timeline = gui.add_slider("Time (s)", 0.0, 1.0, 0.002, 0.0)
            self.play_button = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, hint="space")
            self.back_button = gui.add_button("◀ frame", hint="left arrow")
            self.next_button = gui.add_button("frame ▶", hint="right arrow")
            self.speed = gui.add_slider("Speed ×", 0.05, 4.0, 0.05, 0.25)
            self.loop = gui.add_checkbox("Loop a range", False)
            self.loop_range = gui.add_multi_slider("Range (s)", 0.0, 1.0, 0.002, (0.0, 1.0))
            self.goto_trigger = gui.add_button("Go to A's trigger")
        with gui.add_folder("Alignment"):
            self.align_choice = gui.add_dropdown("Align at", ("start",), initial_value="start")
            self.offset = gui.add_slider("Fine offset (s)", -0.2, 0.2, 0.001, 0.0, hint="B later (+) or earlier (−)")
            self.gap = gui.add_markdown("")
        self.link = gui.add_markdown("")
        self.export_button = gui.add_button("Export PNG", icon=viser.Icon.PHOTO, hint="both frames and the plot")
        panel = gui.add_panel()
        with panel.add_tab("A and B", viser.Icon.CAMERA):
            self.a_status = gui.add_markdown("**A** —")
            self.a_image = gui.add_image(_blank(), format="jpeg")
            self.b_status = gui.add_markdown("**B** —")
            self.b_image = gui.add_image(_blank(), format="jpeg")
            self.bend_plot = gui.add_uplot(data=_empty(len(BEND_SERIES)), series=BEND_SERIES, scales=BEND_SCALES,
                                           title="Tracked edge's bend (rad): A, B (aligned) and A − B", aspect=1.5)
            self.joint_plot = gui.add_uplot(data=_empty(2), series=({"label": "t (s)"}, {"label": "—"}),
                                            scales={"x": {"time": False}}, title="A's joints", aspect=2.0)
        panel.dock_right()
        panel.set_width(420)
        gui.main_panel.dock_left()
        gui.main_panel.set_width(340)
        for handle in (self.f_operation, self.f_outcome, self.f_source):
            handle.on_update(lambda _: self._guard(self.refresh_list))
        self.open_button.on_click(lambda _: self._guard(self.open_selected))
        self.upload.on_upload(lambda e: self._guard(lambda: self._uploaded(e.target.value)))
        self.sim_button.on_click(lambda _: self._guard(self.simulate_b))
        self.fit_button.on_click(lambda _: self._guard(self.simulate_fitted))
        self.timeline.on_update(lambda _: self._guard(self._scrubbed))
        self.play_button.on_click(lambda _: self._guard(self.toggle_play))
        self.back_button.on_click(lambda _: self._guard(lambda: self.step(-1)))
        self.next_button.on_click(lambda _: self._guard(lambda: self.step(1)))
        self.speed.on_update(lambda _: self._guard(lambda: self.player and self.player.set_speed(self.speed.value)))
        self.loop.on_update(lambda _: self._guard(self._set_loop))
        self.loop_range.on_update(lambda _: self._guard(self._set_loop))
        self.goto_trigger.on_click(lambda _: self._guard(self._to_trigger))
        self.align_choice.on_update(lambda _: self._guard(self._realign))
        self.offset.on_update(lambda _: self._guard(self._realign))
        self.export_button.on_click(lambda _: self._guard(self.export))
        gui.add_command("Play / pause", hotkey="space").on_trigger(lambda _: self._guard(self.toggle_play))
        gui.add_command("Back a frame", hotkey="arrowleft").on_trigger(lambda _: self._guard(lambda: self.step(-1)))
        gui.add_command("On a frame", hotkey="arrowright").on_trigger(lambda _: self._guard(lambda: self.step(1)))
        self.scene_a = SceneView(self.client.scene, "/a", (-SIDE_M, 0.0, 0.0), title="A: ", camera_scale=0.08)
        self.scene_b = SceneView(self.client.scene, "/b", (SIDE_M, 0.0, 0.0), title="B: ", floor=False,
                                 camera_scale=0.08)
        self.client.camera.position = (0.0, -0.8, 0.5)
        self.client.camera.look_at = (0.0, 0.0, -0.05)
        self.refresh_list()

    def _guard(self, action) -> None:
        try:
            action()
        except (PaperVizError, LogError, ValueError) as err:
            self._say(f"**That did not work:** {' '.join(str(err).split())}")
        except Exception as err:  # noqa: BLE001 - shown, and logged for us
            log.exception("replay page")
            self._say(f"**Something went wrong:** {err}")

    def _say(self, text: str) -> None:
        if not self.closed:
            self.status.content = text

    # ----------------------------------------------------------------------- the list

    def _sessions(self) -> list["Session"]:
        op, oc, src = self.f_operation.value, self.f_outcome.value, self.f_source.value

        def keep(s) -> bool:
            d = s.summary
            won = "success" if d.success else "failure" if d.success is False else "unknown"
            return ((op == ANY or d.operation == op) and (src == ANY or d.source == src)
                    and (oc == ANY or won == oc))
        return self.store.list(keep)

    def refresh_list(self) -> None:
        sessions = self._sessions()
        self._by_label = {_label(s): s for s in sessions}
        labels = tuple(self._by_label) or ("(none)",)
        if self.pick_a.value not in labels:
            self.pick_a.value = labels[0]
        self.pick_a.options = labels
        self.pick_b.options = (NOTHING, SIMULATION, FITTED, *self._by_label)
        rows = ["| recording | kind | source |", "|---|---|---|"]
        for s in sessions[:40]:
            source = (s.summary.source or "?") + (", synthetic" if s.summary.synthetic else "")
            rows.append(f"| {s.summary.label or s.id} | {s.kind} | {source} |")
        more = f"\n\n… and {len(sessions) - 40} more (filter above)" if len(sessions) > 40 else ""
        self.listing.content = ("\n".join(rows) + more) if sessions else "No recording matches the filters."

    def _uploaded(self, file) -> None:
        self._say(f"Checking {file.name} …")
        session = self.store.add_upload(io.BytesIO(file.content), file.name)
        self.refresh_list()
        self.pick_a.value = _label(session)
        self._say(f"Stored **{session.summary.label}** ({session.kind}). Open it, or compare it with another.")

    # ----------------------------------------------------------------------- opening

    def _apply_state(self, state: dict) -> None:
        """A link's view: a, b ("sim" or an id), t, align, offset."""
        a = state.get("a")
        if not a:
            return
        sa = self.store.get(a)
        if sa is None:
            self._say(f"The link names a recording that is not here: {a!r}.")
            return
        b = state.get("b")
        sb = None
        if b == "fit" and state.get("fit"):
            self._check_fit_boxes(str(state["fit"]))
        if b and b not in ("sim", "fit"):
            sb = self.store.get(b)
            if sb is None:
                self._say(f"The link names a second recording that is not here: {b!r}.")
        self.open(sa, sb, align=state.get("align") or "start", offset=_float(state.get("offset"), 0.0),
                  t=_float(state.get("t"), None), simulate=b == "sim", fitted=b == "fit")

    def open_selected(self) -> None:
        sa = self._by_label.get(self.pick_a.value)
        if sa is None:
            self._say("Pick a recording first.")
            return
        choice = self.pick_b.value
        sb = None if choice in (NOTHING, SIMULATION, FITTED) else self._by_label.get(choice)
        self.open(sa, sb, simulate=choice == SIMULATION, fitted=choice == FITTED)

    def open(self, sa: "Session", sb: "Session | None", *, align: str = "start", offset: float = 0.0,
             t: float | None = None, simulate: bool = False, fitted: bool = False) -> None:
        self._say(f"Opening **{sa.summary.label}** …")
        side_a = self._side(sa)
        with self._lock:
            self.a, self.b = side_a, None
            self.player = Player(Span(side_a.recording.start_s, side_a.recording.end_s))
            self.player.set_speed(float(self.speed.value))
        self._show_side(self.scene_a, side_a)
        self.scene_b.clear()
        self._b_is_sim = self._b_is_fit = False
        self.fit_status.content = ""
        if _label(sa) in self.pick_a.options:
            self.pick_a.value = _label(sa)
        self._reset_timeline(side_a.recording)
        self._prefill_simulation(side_a.recording)
        if sb is not None:
            self._set_b(self._side(sb), align, offset)
        elif simulate:
            self.simulate_b(align=align, offset=offset)
        elif fitted:
            self.simulate_fitted(align=align, offset=offset, t=t)
        else:
            self._set_alignment_choices()
        if t is not None:
            self.player.seek(t)
        self._changed()
        if self.b is not None:
            self._say(f"**A:** {side_a.recording.label} · **B:** "
                      + ("the simulation with A's parameters: " if self._b_is_sim else "")
                      + f"{self.b.recording.label}. Press **Play** (or space).")
        elif not simulate and not fitted:
            self._say(f"**A:** {side_a.recording.label}. Press **Play** (or space).")

    def _side(self, session: "Session") -> Side:
        reader = self.store.reader(session)  # a robot's raw bag: the log converted from it
        recording = Recording(reader.path, reader)
        scene = None
        if recording.simulated and recording.summary.has("/sheet/state"):
            try:
                scene = RecordingScene(recording)
            except (PaperVizError, ValueError, TypeError) as err:
                log.warning("replay: no 3D view of %s: %s", session.id, err)
        return Side(recording, session.id, scene)

    def _show_side(self, view: SceneView, side: Side) -> None:
        if side.scene is not None:
            view.build(side.scene.setup)
        else:
            view.clear()
            view.note(f"{view.title}{side.recording.label}: no 3D sheet in this recording "
                      "(a robot's bag holds its joints and camera frames)")

    def _set_b(self, side_b: Side, align: str = "start", offset: float = 0.0) -> None:
        with self._lock:
            self.b = side_b
        session = self.store.get(side_b.session_id)
        if session is not None and _label(session) in self.pick_b.options:
            self.pick_b.value = _label(session)
        self._show_side(self.scene_b, side_b)
        self._set_alignment_choices(align)
        self.offset.value = float(np.clip(offset, -0.2, 0.2))
        self._realign()

    def _reset_timeline(self, rec: Recording) -> None:
        """A timeline for this recording: its span, a mark at every phase switch, trigger
        firing, shape change (labelled with the shape), crease and slip (a slider's marks are
        set when it is made: it is made again)."""
        marks = []
        for m in rec.marks:
            if m.kind == "switch" and m.reason in ("trigger", "open-loop", "timeout"):
                marks.append((round(m.time_s, 3), "switch"))
            elif m.kind == "shape":
                marks.append((round(m.time_s, 3), m.shape))
            elif m.kind in ("switch", "crease", "slip", "trigger"):
                marks.append(round(m.time_s, 3))
        order = self.timeline.order
        self.timeline.remove()
        with self.player_folder:
            self.timeline = self.client.gui.add_slider("Time (s)", rec.start_s, rec.end_s, 0.002, rec.start_s,
                                                       marks=tuple(marks) or None, order=order)
        self.timeline.on_update(lambda _: self._guard(self._scrubbed))
        self.loop_range.min, self.loop_range.max = rec.start_s, rec.end_s
        self.loop_range.value = (rec.start_s, rec.end_s)
        self.loop.value = False

    def _prefill_simulation(self, rec: Recording) -> None:
        c = rec.config or {}
        if rec.summary.paper in PRESETS:
            self.sim_paper.value = rec.summary.paper
        if c.get("trigger") in TRIGGER_MODES:
            self.sim_trigger.value = c["trigger"]
        self.sim_stiffness.value = float(np.clip(c.get("stiffness_factor", 1.0), 0.3, 3.0))
        self.sim_seed.value = int(c.get("seed", rec.summary.seed or 0))

    def simulate_b(self, align: str | None = None, offset: float = 0.0) -> None:
        """B: a simulation with A's parameters (as set under "Simulation for B"), run to the end."""
        if self.a is None:
            self._say("Open a recording as A first.")
            return
        rec = self.a.recording
        base = dict(rec.config or {})
        if not base.get("scenario"):
            base["scenario"] = rec.summary.operation or "one-handed"
        base.update(paper=self.sim_paper.value, trigger=self.sim_trigger.value,
                    stiffness_factor=float(self.sim_stiffness.value), seed=int(self.sim_seed.value))
        config = dataclasses.asdict(trial_config(base))
        self._say("Simulating B with A's parameters …")
        session = self._run_for_b(config, "replay")
        if session is None:
            return
        self.refresh_list()
        self._set_b(self._side(session), align or ("trigger" if rec.trigger_s is not None else "start"), offset)
        self._b_is_sim, self._b_is_fit = True, False
        self.pick_b.value = SIMULATION
        self._say(f"**A:** {rec.label} · **B:** the simulation with A's parameters: {self.b.recording.label}. "
                  "Press **Play** (or space).")

    def _run_for_b(self, config: dict, who: str, prefix: str = "") -> "Session | None":
        """A trial of config run to the end on a simulation worker, stored as a run: its
        session, or None when it could not be had (said on the page, after prefix)."""
        try:
            result = run_now(self.app.simulations, self.app.runs, config, who=who)
        except AtCapacity as err:
            return self._say_none(f"{prefix}every simulation slot is busy ({err}); try again in a few seconds.")
        except RunFailed as err:
            return self._say_none(f"{prefix}the simulation could not run: {err}")
        session = self.store.get(result["id"])
        return session if session is not None else self._say_none("The simulation ran but its log cannot be read.")

    def _say_none(self, text: str) -> None:
        self._say(text[:1].upper() + text[1:])

    def simulate_fitted(self, align: str | None = None, offset: float = 0.0, t: float | None = None) -> None:
        """B: the simulation with the parameters fitted to A (a fit job on the server, followed
        here without blocking the page), its values and residuals under "Fit the simulator to A"."""
        if self.a is None:
            self._say("Open a recording as A first.")
            return
        params = tuple(n for n, box in self.fit_boxes.items() if box.value)
        if not params:
            self.fit_status.content = "Tick at least one parameter to fit."
            return
        session = self.store.get(self.a.session_id)
        if session is None:
            self._say("A is no longer stored here.")
            return
        try:
            job = self.app.fits.start(session, params, int(self.fit_iterations.value))
        except FitsBusy as err:
            self.fit_status.content = f"**Not now:** {err}; try again when it is done."
            return
        self._say(f"Fitting the simulator to **{self.a.recording.label}** …")
        self.fit_status.content = f"**Fitting** {', '.join(params)} to A …"
        threading.Thread(target=self._guard, args=(lambda: self._follow_fit(job, self.a.session_id, align, offset, t),),
                         daemon=True, name="paperviz-replay-fit").start()

    def _follow_fit(self, job: FitJob, a_id: str, align: str | None, offset: float, t: float | None) -> None:
        """Show a fit's progress until it ends, then its result and B (unless A changed meanwhile)."""
        while not job.finished.wait(FIT_FOLLOW_S):
            if self.closed or self.a is None or self.a.session_id != a_id:
                return
            self.fit_status.content = (f"**Fitting** {', '.join(job.params)} to A: {job.done} of about "
                                       f"{max(job.total, job.done)} trials …")
        if self.closed or self.a is None or self.a.session_id != a_id:
            return
        if job.result is None:
            self.fit_status.content = f"**The fit did not work:** {job.error}"
            self._say("The fit did not work (see **Fit the simulator to A**).")
            return
        result = job.result
        self.fit_status.content = fit_summary(result)
        self._say("Fitted; simulating B with the fitted parameters …")
        session = self._run_for_b(dataclasses.asdict(result.config), "replay fit", "Fitted, but ")
        if session is None:
            return
        rec = self.a.recording
        self.refresh_list()
        self._set_b(self._side(session), align or ("trigger" if rec.trigger_s is not None else "start"), offset)
        self._b_is_fit, self._b_is_sim = True, False
        self.pick_b.value = FITTED
        if t is not None and self.player is not None:
            self.player.seek(t)
        self._changed()
        values = ", ".join(f"{n} {v:.3g}" for n, v in result.values.items())
        self._say(f"**A:** {rec.label} · **B:** the simulation with fitted parameters ({values}; RMS bend "
                  f"{result.before.rms_rad:.3f} → {result.after.rms_rad:.3f} rad): {self.b.recording.label}. "
                  "Press **Play** (or space).")

    def _check_fit_boxes(self, names: str) -> None:
        """Tick the parameters a link names (fit=bending,drag)."""
        from paperviz.errors import InvalidParameter
        from paperviz.fit import parse_params

        try:
            wanted = set(parse_params(names))
        except InvalidParameter as err:
            self.fit_status.content = f"The link's fit={names!r} is not a list of parameters: {err.allowed}."
            return
        for n, box in self.fit_boxes.items():
            box.value = n in wanted

    # ----------------------------------------------------------------------- the clock

    def toggle_play(self) -> None:
        p = self.player
        if p is None:
            return
        if p.playing:
            p.pause()
        else:
            p.play()
        self.play_button.label = "Pause" if p.playing else "Play"

    def step(self, frames: int) -> None:
        if self.player is not None:
            self.player.step(frames)
            self.play_button.label = "Play"
            self._redraw_now()

    def _scrubbed(self) -> None:
        if self.player is not None and not self._setting_time:
            self.player.seek(float(self.timeline.value))
            self._redraw_now()

    def _redraw_now(self) -> None:
        """Draw the new time at once, plots too (a seek should not wait for the next tick)."""
        self._next_plot = 0.0
        self._tick()

    def _set_loop(self) -> None:
        if self.player is None:
            return
        lo, hi = self.loop_range.value
        self.player.set_loop(Span(lo, hi) if self.loop.value and hi > lo else None)

    def _to_trigger(self) -> None:
        if self.player is not None and self.a is not None and self.a.recording.trigger_s is not None:
            self.player.seek(self.a.recording.trigger_s)
            self._redraw_now()

    def _set_alignment_choices(self, wanted: str = "start") -> None:
        if self.a is None:
            return
        common = anchors(self.a.recording.marks)
        if self.b is not None:
            theirs = set(anchors(self.b.recording.marks))
            common = [x for x in common if x in theirs]
        self.align_choice.options = tuple(common)
        self.align_choice.value = wanted if wanted in common else "start"

    def _realign(self) -> None:
        if self.a is None or self.b is None:
            self.alignment = None
            self.gap.content = ""
            return
        ra, rb = self.a.recording, self.b.recording
        self.alignment = align_at(ra.marks, rb.marks, self.align_choice.value, float(self.offset.value),
                                  ra.start_s, rb.start_s)
        if ra.trigger_s is not None and rb.trigger_s is not None:
            gap = self.alignment.a_time(rb.trigger_s) - ra.trigger_s
            self.gap.content = (f"B's trigger comes **{abs(gap) * 1e3:.1f} ms {'after' if gap >= 0 else 'before'}** "
                                f"A's on this clock (A at {ra.trigger_s:.3f} s, B at {rb.trigger_s:.3f} s).")
        else:
            self.gap.content = "One of them has no trigger switch to compare."
        self._changed()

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

    def _changed(self) -> None:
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
        fresh = self._drawn != (t, revision)
        if not fresh and now < self._next_plot:
            return
        if not player.playing and self.play_button.label != "Play":
            self.play_button.label = "Play"  # it stopped at the end
        with self.client.atomic():
            if fresh:
                self._setting_time = True
                self.timeline.value = round(t, 3)
                self._setting_time = False
                self._draw_side("a", a, t, self.scene_a, self.a_image, self.a_status)
                if b is not None and alignment is not None:
                    self._draw_side("b", b, alignment.b_time(t), self.scene_b, self.b_image, self.b_status)
                self.link.content = f"**Link to this view:** `{self.link_to(t)}`"
            if now >= self._next_plot:
                self._next_plot = now + PLOT_EVERY_S
                self._draw_plots(a, b, alignment, t)
        self._drawn = (t, revision)

    def _draw_side(self, key: str, side: Side, t: float, view: SceneView, image, status) -> None:
        rec = side.recording
        phase, seen, true = rec.state_at(t)
        shown = rec.image_at(t)
        if shown is not None and shown[1] != self._image_time[key]:
            image.image = shown[0]
            self._image_time[key] = shown[1]
        if side.scene is not None:
            frame = side.scene.at(t)
            if frame is not None:
                view.show(frame)
        before = [m for m in rec.marks if m.time_s <= t and m.kind in ("switch", "crease", "slip")]
        last = f" · last: {before[-1].label} at {before[-1].time_s:.3f} s" if before else ""
        shape = true or seen or "—"
        status.content = (f"**{key.upper()}** {rec.label} · t = {t:.3f} s · phase **{phase or '—'}** · "
                          f"shape **{shape}**" + (f" (camera: {seen})" if seen and seen != true else "") + last)

    def _draw_plots(self, a: Side, b: Side | None, alignment, t: float) -> None:
        ra = a.recording
        edge = ra.edge
        t_a = ra.traces.time_s
        y_a = ra.bend(edge)
        y_b = np.full(len(t_a), np.nan)
        diff = np.full(len(t_a), np.nan)
        b_switch = np.full(len(t_a), np.nan)
        if b is not None and alignment is not None:
            rb = b.recording
            c = compare(t_a, y_a, rb.traces.time_s, rb.bend(edge), alignment, ra.trigger_s, rb.trigger_s)
            y_b, diff = c.b, c.difference
            if rb.trigger_s is not None:
                b_switch = _mark(t_a, y_b, alignment.a_time(rb.trigger_s))
        now = _mark(t_a, y_a, t)
        a_switch = _mark(t_a, y_a, ra.trigger_s) if ra.trigger_s is not None else np.full(len(t_a), np.nan)
        keep = _decimate(len(t_a), PLOT_POINTS, [np.isfinite(x) for x in (now, a_switch, b_switch)])
        if len(t_a):
            self.bend_plot.data = tuple(x[keep] for x in (t_a, y_a, y_b, diff, now, a_switch, b_switch))
        j = ra.joints
        if len(j.time_s) and j.names:
            k = _decimate(len(j.time_s), PLOT_POINTS)
            names = j.names[:len(JOINT_COLORS)]
            series = ({"label": "t (s)"}, *({"label": n, "stroke": c, "width": 1.5} for n, c in zip(names, JOINT_COLORS)))
            if tuple(self.joint_plot.series) != series:
                self.joint_plot.series = series
            self.joint_plot.data = (j.time_s[k], *(j.position[k, i] for i in range(len(names))))

    def link_to(self, t: float) -> str:
        q = {"a": self.a.session_id if self.a else None}
        if self.b is not None:
            q["b"] = "fit" if self._b_is_fit else "sim" if self._b_is_sim else self.b.session_id
            if self._b_is_fit:
                q["fit"] = ",".join(n for n, box in self.fit_boxes.items() if box.value)
            q["align"] = self.align_choice.value
            if abs(float(self.offset.value)) > 1e-9:
                q["offset"] = f"{float(self.offset.value):.3f}"
        q["t"] = f"{t:.3f}"
        return "/replay?" + urlencode({k: v for k, v in q.items() if v is not None})

    # ----------------------------------------------------------------------- export

    def export(self) -> None:
        if self.a is None or self.player is None:
            self._say("Open a recording first.")
            return
        t = self.player.time_s()
        png = comparison_png(self.a.recording, self.b.recording if self.b else None, self.alignment, t)
        self.client.send_file_download(f"paperviz-{self.a.session_id}-{t:.3f}s.png", png, save_immediately=True)
        self._say(f"Exported the comparison at t = {t:.3f} s.")

    def close(self) -> None:
        self.closed = True


def fit_summary(result: FitResult) -> str:
    """The fitted values and the residual before and after, as the page shows them."""
    rows = ["| parameter | default | fitted | ± 1 s.e. |", "|---|---|---|---|"]
    for n in result.params:
        p, sigma = PARAMETERS[n], result.uncertainty[n]
        unit = f" {p.unit}" if p.unit else ""
        rows.append(f"| {n} | {result.start[n]:.4g}{unit} | **{result.values[n]:.4g}**{unit} | "
                    f"{'—' if sigma is None else f'{sigma:.2g}'} |")

    def residual(r) -> str:
        trig = "".join(f", trigger {k} {'none' if v is None else f'{v:+.0f} ms'}" for k, v in r.trigger_ms.items())
        return f"RMS bend {r.rms_rad:.3f} rad{trig}"

    state = "converged" if result.converged else "stopped at the evaluation limit"
    return (f"**Fitted to A** ({result.evaluations} trials, {result.wall_s:.0f} s, {state}):\n\n" + "\n".join(rows)
            + f"\n\n**Residual** (A against the simulation with A's switches): before {residual(result.before)}; "
            f"**after {residual(result.after)}**.\n\nShown as B: the simulation with these parameters, its own "
            "camera deciding its switches.")


def _label(s) -> str:
    return f"{s.summary.label or s.id} [{s.id[:8]}]"


def _mark(t: np.ndarray, y: np.ndarray, at: float | None) -> np.ndarray:
    out = np.full(len(t), np.nan)
    if at is not None and len(t):
        i = int(np.argmin(np.abs(t - at)))
        out[i] = y[i] if np.isfinite(y[i]) else 0.0
    return out


def _decimate(n: int, points: int, keep_also: list[np.ndarray] = ()) -> np.ndarray:
    idx = np.arange(0, n, max(1, n // max(1, points)))
    extra = [np.flatnonzero(k) for k in keep_also]
    return np.unique(np.concatenate([idx, *extra, [n - 1] if n else []]).astype(int)) if n else idx


def _float(text, default):
    try:
        value = float(text)
    except (TypeError, ValueError):
        return default
    return value if np.isfinite(value) else default


def _empty(n: int):
    return tuple(np.zeros(1) if i == 0 else np.full(1, np.nan) for i in range(n))


def _blank():
    return np.full((300, 400, 3), 40, dtype=np.uint8)
