"""What names a simulation so that it is run once and reused: its parameters and the code
that ran it.

A trial is deterministic: the same TrialConfig run by the same code gives the same log. So a
replay's B "simulated with A's parameters" (or with parameters fitted to A) need only be run
the first time they are asked for; afterwards the stored run is shown again. The key is a
hash of the configuration (every TrialConfig field, as `dataclasses.asdict` gives them) and
of `code_version()`: paperviz's version and a hash of the source of every module of the
package (`paperviz/**/*.py`, read once per process, ≈ 1 MB), so any edit to the simulator —
or to anything else that could change what a run records — makes a new key, and no stale
run is ever reused. (A git commit would miss uncommitted edits and is absent from an
installed package; hashing the source costs a few milliseconds, once.)
"""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path

import paperviz

PACKAGE = Path(paperviz.__file__).resolve().parent


def source_hash(root: Path) -> str:
    """The first 12 hex digits of a SHA-256 over the `*.py` files under root: their paths
    relative to root and their bytes, in path order."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()[:12]


@functools.cache
def code_version() -> str:
    """paperviz's version and the hash of its source: "0.1.0+3f2a9c0d1e4b"."""
    return f"{paperviz.__version__}+{source_hash(PACKAGE)}"


def simulation_key(config: dict, code: str | None = None) -> str:
    """32 hex digits naming a run of config (TrialConfig fields → values) by code (default:
    this code_version()); the same for equal configurations whatever their keys' order."""
    text = json.dumps({"config": config, "code": code or code_version()}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:32]
