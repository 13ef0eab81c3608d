"""The README and docs/ point at what is there: every relative link, every file path and every
`paperviz.…` / `webapp.…` module they name in backticks resolves in this tree. A file that
moved and a doc that was not told fail here."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md")), *sorted((REPO / "sessions").glob("*.md"))]
LINK = re.compile(r"\]\(([^)\s]+)\)")
PATH = re.compile(r"`((?:paperviz|webapp|bench|tools|tests|docs|sessions)/[\w./-]*)`")
MODULE = re.compile(r"`((?:paperviz|webapp)(?:\.\w+)+)")


# Names the code writes as data (metadata records such as "paperviz.trial"), not modules.
RECORD_NAMES = {m for folder in ("paperviz", "webapp", "tools") for f in (REPO / folder).rglob("*.py")
                for m in re.findall(r"[\"']((?:paperviz|webapp)(?:\.\w+)+)[\"']", f.read_text())}


def _is_module(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except ImportError:  # a dotted name below a module that is not a package
        return False


def _page_ids() -> list[str]:
    return [str(p.relative_to(REPO)) for p in PAGES]


@pytest.mark.parametrize("page", PAGES, ids=_page_ids())
def test_every_relative_link_and_path_resolves(page: Path):
    text = page.read_text()
    missing = []
    for target in LINK.findall(text):
        if re.match(r"[a-z]+://|#|mailto:", target):
            continue
        if not (page.parent / target.split("#")[0]).exists():
            missing.append(target)
    for path in PATH.findall(text):
        path = path.rstrip(".")
        if "*" in path or "…" in path:
            continue
        if not (REPO / path).exists():
            missing.append(path)
    assert not missing, f"{page.relative_to(REPO)} points at what is not there: {missing}"


@pytest.mark.parametrize("page", PAGES, ids=_page_ids())
def test_every_module_named_exists(page: Path):
    missing = []
    for dotted in MODULE.findall(page.read_text()):
        if dotted in RECORD_NAMES:
            continue
        parts = dotted.split(".")
        # paperviz.studies.fit.residuals: the longest prefix that is a module, then its attribute
        for n in range(len(parts), 0, -1):
            name = ".".join(parts[:n])
            if _is_module(name):
                break
        rest = parts[n:]
        if n < 2 and len(parts) > 1:
            missing.append(dotted)
            continue
        obj = importlib.import_module(name) if rest else None
        for attr in rest[:1]:
            if not hasattr(obj, attr):
                missing.append(dotted)
    assert not missing, f"{page.relative_to(REPO)} names modules or names that are not there: {missing}"
