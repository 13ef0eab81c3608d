"""The live tab's worker channel as a state machine, on a stand-in pool and worker (no
process): every edge of webapp/live/channel.py's drawing, and the races the live page had
(Run pressed as a run ends, Run pressed twice at once, a killed worker)."""

from __future__ import annotations

import threading
import time

import pytest

from webapp.live.channel import StartRequest, State, WorkerChannel
from webapp.simulations import AtCapacity


class Worker:
    def __init__(self, n: int) -> None:
        self.n = n
        self.sent: list[tuple[str, object]] = []
        self.on_message = None

    def send(self, cmd, arg=None) -> bool:
        self.sent.append((cmd, arg))
        return True

    def says(self, kind, payload=None) -> None:
        self.on_message(self, kind, payload)


class Pool:
    def __init__(self, cap: int = 1, gate: threading.Event | None = None) -> None:
        self.cap, self.gate = cap, gate
        self.busy: list[Worker] = []
        self.released: list[tuple[Worker, bool]] = []
        self.made = 0

    def acquire(self, who, on_message):
        if len(self.busy) >= self.cap:
            raise AtCapacity(self.cap)
        self.made += 1
        w = Worker(self.made)
        self.busy.append(w)
        if self.gate is not None:
            self.gate.wait(5)
        w.on_message = on_message
        return w

    def release(self, worker, clean=True):
        self.busy.remove(worker)
        worker.on_message = None
        self.released.append((worker, clean))


class Tab:
    """What the channel tells the tab, in order."""

    def __init__(self) -> None:
        self.said: list[tuple] = []
        self.on_result = None

    def started(self, setup, label):
        self.said.append(("started", label))

    def frame(self, frame):
        self.said.append(("frame", frame))

    def result(self, result):
        self.said.append(("result", result))
        if self.on_result:
            self.on_result()

    def refused(self, message):
        self.said.append(("refused", message))

    def exited(self, why):
        self.said.append(("exited", why))

    def changed(self):
        pass


def request(label: str) -> StartRequest:
    return StartRequest({"seed": 0}, None, 1.0, label)


def starts(worker: Worker) -> list[str]:
    """The starts sent to a worker."""
    return [cmd for cmd, _ in worker.sent if cmd == "start"]


@pytest.fixture
def channel():
    pool, tab = Pool(), Tab()
    return WorkerChannel(pool, "tab 1", tab), pool, tab


def running(ch: WorkerChannel, label: str = "one") -> Worker:
    ch.start(request(label))
    w = ch.worker
    w.says("started", "setup")
    assert ch.state is State.RUNNING
    return w


def test_a_run_starts_plays_and_gives_its_worker_back_when_it_ends(channel):
    ch, pool, tab = channel
    ch.start(request("one"))
    assert ch.state is State.STARTING and pool.busy
    w = ch.worker
    assert w.sent == [("start", {"config": {"seed": 0}, "what_if": None, "speed": 1.0})]
    w.says("started", "setup")
    w.says("frame", 1)
    w.says("result", {"success": True})
    assert ch.state is State.IDLE and ch.worker is None
    assert pool.released == [(w, True)] and not pool.busy
    assert tab.said == [("started", "one"), ("frame", 1), ("result", {"success": True})]


def test_run_pressed_as_the_result_comes_plays_on_the_same_worker(channel):
    ch, pool, tab = channel
    w = running(ch)
    ch.start(request("two"))  # on its way when the result comes
    w.says("result", {"success": True})
    assert ch.state is State.STARTING and ch.worker is w and not pool.released
    w.says("started", "setup")
    assert ch.state is State.RUNNING and tab.said[-1] == ("started", "two")


def test_run_pressed_on_seeing_the_result_gets_a_worker(channel):
    ch, pool, tab = channel
    w = running(ch)
    tab.on_result = lambda: ch.start(request("two"))  # the worker went back before the result is shown
    w.says("result", {"success": True})
    assert pool.released == [(w, True)]
    assert ch.state is State.STARTING and ch.worker is not None and ch.worker is not w
    assert len(pool.busy) == 1


def start_held(**pool_args):
    """A channel whose start is held inside the pool's take (until gate is set): (ch, pool, tab, gate, thread)."""
    gate = threading.Event()
    pool, tab = Pool(gate=gate, **pool_args), Tab()
    ch = WorkerChannel(pool, "tab 1", tab)
    t = threading.Thread(target=ch.start, args=(request("one"),))
    t.start()
    end = time.monotonic() + 5
    while not pool.busy:
        assert time.monotonic() < end, "the start never reached the pool"
    return ch, pool, tab, gate, t


def test_run_pressed_twice_at_once_takes_one_slot_and_the_last_press_wins():
    ch, pool, tab, gate, first = start_held(cap=1)
    ch.start(request("two"))  # while the first is still taking a worker
    gate.set()
    first.join(5)
    assert pool.made == 1 and len(pool.busy) == 1
    assert [arg["config"] for cmd, arg in ch.worker.sent] == [{"seed": 0}]
    ch.worker.says("started", "setup")
    assert tab.said == [("started", "two")]


def test_run_pressed_while_a_start_is_on_its_way_follows_it(channel):
    ch, pool, tab = channel
    w = running(ch)
    ch.start(request("two"))
    ch.start(request("three"))
    assert len(starts(w)) == 2  # one on its way at a time
    w.says("started", "setup")
    assert ch.state is State.STARTING and len(starts(w)) == 3
    w.says("started", "setup")
    assert ch.state is State.RUNNING
    assert [s for s in tab.said if s[0] == "started"] == [("started", "one"), ("started", "two"), ("started", "three")]


def test_reset_stops_the_run_and_the_worker_goes_back_when_it_says_stopped(channel):
    ch, pool, tab = channel
    w = running(ch)
    ch.stop()
    assert ch.state is State.STOPPING and w.sent[-1] == ("stop", None) and pool.busy
    w.says("frame", 2)  # still on its way: not shown
    w.says("stopped")
    assert ch.state is State.IDLE and pool.released == [(w, True)]
    assert ("frame", 2) not in tab.said


def test_run_pressed_while_stopping_starts_on_the_same_worker(channel):
    ch, pool, tab = channel
    w = running(ch)
    ch.stop()
    ch.start(request("two"))
    assert ch.state is State.STARTING and ch.worker is w
    w.says("stopped")  # the answer to the stop the start overtook
    assert ch.state is State.STARTING and not pool.released
    w.says("started", "setup")
    assert ch.state is State.RUNNING and tab.said[-1] == ("started", "two")


def test_a_killed_worker_is_discarded_and_the_tab_told_why(channel):
    ch, pool, tab = channel
    w = running(ch)
    w.says("exited", -9)
    assert ch.state is State.IDLE and ch.worker is None and pool.released == [(w, False)]
    assert tab.said[-1] == ("exited", "the simulation process was killed (SIGKILL)")
    ch.start(request("two"))  # the next run: a fresh worker
    assert ch.worker is not w


def test_a_refused_start_stops_the_worker_and_gives_it_back(channel):
    ch, pool, tab = channel
    ch.start(request("one"))
    w = ch.worker
    w.says("error", "bad paper")
    assert tab.said == [("refused", "bad paper")]
    assert ch.state is State.STOPPING and w.sent[-1] == ("stop", None)
    w.says("stopped")
    assert ch.state is State.IDLE and pool.released == [(w, True)]


def test_over_the_cap_the_tab_stays_idle(channel):
    ch, pool, tab = channel
    pool.cap = 0
    with pytest.raises(AtCapacity):
        ch.start(request("one"))
    assert ch.state is State.IDLE and ch.worker is None


def test_a_tab_closed_while_taking_a_worker_gives_it_back():
    ch, pool, tab, gate, t = start_held()
    ch.close()
    gate.set()
    t.join(5)
    assert ch.state is State.IDLE and not pool.busy and pool.released[0][1] is True
    ch.start(request("two"))
    assert ch.worker is None  # a closed tab starts nothing


def test_a_worker_that_dies_while_stopping_is_discarded_without_a_word(channel):
    ch, pool, tab = channel
    w = running(ch)
    ch.stop()
    w.says("exited", -9)
    assert ch.state is State.IDLE and pool.released == [(w, False)]
    assert not any(s[0] == "exited" for s in tab.said)


def test_a_speed_set_while_a_worker_is_taken_goes_with_the_start():
    ch, pool, tab, gate, t = start_held()
    assert ch.send("speed", 0.05) is False  # no worker yet
    gate.set()
    t.join(5)
    assert ch.worker.sent == [("start", {"config": {"seed": 0}, "what_if": None, "speed": 0.05})]
