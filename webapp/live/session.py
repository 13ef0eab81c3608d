"""One browser tab of the live demo: its controls, its own simulation, its scene and plots.

Each tab (a viser client) gets a `LiveSession`. Run takes a simulation slot from the
server's pool (at most one per core) and starts a trial in a worker process with the
controls' values; the worker plays it at the chosen speed and sends display frames, which
this session draws into its own scene, camera image and plots (and into the views of any
tab watching it). A tab over the cap is told why and may watch a running simulation. A
closed tab stops its simulation and gives the slot back.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

import viser

from paperviz.control.what_if import WHAT_IFS, what_if
from paperviz.paper.spec import PRESETS
from paperviz.trial_setup import SCENARIOS, TRIGGER_MODES
from paperviz.view.display import DisplayFrame, SceneSetup
from paperviz.view.plots import BEND_RANGE_RAD, PlotHistory
from webapp.live.legend import AT_CAP, INTRO, LEGEND
from webapp.live.scene import SceneView
from webapp.live.worker import exit_reason
from webapp.simulations import AtCapacity

if TYPE_CHECKING:
    from webapp.live.hub import LiveHub
    from webapp.live.worker import SimWorker

log = logging.getLogger("paperviz.live")

READY = "Choose a set-up, then start it with the green button."
# A chart is resent whole on every update (uPlot): at most 5 times a second, 300 points each
# (≈ 36 KB), the status line with it. The scene and the camera image go with every frame.
PLOT_EVERY_S = 0.2
PLOT_POINTS = 300
EVENTS_SHOWN = 8
OCCLUSION = {"two-handed": (1.3, 0.3), "one-handed": (1.25, 0.2)}  # a finger hides a dot around the switch
BEND_SERIES = (
    {"label": "t (s)"},
    {"label": "α camera", "stroke": "#1f77b4", "width": 2},
    {"label": "β camera", "stroke": "#d62728", "width": 2},
    {"label": "α true", "stroke": "#1f77b4", "width": 1, "dash": [4, 4]},
    {"label": "β true", "stroke": "#d62728", "width": 1, "dash": [4, 4]},
    {"label": "straight +", "stroke": "#888888", "width": 1, "dash": [2, 3]},
    {"label": "straight −", "stroke": "#888888", "width": 1, "dash": [2, 3]},
    {"label": "trigger fired", "stroke": "#f5a623", "width": 0, "points": {"show": True, "size": 7, "fill": "#f5a623"}},
    {"label": "hand switched", "stroke": "#111111", "width": 0,
     "points": {"show": True, "size": 13, "fill": "#2ca02c", "width": 2}},
    {"label": "edge not seen", "stroke": "#e41a1c", "width": 0, "points": {"show": True, "size": 4, "fill": "#e41a1c"}},
)
BEND_SCALES = {"x": {"time": False}, "y": {"range": list(BEND_RANGE_RAD), "auto": False}}
SHAPE_SERIES = ({"label": "t (s)"}, *({"label": k, "stroke": c, "width": 0, "points": {"show": True, "size": 5, "fill": c}}
                                      for k, c in (("A", "#2ca02c"), ("B", "#9467bd"), ("C", "#7f7f7f"),
                                                   ("D", "#ff7f0e"), ("E", "#8c564b"))))
SHAPE_SCALES = {"x": {"time": False}, "y": {"range": [0.5, 5.5], "auto": False}}


class RunState:
    """What one running trial has shown so far (shared with the tabs watching it)."""

    def __init__(self, setup: SceneSetup, label: str) -> None:
        self.setup = setup
        self.label = label
        self.history = PlotHistory(setup.straight_bend_rad, setup.watched_edges)
        self.events: list[dict] = []
        self.last: DisplayFrame | None = None
        self.result: dict | None = None


class LiveSession:
    """The live demo in one tab (see the module docstring)."""

    def __init__(self, client: viser.ClientHandle, hub: "LiveHub") -> None:
        self.client = client
        self.hub = hub
        self.id = client.client_id
        self._lock = threading.RLock()
        # The owner's worker thread (frames), this tab's GUI threads (watch, reset) and other
        # tabs' workers (when watching) all draw here: one at a time.
        self._drawing = threading.RLock()
        self.worker: SimWorker | None = None
        self.run: RunState | None = None
        self.paused = False
        self.watching: LiveSession | None = None
        self.watchers: set[LiveSession] = set()
        self._next_plot = 0.0
        self._pending_label = ""  # the run asked for, named before its worker says it started
        # Starts sent to this tab's worker that it has not answered yet: a run ending then does
        # not give the worker back (Run pressed as the last run ended starts a new one on it).
        self._starting = 0
        self.closed = False
        self.scene = SceneView(client.scene)
        client.camera.position = (0.26, -0.36, 0.2)
        client.camera.look_at = (0.0, -0.02, -0.06)
        self._build_gui()

    # ----------------------------------------------------------------------- the page

    def _build_gui(self) -> None:
        gui = self.client.gui
        gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
        gui.add_markdown(INTRO)
        self.status = gui.add_markdown(READY)
        with gui.add_folder("Trial"):
            self.operation = gui.add_dropdown("Operation", SCENARIOS, initial_value="one-handed",
                                              hint="two hands: D→C→B→C→A (t1, t2); one hand: D→C→E→A (t)")
            self.paper = gui.add_dropdown("Paper", tuple(p for p in PRESETS), initial_value="A4")
            self.orientation = gui.add_dropdown("Gripped edge", ("usual", "short", "long"), initial_value="usual",
                                                hint="which edge lies along x (α); usual: short for two hands, "
                                                     "long for one")
            self.stiffness = gui.add_slider("Bending stiffness ×", 0.3, 3.0, 0.05, 1.0,
                                            hint="scales the paper's bending rigidity (copy paper ≈ 3×10⁻⁴ N·m)")
            self.trigger = gui.add_dropdown("Trigger", TRIGGER_MODES, initial_value="vision",
                                            hint="vision: the camera; predictive: the camera, a hidden dot taken from the sheet "
                                                 "model; open-loop: fixed times; oracle: true curvature")
            self.noise = gui.add_slider("Camera noise σ", 0.0, 20.0, 0.5, 0.0, hint="grey levels of sensor noise")
            self.occlude = gui.add_checkbox("A finger hides a dot", False,
                                            hint="a fingertip covers one printed dot around the switch")
            self.seed = gui.add_number("Seed", 0, min=0, max=2**31 - 1, step=1)
        with gui.add_folder("Playback"):
            self.speed = gui.add_slider("Speed ×", 0.05, 1.0, 0.05, 0.5, hint="slow motion; 1× is real time")
            self.run_button = gui.add_button("Run", color="green", icon=viser.Icon.PLAYER_PLAY)
            self.pause_button = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE, disabled=True)
            self.step_button = gui.add_button("Step one frame", icon=viser.Icon.PLAYER_TRACK_NEXT, disabled=True)
            self.reset_button = gui.add_button("Reset", icon=viser.Icon.REFRESH)
        with gui.add_folder("What if…"):
            gui.add_markdown("Each preset changes one thing and shows a failure the paper describes.")
            self.what_if_buttons = {w.name: gui.add_button(w.title, hint=w.explains) for w in WHAT_IFS}
        with gui.add_folder("Watch another tab", expand_by_default=False):
            self.watch_note = gui.add_markdown("While every simulation slot is busy you can watch one here.")
            self.watch_choice = gui.add_dropdown("Running", ("(none)",), initial_value="(none)")
            self.watch_button = gui.add_button("Watch")
        with gui.add_folder("Events", expand_by_default=True):
            self.events_md = gui.add_markdown("—")
        with gui.add_folder("Legend", expand_by_default=False):
            gui.add_markdown(LEGEND)
        panel = gui.add_panel()
        with panel.add_tab("Camera and curvature", viser.Icon.CAMERA):
            self.image_note = gui.add_markdown("**The camera's view** (what vision sees, 500 fps)")
            self.image = gui.add_image(_blank(), label=None, format="jpeg")
            empty = PlotHistory(0.0)
            self.bend_plot = gui.add_uplot(data=empty.bend_series(), series=BEND_SERIES, scales=BEND_SCALES,
                                           title="Edge bend (rad) over time (s)", aspect=1.5)
            self.shape_plot = gui.add_uplot(data=empty.shape_series(), series=SHAPE_SERIES, scales=SHAPE_SCALES,
                                            title="Shape over time: A (top) … E (bottom)", aspect=2.4)
        panel.dock_right()
        panel.set_width(400)
        gui.main_panel.dock_left()
        gui.main_panel.set_width(340)
        self.run_button.on_click(lambda _: self._guard(self.start))
        self.pause_button.on_click(lambda _: self._guard(self.toggle_pause))
        self.step_button.on_click(lambda _: self._guard(self.step))
        self.reset_button.on_click(lambda _: self._guard(self.reset))
        self.watch_button.on_click(lambda _: self._guard(self.watch))
        self.speed.on_update(lambda _: self._guard(self._send_speed))
        for name, button in self.what_if_buttons.items():
            button.on_click(lambda _, n=name: self._guard(lambda: self.start(n)))

    def _guard(self, action) -> None:
        """GUI callbacks run in a thread pool: an error becomes a message on the page."""
        try:
            action()
        except Exception as err:  # noqa: BLE001 - shown to the user, logged for us
            log.exception("live: tab %s", self.id)
            self._say(f"**Something went wrong:** {err}")

    def _say(self, text: str) -> None:
        if not self.closed:
            self.status.content = text

    def config(self, preset: str | None = None) -> dict:
        """The trial's parameters from the controls (a what-if preset sets its own)."""
        if preset is not None:
            return asdict(what_if(preset).trial_config(seed=int(self.seed.value)))
        orientation = None if self.orientation.value == "usual" else self.orientation.value
        scenario = self.operation.value
        return {
            "scenario": scenario, "trigger": self.trigger.value, "paper": self.paper.value,
            "seed": int(self.seed.value), "noise_sigma": float(self.noise.value),
            "stiffness_factor": float(self.stiffness.value), "orientation": orientation,
            "occlusion": OCCLUSION[scenario] if self.occlude.value else None,
        }

    # ----------------------------------------------------------------------- controls

    def start(self, preset: str | None = None) -> None:
        """Run: a new trial with the controls' values (or a what-if preset)."""
        config = self.config(preset)
        self.stop_watching()
        with self._lock:
            worker = self.worker
            if worker is not None:
                self._starting += 1  # before a result can give this worker back (_on_worker)
        if worker is None:
            try:
                self._say("Starting a simulation…" if self.hub.simulations.warm.is_set()
                          else "Compiling the simulation's kernels (the first start takes about a minute)…")
                worker = self.hub.simulations.acquire(f"tab {self.id}", self._on_worker)
            except AtCapacity as err:
                self._say(AT_CAP.format(cap=err.cap))
                self.hub.refresh_watch_lists()
                return
            with self._lock:
                # Closed meanwhile, or Run pressed twice (a second start won): give this one back.
                if self.closed or self.worker is not None:
                    self.hub.simulations.release(worker)
                    return
                self.worker = worker
                self._starting += 1
        self.paused = False
        self.pause_button.label = "Pause"
        label = f"{config['scenario']}, {config['paper']}, {config['trigger']}" + (f" ({preset})" if preset else "")
        self._pending_label = label
        worker.send("start", {"config": config, "what_if": preset, "speed": float(self.speed.value)})
        self.pause_button.disabled = False
        self.step_button.disabled = False
        self.hub.refresh_watch_lists()

    def toggle_pause(self) -> None:
        w = self.worker
        if w is None:
            return
        self.paused = not self.paused
        w.send("pause" if self.paused else "resume")
        self.pause_button.label = "Resume" if self.paused else "Pause"
        self.pause_button.icon = viser.Icon.PLAYER_PLAY if self.paused else viser.Icon.PLAYER_PAUSE

    def step(self) -> None:
        w = self.worker
        if w is None:
            return
        self.paused = True
        self.pause_button.label = "Resume"
        self.pause_button.icon = viser.Icon.PLAYER_PLAY
        w.send("step")

    def _send_speed(self) -> None:
        if self.worker is not None:
            self.worker.send("speed", float(self.speed.value))

    def reset(self) -> None:
        """Stop the run and clear the scene and plots."""
        self.stop_watching()
        self._release()
        with self._lock:
            self.run = None
        with self._drawing:
            self.scene.clear()
        empty = PlotHistory(0.0)
        self.bend_plot.data = empty.bend_series()
        self.shape_plot.data = empty.shape_series()
        self.events_md.content = "—"
        self.pause_button.disabled = self.step_button.disabled = True
        self._say(READY)

    def watch(self) -> None:
        target = self.hub.session_by_label(self.watch_choice.value)
        if target is None or target is self or target.run is None:
            self._say("That simulation has ended; pick another or start one.")
            return
        self._release()
        with target._lock:
            target.watchers.add(self)
            run = target.run
        self.watching = target
        self._show_run(run)
        self._say(f"Watching **tab {target.id}** ({run.label}).")

    def stop_watching(self) -> None:
        target, self.watching = self.watching, None
        if target is not None:
            with target._lock:
                target.watchers.discard(self)

    def _release(self, clean: bool = True, unless_starting: bool = False) -> None:
        """Give this tab's worker back (unless_starting: not if a start is on its way to it)."""
        with self._lock:
            if unless_starting and self._starting:
                return
            worker, self.worker = self.worker, None
            self._starting = 0
        if worker is not None:
            if clean:
                worker.send("stop")
            self.hub.simulations.release(worker, clean=clean)
            self.hub.refresh_watch_lists()

    def close(self) -> None:
        """The tab went away: stop its simulation now and let its watchers know."""
        self.closed = True
        self.stop_watching()
        with self._lock:
            watchers = list(self.watchers)
            self.watchers.clear()
        self._release()
        for w in watchers:
            w.watching = None
            w._say(f"Tab {self.id} closed; its simulation stopped. Start one of your own.")

    # ----------------------------------------------------------------------- the worker's messages

    def _on_worker(self, worker: "SimWorker", kind: str, payload: Any) -> None:
        if worker is not self.worker:
            return  # a message from a worker this tab already gave back
        if kind == "started":
            run = RunState(payload, self._pending_label)
            with self._lock:
                self._starting = max(0, self._starting - 1)
                self.run = run
            for view in self._views():
                view._show_run(run)
            self._say(f"Running: {run.label}.")
            self.hub.refresh_watch_lists()
        elif kind == "frame":
            run = self.run
            if run is None:
                return
            run.history.add(payload.samples, payload.events)
            run.events.extend(payload.events)
            run.last = payload
            for view in self._views():
                view._draw(run, payload)
        elif kind == "result":
            # The worker goes back first, so a Run pressed on seeing the result gets a worker
            # (it is kept when a start is already on its way to it: that run follows).
            self._release(unless_starting=True)
            run = self.run
            if run is not None:
                run.result = payload
                for view in self._views():
                    view._draw_result(run)
        elif kind == "error":
            with self._lock:
                self._starting = max(0, self._starting - 1)
            self._say(f"**The simulation refused:** {payload}")
        elif kind == "exited":
            why = exit_reason(payload)
            self._say(f"**The simulation stopped:** {why}. Start again for a new one.")
            with self._lock:
                self.worker = None
                watchers = list(self.watchers)
                self.watchers.clear()
            for w in watchers:  # they watch a simulation that is gone: say so, as a closed tab does
                w.watching = None
                w._say(f"**Tab {self.id}'s simulation stopped:** {why}. Start one of your own.")
            self.hub.simulations.release(worker, clean=False)
            self.hub.refresh_watch_lists()

    def _views(self) -> list["LiveSession"]:
        with self._lock:
            return [self, *self.watchers]

    # ----------------------------------------------------------------------- drawing

    def _show_run(self, run: RunState) -> None:
        with self._drawing:
            self.scene.build(run.setup, run.last)
            self._next_plot = 0.0
            if run.last is not None:
                self._draw(run, run.last)

    def _draw(self, run: RunState, f: DisplayFrame) -> None:
        if self.closed:
            return
        with self._drawing, self.client.atomic():
            self.scene.show(f)
            if f.image_jpeg is not None:
                _set_jpeg(self.image, f.image_jpeg)
            now = time.monotonic()
            if now >= self._next_plot:
                self._next_plot = now + PLOT_EVERY_S
                self.bend_plot.data = run.history.bend_series(PLOT_POINTS)
                self.shape_plot.data = run.history.shape_series(PLOT_POINTS)
                events = _events_text(run.events)
                if events != self.events_md.content:
                    self.events_md.content = events
                seen = f" (camera: {f.seen_shape})" if f.seen_shape else ""
                who = "" if self.watching is None else f"watching tab {self.watching.id} · "
                self.status.content = (f"{who}**{run.label}** · t = {f.time_s:.3f} s · phase **{f.phase}** · "
                                       f"shape **{f.shape}**{seen} · {len(run.history)} samples")

    def _draw_result(self, run: RunState) -> None:
        if self.closed:
            return
        r = run.result
        with self._drawing, self.client.atomic():
            self.bend_plot.data = run.history.bend_series(PLOT_POINTS)
            self.shape_plot.data = run.history.shape_series(PLOT_POINTS)
            self.events_md.content = _events_text(run.events)
            seq = " → ".join(r["shape_sequence"])
            shape = run.last.shape if run.last is not None else "?"
            verdict = "**Success**" if r["success"] else f"**Failure: {r['failure']}**"
            self.status.content = (f"{verdict} · {run.label} · shape **{shape}** · {seq} · "
                                   f"{r['timings']['sim_s']:.2f} s simulated · {len(run.history)} samples. "
                                   "Change a setting and start one again.")
            self.pause_button.disabled = self.step_button.disabled = True


def _events_text(events: list[dict]) -> str:
    shown = [e for e in events if e["kind"] != "shape"][-EVENTS_SHOWN:]
    if not shown:
        return "—"
    return "\n".join(f"- `{e['time_s']:.3f} s` {e['message']}" for e in shown)


def _blank():
    import numpy as np

    return np.full((300, 400, 3), 40, dtype=np.uint8)


def _set_jpeg(handle: viser.GuiImageHandle, data: bytes) -> None:
    """Show JPEG bytes the worker already encoded (viser's image setter would decode nothing
    but re-encode the array: its `_data` / `_format` props are what goes to the browser)."""
    handle._format = "jpeg"
    handle._data = data


