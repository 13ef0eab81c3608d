"""How a test drives the live page: its controls by their labels, its status line."""

from __future__ import annotations

import re

from tests.waiting import wait_until


def wait_for(predicate, timeout_s: float = 120.0):
    return wait_until(predicate, timeout_s, every_s=0.25)


def connected(page) -> None:
    page.get_by_role("button", name="Run").wait_for(timeout=60_000)


def status(page) -> str:
    """The status line under the intro (it names the run, the time, the phase and the shape)."""
    loc = page.locator("p").filter(has_text=re.compile(r"(samples|Choose a set-up|simulations are running|Starting|"
                                                       r"Watching|Failure|Success)"))
    return loc.first.inner_text() if loc.count() else ""


def samples(page_or_status) -> int:
    """The plot's sample count the status line shows (of a page, or of a status text read)."""
    text = page_or_status if isinstance(page_or_status, str) else status(page_or_status)
    m = re.search(r"(\d+) samples", text)
    return int(m.group(1)) if m else 0


def choose(page, label: str, option: str) -> None:
    page.get_by_label(label, exact=True).first.click()
    page.get_by_role("option", name=option, exact=True).click()


def set_number(page, label: str, value: float) -> None:
    box = page.locator(f'xpath=//label[normalize-space()="{label}"]/ancestor::*[.//input[@type="text"]][1]'
                       '//input[@type="text"]').first
    box.fill(str(value))
    box.press("Enter")


def run(page) -> None:
    page.get_by_role("button", name="Run").click()


def canvas_variance(page) -> float:
    """Grey-level variance of the 3D view (a blank canvas is near 0)."""
    import io

    import numpy as np
    from PIL import Image

    shot = page.locator("canvas").first.screenshot()
    grey = np.asarray(Image.open(io.BytesIO(shot)).convert("L"), dtype=float)
    return float(grey.var())


def choose_containing(page, label: str, text: str) -> None:
    """Pick the first option of a dropdown whose text contains `text`."""
    page.get_by_label(label, exact=True).first.click()
    page.get_by_role("option").filter(has_text=text).first.click()


def markdown(page, starts: str) -> str:
    """The text of the first paragraph that starts with `starts` ("" when there is none)."""
    loc = page.locator("p").filter(has_text=re.compile("^" + re.escape(starts)))
    return loc.first.inner_text() if loc.count() else ""


def shown_time(text: str) -> float | None:
    m = re.search(r"t = ([\d.]+) s", text)
    return float(m.group(1)) if m else None
