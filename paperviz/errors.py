"""One error tree for the whole library: every failure says what was wrong and with which input."""

from __future__ import annotations


class PaperVizError(Exception):
    """Root of every error paperviz raises on purpose."""


class InvalidParameter(PaperVizError, ValueError):
    """A parameter is outside its allowed range."""

    def __init__(self, name: str, value: object, allowed: str) -> None:
        self.name = name
        self.value = value
        self.allowed = allowed
        super().__init__(f"invalid {name}={value!r}: must be {allowed}")


class SimulationDiverged(PaperVizError):
    """The sheet state became non-finite or blew up."""

    def __init__(self, step: int, reason: str) -> None:
        self.step = step
        self.reason = reason
        super().__init__(f"simulation diverged at step {step}: {reason}")


class FrameError(PaperVizError, ValueError):
    """A camera frame that the vision pipeline cannot use (wrong shape, dtype or size)."""

    def __init__(self, what: str, expected: str) -> None:
        self.what = what
        self.expected = expected
        super().__init__(f"bad frame: {what}; expected {expected}")
