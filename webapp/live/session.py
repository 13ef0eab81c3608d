"""One browser tab of the live demo: what its buttons do.

Each tab (a viser client) gets a `LiveSession`, made by the hub with the server's pool of
simulations and the Broadcast the hub keeps for the tab. Run takes a simulation slot and
starts a trial in a worker process with the widgets' values (webapp/live/page.py, checked
first); the worker plays it at the chosen speed and sends display frames through the tab's
WorkerChannel (channel.py), which the session publishes to its Broadcast (feed.py), drawn by
every view subscribed (view.py: its own, and the tabs watching it). A tab over the cap is
told why and may watch a running simulation. A closed tab stops its simulation and gives the
slot back.
"""

from __future__ import annotations

import logging
from typing import Any, Callable

import viser

from paperviz.view.display import DisplayFrame, SceneSetup
from paperviz.view.preview import preview
from webapp.live.channel import State, WorkerChannel
from webapp.live.feed import Broadcast, RunState
from webapp.live.legend import AT_CAP
from webapp.live.page import READY, LivePage, Refused
from webapp.live.view import RunView
from webapp.simulations import AtCapacity, Simulations
from webapp.ui.page import Guard

log = logging.getLogger("paperviz.live")


class LiveSession:
    """The live demo in one tab (see the module docstring).

    find(label): the Broadcast of a running simulation another tab offers by that label (None
    if it is gone); changed(): the watch lists may have changed (a run started or ended)."""

    def __init__(self, client: viser.ClientHandle, simulations: Simulations, broadcast: Broadcast,
                 find: Callable[[str], Broadcast | None], changed: Callable[[], None]) -> None:
        self.client = client
        self.id = client.client_id
        self.simulations = simulations
        self.broadcast = broadcast
        self._find = find
        self._changed = changed
        self.paused = False
        self.closed = False
        self._watched: Broadcast | None = None
        self.page = LivePage(client)
        # The widgets others set: the status line, the speed, the hub's list of runs to watch.
        self.status, self.speed, self.watch_choice = self.page.status, self.page.speed, self.page.watch_choice
        self.view = RunView(client, self.page, self._lost)
        broadcast.open(self, self.view)
        self.channel = WorkerChannel(simulations, f"tab {self.id}", self)
        self.guard = Guard(self.status.say, log, f"live: tab {self.id}")
        self._wire()
        self.guard(self.show_setup)

    def _wire(self) -> None:
        p, on = self.page, self.guard.on
        p.run_button.on_click(on(self.start))
        p.pause_button.on_click(on(self.toggle_pause))
        p.step_button.on_click(on(self.step))
        p.reset_button.on_click(on(self.reset))
        p.reset_view_button.on_click(on(lambda: self.view.scene.frame(self.client, again=True)))
        p.watch_button.on_click(on(self.watch))
        p.speed.on_update(on(self._send_speed))
        for name, button in p.what_if_buttons.items():
            button.on_click(on(lambda n=name: self.start(n)))

    # -- what the hub and the tests read

    @property
    def run(self) -> RunState | None:
        return self.broadcast.run

    @property
    def worker(self) -> Any:
        return self.channel.worker

    @property
    def running(self) -> bool:
        """Its simulation plays (others may watch it)."""
        return self.channel.worker is not None and self.run is not None

    @property
    def watching(self) -> "LiveSession | None":
        w = self._watched
        return w.owner if w is not None else None

    # -- the buttons

    def start(self, preset: str | None = None) -> None:
        """Run: a new trial with the widgets' values (a what-if preset sets them first)."""
        if preset is not None:
            self.page.show_preset(preset)
        try:
            request = self.page.request()
        except Refused as err:
            self.status.say(f"**The simulation refused:** {err}")
            return
        self.stop_watching()
        if self.channel.state is State.IDLE:
            self.status.say("Starting a simulation…" if self.simulations.warm.is_set()
                            else "Compiling the simulation's kernels (the first start takes about a minute)…")
        try:
            self.channel.start(request)
        except AtCapacity as err:
            self.status.say(AT_CAP.format(cap=err.cap))
            self._changed()
            return
        if self.closed:
            return
        self.paused = False
        self.page.pause_button.label = "Pause"
        self.page.pause_button.disabled = False
        self.page.step_button.disabled = False
        self._changed()

    def toggle_pause(self) -> None:
        if self.channel.worker is None:
            return
        self.paused = not self.paused
        self.channel.send("pause" if self.paused else "resume")
        p = self.page
        p.pause_button.label = "Resume" if self.paused else "Pause"
        p.pause_button.icon = viser.Icon.PLAYER_PLAY if self.paused else viser.Icon.PLAYER_PAUSE

    def step(self) -> None:
        if self.channel.worker is None:
            return
        self.paused = True
        self.page.pause_button.label = "Resume"
        self.page.pause_button.icon = viser.Icon.PLAYER_PLAY
        self.channel.send("step")

    def _send_speed(self) -> None:
        self.channel.send("speed", float(self.page.speed.value))

    def reset(self) -> None:
        """Stop the run and clear the scene and plots."""
        self.stop_watching()
        self.channel.stop()
        self.broadcast.clear()
        self.show_setup()  # the scene back to the set-up the controls show
        self.page.reset_plots()
        self.page.pause_button.disabled = self.page.step_button.disabled = True
        self.status.say(READY)
        self._changed()

    def show_setup(self) -> None:
        """Draw the set-up of the trial the controls show (the sheet, hand and camera), framed."""
        self.view.show_setup(*preview(self.page.trial.options().to_config()))

    def watch(self) -> None:
        target = self._find(self.page.watch_choice.value)
        shown = target.run if target is not None else None
        if target is None or target is self.broadcast or shown is None:
            self.status.say("That simulation has ended; pick another or start one.")
            return
        self.channel.stop()
        self.stop_watching()
        self._watched = target
        self.view.watching_id = target.id
        self.status.say(f"Watching **tab {target.id}** ({shown.label}).")
        target.watch(self.view)  # a run with frames redraws the status: whose, the time, the samples
        self._changed()

    def stop_watching(self) -> None:
        target, self._watched = self._watched, None
        self.view.watching_id = None
        if target is not None:
            target.unwatch(self.view)

    def close(self) -> None:
        """The tab went away: stop its simulation now and let its watchers know."""
        self.closed = True
        self.status.close()
        self.view.closed = True
        self.stop_watching()
        self.channel.close()
        self.broadcast.end(f"Tab {self.id} closed; its simulation stopped. Start one of your own.")

    def _lost(self, broadcast: Broadcast, text: str) -> None:
        """A run this tab watched is gone."""
        if self._watched is broadcast:
            self._watched = None
            self.view.watching_id = None
        self.status.say(text)

    # -- what the channel says (ChannelEvents)

    def started(self, setup: SceneSetup, label: str) -> None:
        run = self.broadcast.start(setup, label)
        self.status.say(f"Running: {run.label}.")
        self._changed()

    def frame(self, frame: DisplayFrame) -> None:
        self.broadcast.frame(frame)

    def result(self, result: dict) -> None:
        self.broadcast.result(result)

    def refused(self, message: str) -> None:
        self.status.say(f"**The simulation refused:** {message}")

    def exited(self, why: str) -> None:
        self.status.say(f"**The simulation stopped:** {why}. Start again for a new one.")
        # They watch a simulation that is gone: say so, as a closed tab does.
        self.broadcast.end(f"**Tab {self.id}'s simulation stopped:** {why}. Start one of your own.")

    def changed(self) -> None:
        self._changed()
