"""Waiting for something a server or a browser does in its own time."""

from __future__ import annotations

import time


def wait_until(predicate, timeout_s: float = 120.0, every_s: float = 0.1):
    """predicate()'s first true value, asked every every_s; AssertionError after timeout_s."""
    end = time.monotonic() + timeout_s
    last = None
    while time.monotonic() < end:
        last = predicate()
        if last:
            return last
        time.sleep(every_s)
    raise AssertionError(f"not true within {timeout_s} s (last: {last!r})")
