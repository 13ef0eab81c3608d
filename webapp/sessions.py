"""The recordings the replay page lists: the shipped samples, every run, every upload.

They live in the data directory: samples as `<data>/<name>.mcap` (their id is the name),
headless runs as `<data>/runs/<id>.mcap`, uploads as `<data>/uploads/<id>.mcap` (ids of 32
hex digits). An id is only ever looked up in the listing, never joined into a path, so
`../`, encoded traversal, absolute paths and unknown ids simply are not found.

Uploads are written to a temporary folder in the uploads folder (under the name their owner
gave them), validated (an MCAP file that reads whole: not truncated, not corrupt), converted
when they are a robot's raw rosbag2 (see paperviz.log.ros2), and only then renamed into place
under a random id
(`secrets.token_hex(16)`): nothing half-written is ever listed, and an id says nothing of
the file, so knowing a file does not give the id of someone's upload of it (the same file
uploaded twice is two sessions, each deletable on its own). Summaries are cached by file
size and modification time, so a listing of hundreds of files reads each file once.
"""

from __future__ import annotations

import hashlib
import logging
import os
import re
import secrets
import shutil
import tempfile
import threading
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Callable

from paperviz.errors import PaperVizError
from paperviz.log.decode import check_message
from paperviz.log.errors import LogError
from paperviz.log.limits import LimitExceeded
from paperviz.log.payload import MessageError
from paperviz.log.reader import LogReader
from paperviz.log.sessions import SessionSummary, summarize

log = logging.getLogger("paperviz.sessions")

ID = re.compile(r"^[0-9a-f]{32}$")
SAMPLE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")
KINDS = ("sample", "run", "upload")
COPY_BLOCK = 1 << 20
READERS_KEPT = 8  # open readers (each with its chunk cache) kept for the sessions last asked for
NAME_MAX = 200  # bytes of an upload's own file name kept to name it (a disk takes 255)
UNNAMED = "upload.mcap"  # an upload sent without a file name


class UploadRefused(PaperVizError):
    """An upload that is not a recording paperviz can replay; the message says why."""


class UploadTooLarge(UploadRefused):
    def __init__(self, limit_bytes: int) -> None:
        self.limit_bytes = limit_bytes
        super().__init__(f"the file is larger than the upload limit of {limit_bytes / 1e6:.0f} MB")


@dataclass(frozen=True)
class Session:
    id: str
    kind: str  # "sample", "run" or "upload"
    path: Path
    summary: SessionSummary

    def to_dict(self) -> dict:
        """The summary as the API shows it (never the file's path on the server)."""
        d = {k: v for k, v in self.summary.to_dict().items() if k not in ("path", "name")}
        return {"id": self.id, "kind": self.kind, "deletable": self.kind != "sample", **d}


class SessionStore:
    """The sessions under data_dir (see the module docstring)."""

    def __init__(self, data_dir: Path, *, max_upload_bytes: int = 200_000_000) -> None:
        self.data_dir = Path(data_dir)
        self.runs_dir = self.data_dir / "runs"
        self.uploads_dir = self.data_dir / "uploads"
        self.max_upload_bytes = max_upload_bytes
        self._lock = threading.Lock()
        self._cache: dict[Path, tuple[tuple[int, int], SessionSummary | None]] = {}
        self._readers: OrderedDict[Path, tuple[tuple[int, int], LogReader]] = OrderedDict()
        self._converting = threading.Lock()

    # -- listing

    def _files(self) -> list[tuple[str, str, Path]]:
        out = []
        for kind, folder, valid in (("sample", self.data_dir, SAMPLE_NAME), ("run", self.runs_dir, ID),
                                    ("upload", self.uploads_dir, ID)):
            try:
                entries = sorted(folder.glob("*.mcap"))
            except OSError:
                continue
            for p in entries:
                if p.is_file() and valid.match(p.stem):
                    out.append((p.stem, kind, p))
        return out

    def _summary(self, path: Path) -> SessionSummary | None:
        try:
            st = path.stat()
        except OSError:
            return None
        key = (st.st_size, st.st_mtime_ns)
        with self._lock:
            hit = self._cache.get(path)
        if hit is not None and hit[0] == key:
            return hit[1]
        try:
            summary: SessionSummary | None = summarize(path)
        except (LogError, PaperVizError) as err:
            log.warning("sessions: %s is not listed: %s", path.name, err)
            summary = None
        with self._lock:
            self._cache[path] = (key, summary)
        return summary

    def list(self, where: Callable[[Session], bool] | None = None) -> list[Session]:
        """Every readable session (a file that cannot be read is left out, and logged)."""
        out = []
        for sid, kind, path in self._files():
            summary = self._summary(path)
            if summary is not None:
                s = Session(sid, kind, path, summary)
                if where is None or where(s):
                    out.append(s)
        return out

    def get(self, session_id: str) -> Session | None:
        """The session with this id, or None (for any id that is not one listed)."""
        if not isinstance(session_id, str) or not (ID.match(session_id) or SAMPLE_NAME.match(session_id)):
            return None
        for sid, kind, path in self._files():
            if sid == session_id:
                summary = self._summary(path)
                return Session(sid, kind, path, summary) if summary is not None else None
        return None

    def playable(self, session: Session) -> Path:
        """The paperviz log to replay for a session: its own file, or for a robot's raw rosbag2
        (a shipped sample in the robot's own format) the log converted from it, made once and
        kept beside it (or in a temporary folder when the data folder cannot be written)."""
        if session.summary.profile != "ros2":
            return session.path
        digest = hashlib.sha256(session.path.read_bytes()).hexdigest()[:32]
        for folder in (self.data_dir / ".converted", Path(tempfile.gettempdir()) / "paperviz-converted"):
            out = folder / f"{digest}.mcap"
            if out.is_file():
                return out
            try:
                folder.mkdir(parents=True, exist_ok=True)
            except OSError:
                continue
            tmp = folder / f".{digest}.{os.getpid()}.{threading.get_ident()}.mcap"
            with self._converting:  # one conversion at a time; a second asker finds it made
                if out.is_file():
                    return out
                try:
                    from paperviz.log.ros2.upload import convert_for_replay
                    from paperviz.sim.setup import calibration_for

                    convert_for_replay(session.path, tmp, calibrate=calibration_for)
                    os.replace(tmp, out)
                    return out
                except OSError:
                    tmp.unlink(missing_ok=True)
                    continue
                except PaperVizError as err:
                    tmp.unlink(missing_ok=True)
                    raise UploadRefused(f"{session.id} is a ROS 2 bag that cannot be replayed: {_reason(err)}") from None
        raise UploadRefused(f"{session.id} is a ROS 2 bag and no folder can hold its conversion")

    def reader(self, session: Session) -> LogReader:
        """A reader of the session's (playable) file, kept with its chunk cache for the next request."""
        path = self.playable(session)
        st = path.stat()
        key = (st.st_size, st.st_mtime_ns)
        with self._lock:
            hit = self._readers.get(path)
            if hit is not None and hit[0] == key:
                self._readers.move_to_end(path)
                return hit[1]
        reader = LogReader(path)
        with self._lock:
            self._readers[path] = (key, reader)
            while len(self._readers) > READERS_KEPT:
                self._readers.popitem(last=False)
        return reader

    # -- changing

    def delete(self, session: Session) -> None:
        if session.kind == "sample":
            raise UploadRefused("the shipped samples cannot be deleted")
        session.path.unlink(missing_ok=True)
        with self._lock:
            self._cache.pop(session.path, None)
            self._readers.pop(session.path, None)

    def add_upload(self, source: BinaryIO, filename: str = "") -> Session:
        """Store an uploaded file (read from source) as a session: validated, converted if it is
        a raw rosbag2, renamed into place. UploadRefused says why a file is not taken (nothing
        of it is kept), naming the file as its owner named it and no folder of the server's.

        The file waits in a temporary folder of its own under its owner's name (its last part),
        so whatever the reader or the converter says of it (a `paperviz convert my_bag.mcap …`
        to run by hand, the bag's name in the converted log) names the user's file, not a
        temporary one."""
        self.uploads_dir.mkdir(parents=True, exist_ok=True)
        folder = Path(tempfile.mkdtemp(dir=self.uploads_dir, prefix=".upload-"))
        shown = shown_name(filename)
        tmp = folder / (shown or UNNAMED)
        try:
            size = 0
            with open(tmp, "xb") as out:
                while block := source.read(COPY_BLOCK):
                    size += len(block)
                    if size > self.max_upload_bytes:
                        raise UploadTooLarge(self.max_upload_bytes)
                    out.write(block)
            session_id = secrets.token_hex(16)  # random, not the content's hash: see the module docstring
            final = self.uploads_dir / f"{session_id}.mcap"
            try:
                os.replace(self._validated(tmp, shown), final)
            except UploadRefused as err:
                raise UploadRefused(_without(str(err), folder)) from None
            with self._lock:
                self._cache.pop(final, None)
            session = self.get(session_id)
            if session is None:  # pragma: no cover - it was just validated
                raise UploadRefused("the stored file could not be read back")
            return session
        finally:
            shutil.rmtree(folder, ignore_errors=True)

    def _validated(self, path: Path, filename: str) -> Path:
        """The file ready to list: path itself, or a converted copy of a raw rosbag2."""
        name = f"{filename!r} " if filename else "the file "
        try:
            reader = LogReader(path, cache_bytes=0)
            summary = reader.summary()
        except LogError as err:
            raise UploadRefused(f"{name}is not a recording paperviz can read: {_reason(err)}") from None
        if summary.recovered or not summary.indexed:
            raise UploadRefused(f"{name}is damaged or unfinished: {summary.note}")
        try:  # every chunk read once: its CRC, its compression, its records checked, within the limits
            for message in reader.messages():
                check_message(message)
        except (LimitExceeded, MessageError) as err:
            raise UploadRefused(f"{name}is refused: {_reason(err)}") from None
        except LogError as err:
            raise UploadRefused(f"{name}is damaged: {_reason(err)}") from None
        if summary.profile == "ros2":
            return self._converted(path, name)
        try:
            summarize(path)
        except (LogError, PaperVizError) as err:
            raise UploadRefused(f"{name}cannot be listed: {_reason(err)}") from None
        return path

    def _converted(self, path: Path, name: str) -> Path:
        from paperviz.log.ros2.upload import convert_for_replay
        from paperviz.sim.setup import calibration_for

        out = path.with_name(path.stem + "-converted.mcap")
        try:
            convert_for_replay(path, out, calibrate=calibration_for)
        except PaperVizError as err:
            out.unlink(missing_ok=True)
            raise UploadRefused(f"{name}is a ROS 2 bag that could not be converted: {_reason(err)}") from None
        return out


def shown_name(filename: str) -> str:
    """An upload's file name as its owner knows it: its last part (a browser sends only that;
    a hand-made request may send a path), printable, at most NAME_MAX bytes of UTF-8 (a file
    name the disk takes); "" for none."""
    last = filename.replace("\\", "/").rsplit("/", 1)[-1].encode("utf-8", "replace").decode()
    last = "".join(c if c.isprintable() else "_" for c in last)
    while len(last.encode()) > NAME_MAX:
        last = last[:-1]
    last = last.strip()
    return "" if last in ("", ".", "..") else last


def _without(text: str, folder: Path) -> str:
    """text with the server's temporary folder taken out of any path in it (a message that
    quotes a path, such as an OS error's, names the user's file alone)."""
    return text.replace(f"{folder}{os.sep}", "").replace(str(folder), "the upload")


def _reason(err: Exception) -> str:
    """The error in one line; a LogError without its path (a temporary or a server's file)."""
    return " ".join((err.reason if isinstance(err, LogError) else str(err)).split())
