"""A classroom past one machine: with a cluster configured, the live demo's simulations run
as Ray actors (here on a local Ray instance of 2 CPUs that the server starts, its own
processes) and stream their frames back through the one server; the cap is the cluster's."""

from __future__ import annotations

import pytest

from tests.net import Server
# Two tabs, each its own simulation, end to end in chromium: here on this module's server.
from tests.browser.test_pages import test_two_tabs_each_run_their_own_simulation  # noqa: F401


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    pytest.importorskip("ray")
    s = Server(tmp_path_factory.mktemp("cluster"), max_simulations=None, extra=("--cluster", "local:2"))
    yield s
    s.stop()


def test_the_simulations_are_actors_and_the_cap_is_the_clusters(server):
    assert server.live()["cap"] == 2  # the cluster's CPUs: no --max-simulations given
    assert "simulations run as Ray actors on local:2 (2 CPUs)" in server.log_path.read_text()
