"""Every live tab: a LiveSession per viser client, created when it connects and closed (its
simulation stopped, its slot given back) when it goes away."""

from __future__ import annotations

import logging
import threading

import viser

from webapp.live.session import LiveSession
from webapp.simulations import Simulations

log = logging.getLogger("paperviz.live")


class LiveHub:
    def __init__(self, server: viser.ViserServer, simulations: Simulations) -> None:
        self.server = server
        self.simulations = simulations
        self._lock = threading.Lock()
        self.sessions: dict[int, LiveSession] = {}
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)

    def _connect(self, client: viser.ClientHandle) -> None:
        try:
            session = LiveSession(client, self)
        except Exception:
            log.exception("live: could not set up tab %s", client.client_id)
            return
        with self._lock:
            self.sessions[client.client_id] = session
        self.refresh_watch_lists()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()
        self.refresh_watch_lists()

    def close(self) -> None:
        with self._lock:
            sessions = list(self.sessions.values())
            self.sessions.clear()
        for s in sessions:
            s.close()

    # -- watching

    def running(self) -> list[LiveSession]:
        with self._lock:
            return [s for s in self.sessions.values() if s.worker is not None and s.run is not None]

    @staticmethod
    def label(session: LiveSession) -> str:
        return f"tab {session.id}: {session.run.label}" if session.run is not None else f"tab {session.id}"

    def session_by_label(self, label: str) -> LiveSession | None:
        return next((s for s in self.running() if self.label(s) == label), None)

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
