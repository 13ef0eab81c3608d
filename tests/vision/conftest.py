"""Fixtures for the vision tests: scripted scenarios watched by the virtual camera."""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from scenario_watch import watch  # noqa: E402


@functools.lru_cache(maxsize=None)
def _watched(scenario: str, seed: int, noisy: bool):
    from paperviz.vision.render import RenderOptions

    options = RenderOptions(noise_sigma=10.0, blur_sigma_px=1.0) if noisy else None
    return watch(scenario, seed, options)


@pytest.fixture(scope="session")
def watched():
    """watched(scenario, seed=0, noisy=False) -> Watched, cached for the session."""
    return lambda scenario, seed=0, noisy=False: _watched(scenario, seed, noisy)
