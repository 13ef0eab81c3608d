"""Run pressed again at the moment a live run ends (a student who clicks on seeing "Success",
or a classroom's tab under load) starts the next run: it is never swallowed by the worker
being given back. Each case presses Run at an exact point of the result's arrival."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from tests.waiting import wait_until
from tests.webapp.live_tabs import viser_tab
from webapp.config import Settings
from webapp.main import create_app


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    with TestClient(create_app(Settings(data_dir=tmp_path_factory.mktemp("rerun"), max_simulations=1))) as c:
        wait_until(lambda: c.get("/api/health").json()["status"] == "ok", timeout_s=300)
        yield c.app


def press_run_when_the_result_arrives(tab, before_it_is_handled: bool) -> list:
    """Make the tab press Run as its worker's result comes in: just before the tab handles
    it, or from inside drawing it (when the page shows Success). The runs that were going
    when Run was pressed."""
    pressed = []
    on_worker, draw_result = tab.channel.on_message, tab.view.draw_result

    def on_worker_then(worker, kind, payload):
        if kind == "result" and before_it_is_handled and not pressed:
            pressed.append(tab.run)
            tab.start()
        on_worker(worker, kind, payload)

    def draw_result_then(run):
        draw_result(run)
        if not before_it_is_handled and not pressed:
            pressed.append(run)
            tab.start()

    tab.view.draw_result = draw_result_then  # the tab's own view shows the result (Success)
    tab.worker.on_message = on_worker_then  # the worker's reader thread calls what it was given
    return pressed


@pytest.mark.parametrize("before_it_is_handled", [True, False], ids=["as-the-result-comes", "on-seeing-success"])
def test_run_pressed_as_a_live_run_ends_starts_the_next_run(app, before_it_is_handled):
    ws, stop, tab = viser_tab(app)
    try:
        tab.speed.value = 1.0
        tab.start()
        wait_until(lambda: tab.run is not None and "samples" in tab.status.content, timeout_s=120)
        pressed = press_run_when_the_result_arrives(tab, before_it_is_handled)
        first = wait_until(lambda: pressed and pressed[0], timeout_s=120)
        # The run pressed for plays: a new run, on a worker this tab holds, showing its frames.
        wait_until(lambda: tab.run is not first and tab.run is not None and tab.worker is not None
                   and "samples" in tab.status.content, timeout_s=60)
        assert first.result is not None  # the first one did end (its result was shown)
        assert app.state.simulations.running == 1  # one slot, held once
    finally:
        stop.set()
        ws.close()
        wait_until(lambda: app.state.simulations.running == 0, timeout_s=30)
