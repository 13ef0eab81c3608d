"""paperviz.studies.executors: where a sweep's trials run. The same seed gives the same figures on a
local Ray instance (its own processes, 2 CPUs, started once for this module) as on local
processes; a bad address, an unreachable cluster or a missing Ray is one clear error."""

from __future__ import annotations

import concurrent.futures
import dataclasses
import operator
import os

import pytest
from typer.testing import CliRunner

from paperviz.cli import app
from paperviz.studies.executors import (
    ClusterAddressError,
    ClusterUnreachable,
    InlineExecutor,
    RayExecutor,
    RayNotInstalled,
    open_executor,
    resolve_cluster,
)
from paperviz.studies.experiment import MODES, run_experiment, summarise
from paperviz.sim.config import TrialConfig
from paperviz.studies.window import Grid, scan_window
from tests.net import refused_port

runner = CliRunner()


def _no_ray():
    raise ImportError("No module named 'ray'")


def _pid(_: object = None) -> int:
    return os.getpid()


# ----------------------------------------------------------------------- no Ray needed


def test_the_flag_wins_over_the_environment_and_empty_means_local(monkeypatch):
    monkeypatch.delenv("PAPERVIZ_CLUSTER", raising=False)
    assert resolve_cluster(None) is None
    monkeypatch.setenv("PAPERVIZ_CLUSTER", "ray://head.example.org:10001")
    assert resolve_cluster(None) == "ray://head.example.org:10001"
    assert resolve_cluster("auto") == "auto"
    assert resolve_cluster("") is None  # --cluster '' runs here whatever the environment says
    assert resolve_cluster(" local:2 ") == "local:2"
    assert resolve_cluster("ray://[::1]:10001") == "ray://[::1]:10001"


@pytest.mark.parametrize("bad", ["head:10001", "ray://head", "ray://head:0", "ray://head:70000", "http://h:1",
                                 "local:0", "automatic"])
def test_a_malformed_address_says_which_and_the_forms_allowed(bad):
    with pytest.raises(ClusterAddressError) as err:
        resolve_cluster(bad)
    assert repr(bad) in str(err.value) and "ray://HOST:PORT" in str(err.value) and "auto" in str(err.value)


def test_without_ray_a_cluster_asks_for_the_extra_and_local_work_needs_nothing():
    with pytest.raises(RayNotInstalled, match=r"install paperviz\[cluster\]"):
        with open_executor("local:2", import_ray=_no_ray):
            pass
    with open_executor("", workers=2, import_ray=_no_ray) as pool:
        assert isinstance(pool, concurrent.futures.ProcessPoolExecutor)
        assert list(pool.map(operator.add, [1, 2, 3], [10, 20, 30])) == [11, 22, 33]


def test_one_worker_runs_here_lazily_and_delivers_errors_through_the_future():
    with open_executor("", workers=1) as pool:
        assert isinstance(pool, InlineExecutor)
        assert pool.submit(_pid).result() == os.getpid()
        assert isinstance(pool.submit(operator.truediv, 1, 0).exception(), ZeroDivisionError)
        ran = []
        results = pool.map(lambda x: ran.append(x) or x * x, [1, 2, 3])
        assert ran == [] and next(results) == 1 and ran == [1]  # a progress bar moves per trial


def test_nothing_listening_at_the_address_is_unreachable_in_seconds():
    pytest.importorskip("ray")
    with refused_port() as port:
        address = f"ray://127.0.0.1:{port}"
        with pytest.raises(ClusterUnreachable, match="cannot reach the Ray cluster") as err:
            with open_executor(address):
                pass
    assert address in str(err.value) and "ray start --head" in str(err.value)


@pytest.mark.parametrize("args, code, start", [
    (["experiment", "--cluster", "head:1"], 2, "error: --cluster: invalid cluster 'head:1'"),
    (["window", "--cluster", "ray://nowhere"], 2, "error: --cluster: invalid cluster 'ray://nowhere'"),
])
def test_the_cli_says_a_bad_cluster_before_any_trial(args, code, start):
    r = runner.invoke(app, args)
    assert r.exit_code == code and r.output.startswith(start), r.output


def test_the_cli_names_a_bad_environment_variable(monkeypatch):
    monkeypatch.setenv("PAPERVIZ_CLUSTER", "nowhere")
    r = runner.invoke(app, ["experiment", "--trials", "1"])
    assert r.exit_code == 2 and r.output.startswith("error: PAPERVIZ_CLUSTER: invalid cluster 'nowhere'"), r.output


# ----------------------------------------------------------------------- on a local Ray instance


@pytest.fixture(scope="module")
def cluster(local_ray):
    with open_executor("local:2") as pool:
        yield pool


def test_ray_futures_are_concurrent_futures_and_errors_arrive_as_raised(cluster):
    assert isinstance(cluster, RayExecutor) and cluster.cpus() == 2
    futures = [cluster.submit(operator.mul, k, k) for k in range(8)]
    assert all(isinstance(f, concurrent.futures.Future) for f in futures)
    done = list(concurrent.futures.as_completed(futures, timeout=60))
    assert sorted(f.result() for f in done) == [k * k for k in range(8)]
    assert list(cluster.map(operator.sub, range(10), range(10, 20))) == [-10] * 10  # in order
    assert isinstance(cluster.submit(operator.truediv, 1, 0).exception(timeout=60), ZeroDivisionError)
    pids = set(cluster.map(_pid, range(6)))
    assert os.getpid() not in pids  # Ray's worker processes, not threads of this one


def test_a_shut_down_executor_refuses_work(local_ray):
    with open_executor("local:2") as pool:
        pool.submit(operator.add, 1, 1).result(timeout=60)
    with pytest.raises(RuntimeError, match="shut-down"):
        pool.submit(operator.add, 1, 1)
    assert local_ray.is_initialized()  # a connection it did not make is left as it was


def test_an_experiment_on_ray_equals_the_local_run_field_by_field(cluster):
    seen: list[tuple[int, int]] = []
    on_ray = run_experiment(1, 7, operations=("one-handed", "two-handed"), executor=cluster,
                            progress=lambda d, t: seen.append((d, t)))
    local = run_experiment(1, 7, operations=("one-handed", "two-handed"), workers=2)
    n = 2 * len(MODES)  # one draw of each operation, in every mode
    assert len(on_ray) == len(local) == n
    for a, b in zip(on_ray, local):
        assert dataclasses.asdict(a) == dataclasses.asdict(b)
    assert summarise(on_ray) == summarise(local)
    assert seen == [(k, n) for k in range(1, n + 1)]  # the progress bar counts every trial


def test_a_window_scan_on_ray_equals_the_local_run(cluster):
    config, grid = TrialConfig(scenario="two-handed", paper="A4"), Grid(-0.01, 0.01, 0.01)
    on_ray = scan_window(config, grid, executor=cluster, triggers=["t2"]).to_dict()
    local = scan_window(config, grid, workers=2, triggers=["t2"]).to_dict()
    on_ray.pop("wall_s"), local.pop("wall_s")
    assert on_ray == local
    t2 = on_ray["switches"]["t2"]
    assert t2["outcomes"][t2["offsets_s"].index(0.0)] == "success" and on_ray["trials"] > 10


def test_finished_tasks_are_not_kept(cluster):
    list(cluster.map(operator.neg, range(50)))
    assert cluster._refs == {}  # a long sweep does not pin every result in Ray's object store
