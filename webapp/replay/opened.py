"""What replay pages open, opened once and shared: a class of 30 opening one link reads its
recordings once, not 30 times at once on 2 cores (measured: opening a side costs 0.4–0.8 s
of CPU under the GIL, so 30 pages of the same two recordings waited ~40 s for the last).

`Once(kept).get(key, make)`: make() called once per key, by the first caller; callers
asking for the key meanwhile wait for that result (or its exception); the `kept` keys last
asked for are remembered.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from concurrent.futures import Future
from typing import Callable, Generic, Hashable, TypeVar

T = TypeVar("T")


class Once(Generic[T]):
    def __init__(self, kept: int) -> None:
        self.kept = kept
        self._made: OrderedDict[Hashable, Future] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Hashable, make: Callable[[], T]) -> T:
        with self._lock:
            future = self._made.get(key)
            mine = future is None
            if mine:
                future = self._made[key] = Future()
                while len(self._made) > self.kept:
                    self._made.popitem(last=False)
            else:
                self._made.move_to_end(key)
        if mine:
            try:
                future.set_result(make())
            except BaseException as err:
                future.set_exception(err)
                with self._lock:
                    if self._made.get(key) is future:  # the next caller tries again
                        del self._made[key]
        return future.result()
