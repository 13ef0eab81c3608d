"""What a tab's runs look like to every tab showing them, owned by the hub.

`RunState` is what one running trial has shown so far (its set-up, plot history, events, the
last frame and its camera image, the result). `Broadcast` is one tab's stream of runs: the
hub makes one per tab, the tab publishes its runs' messages to it, and every view subscribed
to it (the tab's own first, then the tabs watching it) is drawn from the reader thread that
delivered the message. Watchers follow the tab from run to run until it ends (`end`).

A view is anything with show_run(run), draw(run, frame), draw_result(run) and
lost(broadcast, text) (webapp/live/view.py's RunView).
"""

from __future__ import annotations

import threading
from dataclasses import replace
from typing import Any, Protocol

import numpy as np

from paperviz.view.display import DisplayFrame, SceneSetup
from paperviz.view.plots import PlotHistory
from webapp.ui.page import decode_jpeg


class RunState:
    """What one running trial has shown so far (shared by every view showing it)."""

    def __init__(self, setup: SceneSetup, label: str) -> None:
        self.setup = setup
        self.label = label
        self.history = PlotHistory(setup.straight_bend_rad, setup.watched_edges)
        self.events: list[dict] = []
        self.last: DisplayFrame | None = None
        self.image: np.ndarray | None = None  # the last camera image's (h, w, 3) RGB pixels
        self.result: dict | None = None

    def add(self, frame: DisplayFrame) -> None:
        samples = frame.samples
        if frame.phase in self.setup.setup_phases:  # the set-up's flat sheet is no shape of the trial
            samples = replace(samples, shape=np.full_like(samples.shape, np.nan))
        self.history.add(samples, frame.events)
        self.events.extend(frame.events)
        if frame.image_jpeg is not None:
            self.image = decode_jpeg(frame.image_jpeg)  # once, for every view showing it
        self.last = frame


class View(Protocol):
    def show_run(self, run: RunState) -> None: ...
    def draw(self, run: RunState, frame: DisplayFrame) -> None: ...
    def draw_result(self, run: RunState) -> None: ...
    def lost(self, broadcast: "Broadcast", text: str) -> None: ...


class Broadcast:
    """One tab's runs and the views showing them (made by the hub for tab `id`).

    The tab takes it with open(tab, its own view), then calls start / frame / result / clear
    as its worker's messages come; watch(view) and unwatch(view) are another tab's. owner is
    the tab (what a watcher's `watching` names)."""

    def __init__(self, id: int) -> None:
        self.id = id
        self.owner: Any = None
        self.own: View | None = None
        self.run: RunState | None = None
        self._lock = threading.Lock()
        self._watchers: list[View] = []

    def views(self) -> list[View]:
        with self._lock:
            return [v for v in (self.own, *self._watchers) if v is not None]

    # -- the owner's side

    def open(self, owner: Any, own: View) -> None:
        """The tab and its own view (always drawn, first)."""
        self.owner, self.own = owner, own

    def start(self, setup: SceneSetup, label: str) -> RunState:
        """A new run: every view lays out its scene."""
        run = RunState(setup, label)
        with self._lock:
            self.run = run
        for view in self.views():
            view.show_run(run)
        return run

    def frame(self, frame: DisplayFrame) -> None:
        run = self.run
        if run is None:
            return
        run.add(frame)
        for view in self.views():
            view.draw(run, frame)

    def result(self, result: dict) -> None:
        run = self.run
        if run is not None:
            run.result = result
            for view in self.views():
                view.draw_result(run)

    def clear(self) -> None:
        """No run to show (the tab was reset): the watchers keep their last picture."""
        with self._lock:
            self.run = None

    def end(self, text: str) -> None:
        """The tab's runs are over (it closed, its worker died): every watcher is told `text`
        and let go."""
        with self._lock:
            watchers, self._watchers = self._watchers, []
        for view in watchers:
            view.lost(self, text)

    # -- a watcher's side

    def watch(self, view: View) -> RunState | None:
        """Subscribe a view (it is shown the current run, if any); the run it was shown."""
        with self._lock:
            if view not in self._watchers:
                self._watchers.append(view)
            run = self.run
        if run is not None:
            view.show_run(run)
        return run

    def unwatch(self, view: View) -> None:
        with self._lock:
            if view in self._watchers:
                self._watchers.remove(view)
