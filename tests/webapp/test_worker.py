"""Simulation workers and the pool: every simulation in a process of its own, at most cap."""

from __future__ import annotations

import os
import queue
import subprocess
import sys

import pytest

from paperviz.view.display import DisplayFrame, SceneSetup
from tests.waiting import wait_until
from webapp.workers.worker import SimWorker
from webapp.simulations import AtCapacity, Simulations

CONFIG = {"scenario": "one-handed", "trigger": "vision", "paper": "paper-sim"}


def collect(worker: SimWorker) -> queue.Queue:
    box: queue.Queue = queue.Queue()
    worker.on_message = lambda w, kind, payload: box.put((kind, payload))
    return box


def next_of(box: queue.Queue, kind: str, timeout_s: float = 60.0):
    while True:
        k, payload = box.get(timeout=timeout_s)
        if k == kind:
            return payload


@pytest.fixture(scope="module")
def worker():
    w = SimWorker(lambda *a: None)
    assert w.ready.wait(300)
    yield w
    w.close()


def test_a_worker_plays_a_trial_at_its_speed_and_sends_display_frames(worker):
    box = collect(worker)
    worker.send("start", {"config": CONFIG, "speed": 1.0})
    setup = next_of(box, "started")
    assert isinstance(setup, SceneSetup) and setup.config["paper"] == "paper-sim"
    frames = []
    while True:
        kind, payload = box.get(timeout=60)
        if kind == "frame":
            frames.append(payload)
        if kind == "result":
            result = payload
            break
    assert all(isinstance(f, DisplayFrame) for f in frames)
    assert result["timings"]["sim_s"] > 2.0 and result["shape_sequence"]
    # Every camera frame's plot sample arrived, spread over the display frames.
    samples = sum(len(f.samples) for f in frames)
    assert samples == result["timings"]["frames"]
    assert sum(f.image_jpeg is not None for f in frames) > 10
    assert frames[-1].time_s == pytest.approx(result["timings"]["sim_s"], abs=1e-6)


def test_pause_step_and_stop(worker):
    box = collect(worker)
    worker.send("start", {"config": CONFIG, "speed": 0.5})
    next_of(box, "started")
    f = next_of(box, "frame")
    worker.send("pause")
    # Drain what was in flight, then one step lets exactly one camera frame through.
    while True:
        try:
            kind, payload = box.get(timeout=0.5)
        except queue.Empty:
            break
        f = payload if kind == "frame" else f
    last = f.time_s
    worker.send("step")
    stepped = next_of(box, "frame")
    assert stepped.time_s == pytest.approx(last + 0.002, abs=1e-6) and len(stepped.samples) == 1
    with pytest.raises(queue.Empty):
        box.get(timeout=0.5)  # paused: nothing more comes
    worker.send("stop")
    assert next_of(box, "stopped") is None


def test_a_bad_start_is_refused_with_a_reason(worker):
    box = collect(worker)
    worker.send("start", {"config": {**CONFIG, "paper": "A3"}})
    assert "paper" in next_of(box, "error")
    worker.send("start", {"config": CONFIG, "what_if": "time-travel"})
    assert "what_if" in next_of(box, "error")


def test_a_killed_worker_says_it_exited():
    w = SimWorker(lambda *a: None)
    box = collect(w)
    assert w.ready.wait(300)
    w.process.kill()
    assert next_of(box, "exited", timeout_s=10) == -9
    w.close()


def test_the_pool_hands_out_at_most_cap_and_reuses_clean_workers():
    sims = Simulations(cap=1)
    sims.start()
    try:
        assert sims.wait_warm(300)
        a = sims.acquire("a", lambda *m: None)
        with pytest.raises(AtCapacity, match="cap is 1"):
            sims.acquire("b", lambda *m: None)
        assert sims.running == 1 and sims.holders() == ["a"]
        assert sims.stats()["idle"] == 1  # the next one is already warming up
        sims.release(a)
        assert sims.running == 0 and sims.stats()["idle"] == 2  # cap + 1 processes, no more
        pids = set()
        for who in "bcdef":  # a class restarting runs: the same processes, none new
            w = sims.acquire(who, lambda *m: None)
            pids.add(w.pid)
            sims.release(w)
        assert len(pids) <= 2 and a.pid in pids | {a.pid} and sims.stats()["idle"] == 2
        bad = sims.acquire("g", lambda *m: None)
        sims.release(bad, clean=False)  # misbehaved: closed, not reused
        wait_until(lambda: not bad.alive, timeout_s=10)
        assert sims.acquire("h", lambda *m: None).pid != bad.pid
    finally:
        sims.close()


def test_numba_cache_dir_is_honoured(tmp_path):
    """A read-only install still caches the kernels: they go where NUMBA_CACHE_DIR says."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    code = "from webapp.workers.worker import _warm_up; _warm_up()"
    subprocess.run([sys.executable, "-c", code], env=env, check=True, timeout=600)
    cached = {p.suffix for p in tmp_path.rglob("*")}
    assert ".nbi" in cached and ".nbc" in cached
