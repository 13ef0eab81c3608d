"""A simulation for B with the same parameters is run once and reused: two replay pages
opened with b=sim store one run (not a new 1.3 MB copy per page load), and other parameters
are a run of their own."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from paperviz.sim.config import TrialConfig
from tests.waiting import wait_until
from tests.webapp.live_tabs import viser_client
from webapp.config import Settings
from webapp.main import create_app
from webapp.replay.reuse import simulated_session

SAMPLES = Path(__file__).resolve().parents[2] / "sessions"
A = "one-handed-A4-vision"


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    data = tmp_path_factory.mktemp("reuse")
    shutil.copy(SAMPLES / f"{A}.mcap", data / f"{A}.mcap")
    with TestClient(create_app(Settings(data_dir=data, max_simulations=1))) as c:
        yield c


def runs(client) -> list[str]:
    return [s.id for s in client.app.state.sessions.list() if s.kind == "run"]


def open_with_simulation(client) -> str:
    """A replay page of A beside "a simulation with A's parameters": the id of the run it shows as B."""
    views = client.app.state.replay
    before = set(views._views)
    client.get("/replay", params={"a": A, "b": "sim"})
    token = (set(views._views) - before).pop()
    ws, stop = viser_client(views.port(token))
    try:
        page = wait_until(lambda: next(iter(views._views[token].pages.values()), None), timeout_s=300)  # built with its B
        wait_until(lambda: page.b is not None, timeout_s=180)
        assert page.b_is == "sim"
        return page.b.session_id
    finally:
        stop.set()
        ws.close()


def test_two_page_loads_with_b_sim_store_one_run(client):
    first = open_with_simulation(client)
    again = open_with_simulation(client)
    assert again == first and runs(client) == [first]
    index = list((client.app.state.runs.folder / "simulations").glob("*.json"))
    assert len(index) == 1 and first in index[0].read_text()


def test_other_parameters_are_a_run_of_their_own_and_reused_in_turn(client):
    had = runs(client)
    config = dataclasses.asdict(TrialConfig(scenario="one-handed", paper="A4", seed=1))
    session, reused = simulated_session(client.app.state, config, "test")
    assert not reused and session.id not in had
    again, reused = simulated_session(client.app.state, dict(reversed(list(config.items()))), "test")
    assert reused and again.id == session.id and len(runs(client)) == len(had) + 1
