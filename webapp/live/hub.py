"""Every live tab: a LiveSession per viser client, created when it connects and closed (its
simulation stopped, its slot given back) when it goes away, and the Broadcast of each tab's
runs, which the other tabs may watch. The hub knows the sessions; a session knows only its
Broadcast and the two callables the hub gives it (find a run to watch, the lists changed)."""

from __future__ import annotations

import logging
import threading

import viser

from webapp.live.feed import Broadcast
from webapp.live.session import LiveSession
from webapp.simulations import Simulations

log = logging.getLogger("paperviz.live")


class LiveHub:
    def __init__(self, server: viser.ViserServer, simulations: Simulations) -> None:
        self.server = server
        self.simulations = simulations
        self._lock = threading.Lock()
        self.sessions: dict[int, LiveSession] = {}
        self.broadcasts: dict[int, Broadcast] = {}
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)

    def _connect(self, client: viser.ClientHandle) -> None:
        broadcast = Broadcast(client.client_id)
        try:
            session = LiveSession(client, self.simulations, broadcast, self.broadcast_by_label,
                                  self.refresh_watch_lists)
        except Exception:
            log.exception("live: could not set up tab %s", client.client_id)
            return
        with self._lock:
            self.sessions[client.client_id] = session
            self.broadcasts[client.client_id] = broadcast
        self.refresh_watch_lists()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
            self.broadcasts.pop(client.client_id, None)
        if session is not None:
            session.close()
        self.refresh_watch_lists()

    def close(self) -> None:
        with self._lock:
            sessions = list(self.sessions.values())
            self.sessions.clear()
            self.broadcasts.clear()
        for s in sessions:
            s.close()

    # -- watching

    def running(self) -> list[LiveSession]:
        with self._lock:
            return [s for s in self.sessions.values() if s.running]

    @staticmethod
    def label(session: LiveSession) -> str:
        run = session.run
        return f"tab {session.id}: {run.label}" if run is not None else f"tab {session.id}"

    def session_by_label(self, label: str) -> LiveSession | None:
        return next((s for s in self.running() if self.label(s) == label), None)

    def broadcast_by_label(self, label: str) -> Broadcast | None:
        """The runs of the running tab offered as `label` (what a tab asks to watch)."""
        session = self.session_by_label(label)
        return session.broadcast if session is not None else None

    def refresh_watch_lists(self) -> None:
        """Offer every tab the simulations it may watch (the others' running ones)."""
        running = self.running()
        with self._lock:
            sessions = list(self.sessions.values())
        for s in sessions:
            options = tuple(self.label(r) for r in running if r is not s) or ("(none)",)
            try:
                s.watch_choice.options = options
            except Exception:  # a tab that is closing
                log.debug("live: watch list of tab %s not updated", s.id)

    def stats(self) -> dict:
        with self._lock:
            sessions = list(self.sessions.values())
        return {
            "clients": len(sessions),
            "simulations": self.simulations.running,
            "cap": self.simulations.cap,
            "tabs": [{"id": s.id, "running": s.worker is not None,
                      "watching": s.watching.id if s.watching is not None else None} for s in sessions],
        }
