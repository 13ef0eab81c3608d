"""Fixtures every test package may use: where the shared data (Foxglove's schemas, real ROS 2 bags)
is, Ray on this machine; and the tiers every test is sorted into, by what it uses (its fixtures,
what its code calls) and where it lives, so a new test classifies itself.

The tiers (markers registered in pyproject.toml): browser (Playwright drives chromium), server (a
real `paperviz serve`, tests/net.py's Server), ray (a Ray instance), sweep (long sweeps, fits and
experiments), bigfile (files made huge to hurt the reader). `make test-fast` runs what is in none
of them; `make test` runs everything.
"""

from __future__ import annotations

import inspect
import os
import types
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest

from tests.net import Server

REPO = Path(__file__).resolve().parents[1]
TESTS = REPO / "tests"

# What puts a test in a tier: fixtures it uses (directly or through other fixtures), objects its
# code (or its fixtures', or the tests/ and bench/ helpers they call) names, where it lives.
BROWSER_FIXTURES = {"browser", "pages", "page"}
RAY_FIXTURES = {"local_ray"}
USES = {
    "server": (Server,),
    "sweep": (ProcessPoolExecutor,),  # a pool of its own: trials by the dozen (the fits)
}
FOLDERS = {"browser": "browser"}
# Whole files, for what no fixture shows (a server started with --cluster local:2 runs Ray; the
# actors' file asks Ray to reach a cluster).
FILES = {
    "ray": {"browser/test_cluster.py", "webapp/test_actors.py"},
    "bigfile": {"log/test_hostile_files.py", "webapp/test_hostile_uploads.py"},
}
# Single tests, slow by their size rather than by what they use (ids below tests/, no parameters).
TESTS_BY_NAME = {
    "sweep": {
        "studies/test_experiment.py::test_experiment_json_runs_both_modes_on_the_same_draws_and_is_deterministic",
        "studies/test_experiment.py::test_the_two_handed_operation_runs_on_its_own_draws",
        "studies/test_window.py::test_a_real_one_handed_a4_scan_succeeds_at_the_vision_moment",
        "studies/test_window.py::test_a_real_two_handed_a4_window_is_refined_to_the_physics_step",
        "studies/test_window.py::test_the_nominal_one_handed_a4_window_is_finite_on_both_sides",
        "cli/test_window_cli.py::test_a_small_real_scan_prints_one_json_object_and_a_chart",
        "webapp/test_fit_api.py::test_a_fit_of_the_robot_bag_runs_as_a_job_to_its_result",
    },
}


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


def _ours(obj: object) -> bool:
    """Whether obj is a function, class or module of tests/ or bench/ (the code _uses follows)."""
    try:
        where = Path(inspect.getfile(obj)).resolve()  # type: ignore[arg-type]
    except (TypeError, OSError):
        return False
    return any(where.is_relative_to(REPO / folder) for folder in ("tests", "bench"))


def _uses(func: object, targets: tuple[object, ...], seen: set[int]) -> bool:
    """Whether func's code names one of targets, itself or through the functions, classes and
    modules of tests/ and bench/ it names (followed to any depth)."""
    func = inspect.unwrap(func) if callable(func) else func  # a context manager's or fixture's own code
    code = getattr(func, "__code__", None)
    if code is None or id(code) in seen:
        return False
    seen.add(id(code))
    names: set[str] = set()
    stack = [code]
    while stack:
        c = stack.pop()
        names.update(c.co_names)
        stack.extend(k for k in c.co_consts if isinstance(k, types.CodeType))
    found = [func.__globals__[n] for n in names if n in func.__globals__]
    found += [getattr(m, n) for m in found if inspect.ismodule(m) and _ours(m) for n in names if hasattr(m, n)]
    found = [inspect.unwrap(f) if inspect.isfunction(f) else f for f in found]
    if any(f is t for f in found for t in targets):
        return True
    follow = [f for f in found if _ours(f) and (inspect.isfunction(f) or inspect.isclass(f))]
    follow += [m for c in follow if inspect.isclass(c) for m in vars(c).values() if inspect.isfunction(m)]
    return any(_uses(f, targets, seen) for f in follow if inspect.isfunction(f))


def _tiers(item: pytest.Item) -> set[str]:
    where = Path(str(item.path)).resolve().relative_to(TESTS).as_posix()
    info = getattr(item, "_fixtureinfo", None)
    defs = {name: [d for d in info.name2fixturedefs.get(name, ())
                   if d.func.__name__ != "get_direct_param_fixture_func"]  # a parametrize argument is no fixture
            for name in getattr(item, "fixturenames", ())} if info is not None else {}
    fixtures = {name for name, found in defs.items() if found}
    funcs = [getattr(item, "function", None), *(d.func for found in defs.values() for d in found)]
    tiers = {tier for tier, folder in FOLDERS.items() if where.startswith(folder + "/")}
    tiers |= {tier for tier, files in FILES.items() if where in files}
    tiers |= {tier for tier, names in TESTS_BY_NAME.items() if f"{where}::{item.originalname}" in names}
    if fixtures & BROWSER_FIXTURES:
        tiers.add("browser")
    if fixtures & RAY_FIXTURES:
        tiers.add("ray")
    for tier, targets in USES.items():
        if any(f is not None and _uses(f, targets, set()) for f in funcs):
            tiers.add(tier)
    return tiers


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        for tier in sorted(_tiers(item)):
            item.add_marker(tier)
