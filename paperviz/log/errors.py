"""What can go wrong with a log file, as one exception type a person can act on."""

from __future__ import annotations

from pathlib import Path

from paperviz.errors import PaperVizError


class LogError(PaperVizError):
    """A log file that cannot be read (or written) as asked: path, what is wrong, and what
    to do about it when there is something to do."""

    def __init__(self, path: str | Path, problem: str, hint: str = "") -> None:
        self.path = str(path)
        self.problem = problem
        self.hint = hint
        super().__init__(f"{self.path}: {problem}" + (f" ({hint})" if hint else ""))

    @property
    def reason(self) -> str:
        """What is wrong (and what to do) without the file's path: for an answer to someone who
        does not know where the file lies, such as a web server's client (the path is the
        server's own, or a temporary file's)."""
        return self.problem + (f" ({self.hint})" if self.hint else "")


class BagImportError(LogError):
    """A bag that cannot be imported: names the topic and the cause."""

    def __init__(self, path: str | Path, topic: str, cause: str) -> None:
        self.topic = topic
        self.cause = cause
        super().__init__(path, f"topic {topic!r}: {cause}")
