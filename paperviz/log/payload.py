"""Checked access to a message's payload: anything not as its topic's schema says is a MessageError.

`MessageError` names the file (when known), the topic, the message's time and what is
wrong. `_Payload` reads a JSON message field by field for the decoders (the log package's
own, as is `_Fields`, the same checks on a metadata record's plain values).
"""

from __future__ import annotations

import base64
import binascii
import math
from typing import Any, Iterable

from paperviz.log.errors import LogError
from paperviz.log.limits import loads_bounded
from paperviz.log.reader import LogMessage


class MessageError(LogError):
    """A message whose payload is not what its topic's schema says: names the file (when
    known), the topic, the message's log time and what is wrong."""

    def __init__(self, message: LogMessage, problem: str) -> None:
        self.topic = message.topic
        self.time_ns = message.time_ns
        where = f"the {message.topic} message at {message.time_ns / 1e9:.6f} s"
        if message.path:
            super().__init__(message.path, f"{where}: {problem}")
        else:
            super().__init__(message.topic, f"the message at {message.time_ns / 1e9:.6f} s: {problem}")


class _Payload:
    """A message's JSON, read field by field: anything not as expected is a MessageError."""

    def __init__(self, message: LogMessage) -> None:
        self.message = message
        if message.encoding != "json":
            raise self.fail(f"it is encoded as {message.encoding!r}, not JSON (convert the bag first)")
        try:
            self.data = loads_bounded(message.raw)
        except (ValueError, RecursionError) as e:  # UnicodeDecodeError is a ValueError
            raise self.fail(f"it is not valid JSON ({' '.join(str(e).split())[:120] or type(e).__name__})") from None
        self.obj(self.data, "the message")

    def fail(self, problem: str) -> MessageError:
        return MessageError(self.message, problem)

    def obj(self, value: Any, where: str) -> dict:
        if not isinstance(value, dict):
            raise self.fail(f"{where} is {_kind(value)}, not an object")
        return value

    def get(self, d: dict, key: str, where: str, default: Any = ...) -> Any:
        if key in d:
            return d[key]
        if default is ...:
            raise self.fail(f"{where} has no field {key!r}")
        return default

    def list(self, value: Any, where: str, length: int | None = None) -> list:
        if not isinstance(value, list):
            raise self.fail(f"{where} is {_kind(value)}, not a list")
        if length is not None and len(value) != length:
            raise self.fail(f"{where} has {len(value)} items, not {length}")
        return value

    def number(self, value: Any, where: str, nullable: bool = False) -> float:
        """A JSON number as a float (None → NaN when nullable)."""
        if value is None and nullable:
            return math.nan
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(f"{where} is {_kind(value)}, not a number")
        try:
            return float(value)
        except OverflowError:
            raise self.fail(f"{where} is a number too large for a float") from None

    def integer(self, value: Any, where: str, low: int | None = None, high: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(f"{where} is {_kind(value)}, not an integer")
        if (low is not None and value < low) or (high is not None and value > high):
            raise self.fail(f"{where} is {value}, outside {low}…{high}")
        return value

    def boolean(self, value: Any, where: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(f"{where} is {_kind(value)}, not true or false")
        return value

    def string(self, value: Any, where: str, nullable: bool = False,
               choices: Iterable[str] | None = None) -> str | None:
        if value is None and nullable:
            return None
        if not isinstance(value, str):
            raise self.fail(f"{where} is {_kind(value)}, not a string")
        if choices is not None and value not in choices:
            raise self.fail(f"{where} is {value[:40]!r}, not one of {', '.join(choices)}")
        return value

    def point(self, value: Any, where: str, keys: str) -> list[float]:
        d = self.obj(value, where)
        return [self.number(self.get(d, k, where), f"{where}.{k}") for k in keys]

    def stamp_ns(self, d: dict) -> int | None:
        """A Foxglove `timestamp` {sec, nsec} as integer ns, or None when there is none."""
        if "timestamp" not in d:
            return None
        t = self.obj(d["timestamp"], "timestamp")
        sec = self.integer(self.get(t, "sec", "timestamp"), "timestamp.sec", 0)
        nsec = self.integer(self.get(t, "nsec", "timestamp"), "timestamp.nsec", 0, 999_999_999)
        return sec * 1_000_000_000 + nsec

    def b64(self, value: Any, where: str) -> bytes:
        text = self.string(value, where)
        try:
            return base64.b64decode(text, validate=True)
        except (binascii.Error, ValueError) as e:
            raise self.fail(f"{where} is not valid base64 ({e})") from None


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "a list",
            dict: "an object"}.get(type(value), type(value).__name__)


class _Fields(_Payload):
    """Checked access to plain values that are not a message (a metadata record's fields)."""

    def __init__(self, what: str) -> None:  # noqa: D107 - no message to read
        self.what = what

    def fail(self, problem: str) -> LogError:  # type: ignore[override]
        return LogError(self.what, problem)
