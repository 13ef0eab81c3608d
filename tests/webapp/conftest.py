"""One running app (lifespan and all: its simulation workers, its scene server) per module."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from webapp.config import Settings
from webapp.main import create_app
from tests.waiting import wait_until


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("data")


@pytest.fixture(scope="module")
def client(data_dir):
    app = create_app(Settings(data_dir=data_dir, max_simulations=1))
    with TestClient(app) as c:
        wait_until(lambda: c.get("/api/health").json()["status"] == "ok")
        yield c
