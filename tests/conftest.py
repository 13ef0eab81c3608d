"""Fixtures every test package may use: where the shared data (Foxglove's schemas, real ROS 2 bags) is."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The shared data folder (Foxglove's schemas, real ROS 2 bags): $PAPERVIZ_SHARED_DATA,
    else <repo>/../shared/data, else /work/shared/data. Fails (not skips) without it."""
    env = os.environ.get("PAPERVIZ_SHARED_DATA")
    candidates = [Path(env)] if env else [REPO.parent / "shared" / "data", Path("/work/shared/data")]
    for folder in candidates:
        if folder.is_dir():
            return folder.resolve()
    pytest.fail(f"the shared data folder is not at {' or '.join(map(str, candidates))}: set PAPERVIZ_SHARED_DATA to it")


@pytest.fixture(scope="module")
def local_ray():
    """Ray connected to a fresh local instance of 2 CPUs for the module (its own processes,
    not local_mode), shut down after; skipped where Ray is not installed (CI installs it)."""
    ray = pytest.importorskip("ray")
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="WARNING")
    yield ray
    ray.shutdown()
