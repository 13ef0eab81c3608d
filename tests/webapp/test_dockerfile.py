"""The Dockerfile's instructions (no Docker daemon here: what it would do is read, not run)."""

from __future__ import annotations

import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def instructions() -> list[tuple[str, str]]:
    text = (ROOT / "Dockerfile").read_text()
    text = re.sub(r"\\\n", " ", text)  # join continued lines
    out = []
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            word, _, rest = line.partition(" ")
            out.append((word.upper(), rest.strip()))
    return out


def test_a_slim_python_image_that_installs_the_project_and_compiles_the_kernels():
    ins = instructions()
    assert ins[0][0] == "FROM" and re.match(r"python:3\.1[1-9]-slim", ins[0][1])
    runs = [rest for word, rest in ins if word == "RUN"]
    assert any(re.search(r"pip install \.(\s|$)", r) for r in runs)
    compile_step = next(i for i, (w, r) in enumerate(ins) if w == "RUN" and "_warm_up" in r)
    install_step = next(i for i, (w, r) in enumerate(ins) if w == "RUN" and "pip install" in r)
    assert compile_step > install_step
    env = " ".join(rest for word, rest in ins if word == "ENV")
    assert "NUMBA_CACHE_DIR=" in env
    # What it copies exists, and nothing of the developer's machine goes in.
    for word, rest in ins:
        if word == "COPY":
            for src in rest.split()[:-1]:
                assert list(ROOT.glob(src)), f"COPY {src}: nothing there"
    ignored = (ROOT / ".dockerignore").read_text().split()
    assert ".venv" in ignored and ".git" in ignored


def test_it_runs_as_a_non_root_user_on_one_port_with_a_healthcheck():
    ins = instructions()
    users = [rest for word, rest in ins if word == "USER"]
    assert users and users[-1] not in ("root", "0")
    assert [rest for word, rest in ins if word == "EXPOSE"] == ["8000"]
    (health,) = [rest for word, rest in ins if word == "HEALTHCHECK"]
    assert "/api/health" in health and "CMD" in health
    (cmd,) = [rest for word, rest in ins if word == "CMD"]
    argv = json.loads(cmd)
    assert argv[:2] == ["paperviz", "serve"] and argv[argv.index("--host") + 1] == "0.0.0.0"
    assert argv[argv.index("--port") + 1] == "8000"
