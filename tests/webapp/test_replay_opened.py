"""What replay pages open is opened once: a class of pages asking for one recording at once
waits for one opening; a failed opening is not kept (the next page tries again)."""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from webapp.replay.opened import Once


def test_pages_asking_at_once_share_one_opening():
    once: Once[object] = Once(kept=4)
    made = []

    def make():
        made.append(threading.get_ident())
        time.sleep(0.2)  # long enough for every other caller to arrive meanwhile
        return object()

    with ThreadPoolExecutor(30) as pool:
        got = list(pool.map(lambda _: once.get("A", make), range(30)))
    assert len(made) == 1 and all(g is got[0] for g in got)
    assert once.get("B", object) is not got[0]


def test_a_failed_opening_is_tried_again_and_old_ones_are_forgotten():
    once: Once[int] = Once(kept=2)
    with pytest.raises(ValueError):
        once.get("A", lambda: int("not a number"))
    assert once.get("A", lambda: 1) == 1
    once.get("B", lambda: 2)
    once.get("C", lambda: 3)  # A, asked for longest ago, is forgotten
    assert once.get("A", lambda: 4) == 4
