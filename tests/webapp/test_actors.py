"""The live demo's simulations as Ray actors (a cluster configured): the same contract as a
worker process (test_worker.py's tests, run here on an actor), commands in order, a dead
actor reported as a dead process, the cap the cluster's CPUs, and two simulations at once
through the server. One local Ray instance (its own processes, 2 CPUs) for the module."""

from __future__ import annotations

import queue
import threading

import pytest
from fastapi.testclient import TestClient
from typer.testing import CliRunner

from paperviz.cli import app as cli
from tests.net import refused_port
from tests.waiting import wait_until
# The contract of a worker process; collected here, they run on this module's `worker`: an actor.
from tests.webapp.test_worker import (  # noqa: F401
    CONFIG,
    collect,
    next_of,
    test_a_bad_start_is_refused_with_a_reason,
    test_a_worker_plays_a_trial_at_its_speed_and_sends_display_frames,
    test_pause_step_and_stop,
)
from webapp.config import Settings
from webapp.main import create_app


def test_serve_says_a_bad_or_unreachable_cluster_before_it_starts(monkeypatch):
    pytest.importorskip("ray")
    out = CliRunner().invoke(cli, ["serve", "--cluster", "head:10001"])
    assert out.exit_code == 2 and "--cluster" in out.output and "ray://HOST:PORT" in out.output
    with refused_port() as port:  # held, never listening: nothing answers there
        monkeypatch.setenv("PAPERVIZ_CLUSTER", f"ray://127.0.0.1:{port}")
        out = CliRunner().invoke(cli, ["serve", "--port", "1"])
    assert out.exit_code == 1 and "Traceback" not in out.output, out.output
    assert out.output.startswith(f"error: cannot reach the Ray cluster 'ray://127.0.0.1:{port}'")


@pytest.fixture(scope="module")
def worker(local_ray):
    from webapp.workers.actor import RayWorker

    w = RayWorker(local_ray, lambda *a: None)
    assert w.ready.wait(300)
    yield w
    w.close()


def test_a_burst_of_commands_reaches_the_loop_in_order_and_frames_own_their_arrays(worker):
    box = collect(worker)
    worker.send("start", {"config": CONFIG, "speed": 0.5})
    next_of(box, "started")
    f = next_of(box, "frame")
    worker.send("pause")
    while True:  # what was in flight before the pause
        try:
            kind, payload = box.get(timeout=0.5)
        except queue.Empty:
            break
        f = payload if kind == "frame" else f
    for _ in range(20):  # the actor takes calls on several threads; the loop gets them in order
        worker.send("step")
    worker.send("stop")
    got = []
    while (m := box.get(timeout=30))[0] != "stopped":
        got.append(m)
    assert [k for k, _ in got] == ["frame"] * 20
    assert [p.time_s for _, p in got] == pytest.approx([f.time_s + 0.002 * k for k in range(1, 21)], abs=1e-6)
    assert got[-1][1].particle_q.flags.writeable  # unpickled here: the server's own copy, as from a pipe


def test_a_killed_actor_says_it_exited_like_a_dead_process(local_ray):
    from webapp.workers.actor import DIED_EXIT_CODE, RayWorker

    w = RayWorker(local_ray, lambda *a: None)
    box = collect(w)
    assert w.ready.wait(300)
    local_ray.kill(w._actor)
    assert next_of(box, "exited", timeout_s=30) == DIED_EXIT_CODE
    assert not w.alive and w.send("start", {"config": CONFIG}) is False
    w.close()


@pytest.fixture(scope="module")
def client(local_ray, worker, tmp_path_factory):
    worker.close()  # its CPU back: the app below may use both
    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("data"), cluster="local:2"))
    with TestClient(app) as c:
        wait_until(lambda: c.get("/api/health").json()["status"] == "ok", timeout_s=300)
        yield c


def test_with_a_cluster_the_cap_is_its_cpus_and_the_workers_are_actors(client):
    from webapp.workers.actor import RayWorker

    assert client.get("/api/live").json()["cap"] == 2  # ray.cluster_resources()["CPU"], not the server's cores
    assert all(isinstance(w, RayWorker) for w in client.app.state.simulations._idle)


def test_two_simulations_run_at_once_as_actors_through_the_server(client):
    bodies = [{"scenario": "one-handed", "paper": "A4"}, {"scenario": "one-handed", "paper": "A5"}]
    out: dict[int, dict] = {}

    def post(k: int) -> None:
        out[k] = client.post("/api/runs", json=bodies[k]).json()

    threads = [threading.Thread(target=post, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    wait_until(lambda: client.get("/api/live").json()["simulations"] == 2 or len(out) == 2, timeout_s=120)
    for t in threads:
        t.join(300)
    assert out[0]["success"] and out[1]["success"], out
    assert out[0]["shape_sequence"] != out[1]["shape_sequence"]  # two sheets, two different paths
    assert client.get(f"/api/runs/{out[0]['id']}/log.mcap").status_code == 200
    wait_until(lambda: client.get("/api/live").json()["simulations"] == 0, timeout_s=10)


def test_a_dead_idle_actor_is_replaced(client, local_ray):
    sims = client.app.state.simulations
    wait_until(lambda: any(w.ready.is_set() for w in sims._idle), timeout_s=120)
    dead = next(w for w in sims._idle if w.ready.is_set())
    local_ray.kill(dead._actor)
    wait_until(lambda: dead not in sims._idle and any(w.ready.is_set() for w in sims._idle), timeout_s=120)
    assert client.post("/api/runs", json={"scenario": "one-handed", "paper": "A5"}).json()["success"]
