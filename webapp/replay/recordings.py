"""The replay page's recordings: the list of stored sessions with its filters, the choice of A
and of what B is, an upload, and a session opened as one side (its recording and, simulated,
its 3D scene)."""

from __future__ import annotations

import dataclasses
import functools
import io
import json
import logging
from pathlib import Path
from typing import TYPE_CHECKING

import viser

from paperviz.errors import PaperVizError
from paperviz.log.errors import LogError
from paperviz.log.reader import read_summary
from paperviz.replay.display import RecordingScene
from paperviz.replay.naming import parameters_text, stored_text
from paperviz.replay.recording import Recording
from webapp.replay.opened import Once

if TYPE_CHECKING:
    from webapp.sessions import Session, SessionStore

log = logging.getLogger("paperviz.replay")

NOTHING, SIMULATION = "(nothing)", "a simulation with A's parameters"
FITTED = "a simulation with fitted parameters"
ANY = "any"
SHOWN = 40  # rows of the list; the filters narrow the rest


@dataclasses.dataclass
class Side:
    """A recording shown on one side: its view in 3D (simulated ones) and its session."""

    recording: Recording
    session_id: str
    scene: RecordingScene | None


def open_side(store: "SessionStore", session: "Session") -> Side:
    """A session opened for replay (a robot's raw bag: the log converted from it); opened once
    per version of its file (the store's reader of it) and shared by the pages showing it."""
    reader = store.reader(session)
    return OPENED.get((session.id, id(reader)), lambda: _open_side(reader, session))


OPENED: Once[Side] = Once(kept=8)  # the sides last opened (a side holds its reader: ids stay unique)


def _open_side(reader, session: "Session") -> Side:
    recording = Recording(reader.path, reader)
    scene = None
    if recording.simulated and recording.summary.has("/sheet/state"):
        try:
            scene = RecordingScene(recording)
        except (PaperVizError, ValueError, TypeError) as err:
            log.warning("replay: no 3D view of %s: %s", session.id, err)
    return Side(recording, session.id, scene)


def label(s: "Session") -> str:
    """A session's name in the dropdowns: its label, for a run when it was stored and the
    parameters it ran with (two runs of one operation are told apart), and its id's start."""
    return " · ".join(x for x in (s.summary.label or s.id, _stored(s), parameters_text(_config(s))) if x) \
        + f" [{s.id[:8]}]"


def _stored(s: "Session") -> str:
    """"run 03:14:05" (when it was stored); "" for a sample or an upload (not made here)."""
    if s.kind != "run":
        return ""
    try:
        return "run " + stored_text(s.path.stat().st_mtime)
    except OSError:
        return ""


def _config(s: "Session") -> dict | None:
    """A simulated session's TrialConfig fields (None for a robot's recording)."""
    if s.summary.source != "simulator":
        return None
    try:
        st = s.path.stat()
    except OSError:
        return None
    return _recorded_config(s.path, st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=1024)
def _recorded_config(path: Path, size: int, mtime_ns: int) -> dict | None:
    """The config in a log's metadata, read once per version of the file (its size and time)."""
    try:
        value = json.loads(read_summary(path).metadata.get("config") or "null")
    except (LogError, PaperVizError, OSError, ValueError):
        return None
    return value if isinstance(value, dict) else None


class RecordingsPanel:
    """The "Recordings" folder: filters (operation, outcome, source), A, "Compare with", Open,
    an upload and the list; the page wires Open and the upload."""

    def __init__(self, gui: viser.GuiApi, store: "SessionStore") -> None:
        self.store = store
        self._by_label: dict[str, "Session"] = {}
        with gui.add_folder("Recordings"):
            self.f_operation = gui.add_dropdown("Operation", (ANY, "two-handed", "one-handed"), initial_value=ANY)
            self.f_outcome = gui.add_dropdown("Outcome", (ANY, "success", "failure"), initial_value=ANY)
            self.f_source = gui.add_dropdown("Source", (ANY, "simulator", "hardware"), initial_value=ANY)
            self.pick_a = gui.add_dropdown("A", ("(none)",), initial_value="(none)")
            self.pick_b = gui.add_dropdown("Compare with", (NOTHING, SIMULATION, FITTED), initial_value=NOTHING)
            self.open_button = gui.add_button("Open", icon=viser.Icon.PLAYER_PLAY)
            self.upload = gui.add_upload_button("Upload .mcap", icon=viser.Icon.UPLOAD, mime_type=".mcap")
            self.listing = gui.add_markdown("")

    @property
    def filters(self) -> tuple:
        return (self.f_operation, self.f_outcome, self.f_source)

    def _sessions(self) -> list["Session"]:
        op, oc, src = self.f_operation.value, self.f_outcome.value, self.f_source.value

        def keep(s) -> bool:
            d = s.summary
            won = "success" if d.success else "failure" if d.success is False else "unknown"
            return ((op == ANY or d.operation == op) and (src == ANY or d.source == src)
                    and (oc == ANY or won == oc))
        return self.store.list(keep)

    def refresh(self) -> None:
        """List the sessions the filters keep, in the list and both dropdowns."""
        sessions = self._sessions()
        self._by_label = {label(s): s for s in sessions}
        labels = tuple(self._by_label) or ("(none)",)
        if self.pick_a.value not in labels:
            self.pick_a.value = labels[0]
        self.pick_a.options = labels
        self.pick_b.options = (NOTHING, SIMULATION, FITTED, *self._by_label)
        rows = ["| recording | kind | source |", "|---|---|---|"]
        for s in sessions[:SHOWN]:
            source = (s.summary.source or "?") + (", synthetic" if s.summary.synthetic else "")
            params = parameters_text(_config(s))
            rows.append(f"| {s.summary.label or s.id}{f' · {params}' if params else ''} | {_stored(s) or s.kind} "
                        f"| {source} |")
        more = f"\n\n… and {len(sessions) - SHOWN} more (filter above)" if len(sessions) > SHOWN else ""
        self.listing.content = ("\n".join(rows) + more) if sessions else "No recording matches the filters."

    def store_upload(self, file) -> "Session":
        """Store an uploaded file and pick it as A."""
        session = self.store.add_upload(io.BytesIO(file.content), file.name)
        self.refresh()
        self.pick_a.value = label(session)
        return session

    def chosen(self) -> tuple["Session | None", "Session | None", str]:
        """(A's session, B's when B is a recording, what "Compare with" says)."""
        choice = self.pick_b.value
        sb = None if choice in (NOTHING, SIMULATION, FITTED) else self._by_label.get(choice)
        return self._by_label.get(self.pick_a.value), sb, choice

    def show_a(self, session: "Session") -> None:
        if label(session) in self.pick_a.options:
            self.pick_a.value = label(session)

    def show_b(self, session: "Session | None") -> None:
        if session is not None and label(session) in self.pick_b.options:
            self.pick_b.value = label(session)
