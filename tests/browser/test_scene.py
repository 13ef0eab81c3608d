"""The live page's 3D view as a person sees it before pressing Run: the set-up is drawn (the
sheet, the hand, the camera's dots, not a bare floor grid), the colour bar says what the
sheet's colours mean in 1/m, and "Reset view" puts the view back after one drags it away."""

from __future__ import annotations

import io
import time

import numpy as np
import pytest
from PIL import Image

from tests.browser.live_page import connected, wait_for

pytestmark = pytest.mark.browser


def view_pixels(page) -> np.ndarray:
    """(h, w, 3) int RGB of the 3D view (the page's pixels where it is: an element
    screenshot waits for the element to hold still, which a page with live plots may not)."""
    shot = page.screenshot(clip=page.locator("canvas").first.bounding_box(), timeout=120_000)
    return np.asarray(Image.open(io.BytesIO(shot)).convert("RGB"), dtype=int)


def beyond_the_grid(rgb: np.ndarray) -> float:
    """The share of the view's pixels the floor grid cannot make (its lines are light neutral
    greys on white): the paper's cream, the bands' colours, the dots, the hand's dark parts."""
    r, b = rgb[..., 0], rgb[..., 2]
    spread = rgb.max(axis=2) - rgb.min(axis=2)
    return float(((spread > 12) | (rgb.max(axis=2) < 120) | (r - b > 10)).mean())


def settled(page, timeout_s: float = 90.0) -> np.ndarray:
    """The view once two screenshots a second apart agree (the scene has faded in)."""
    previous = view_pixels(page)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        time.sleep(1.0)
        now = view_pixels(page)
        if np.abs(now - previous).mean() < 0.5:
            return now
        previous = now
    return previous


@pytest.fixture
def live(server, pages):
    page = pages(server.url + "/live")
    page.set_default_timeout(120_000)  # software WebGL on a busy machine: a screenshot can take long
    connected(page)
    for close in page.locator(".mantine-Notification-closeButton").all():  # "software WebGL": it covers the view
        close.click()
    return page


def test_before_run_the_set_up_is_drawn_and_the_colour_bar_explains_it(live):
    page = live
    bar = page.locator(".paperviz-colour-bar")
    bar.wait_for(timeout=30_000)
    text = bar.inner_text()
    assert "1/m" in text and all(word in text for word in ("concave", "flat", "convex"))
    assert "+20" in text and "−20" in text  # ticks in 1/m
    strip = np.asarray(Image.open(io.BytesIO(page.screenshot(clip=bar.bounding_box()))).convert("RGB"), dtype=int)
    red = (strip[..., 0] > 150) & (strip[..., 2] < 90)
    blue = (strip[..., 2] > 150) & (strip[..., 0] < 90)
    assert red.sum() > 50 and blue.sum() > 50, "the bar shows the convex reds and the concave blues"
    assert bar.is_visible()
    wait_for(lambda: beyond_the_grid(view_pixels(page)) > 0.05, timeout_s=90)  # the sheet, the hand, the dots
    assert not page.errors


def test_reset_view_puts_the_view_back_after_a_drag(live):
    page = live
    wait_for(lambda: beyond_the_grid(view_pixels(page)) > 0.05, timeout_s=90)
    framed = settled(page)
    box = page.locator("canvas").first.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 160, y + 70, steps=10)
    page.mouse.up()
    moved = settled(page)
    assert np.abs(moved - framed).mean() > 3, "the drag turned the view"
    page.get_by_role("button", name="Reset view").click()
    wait_for(lambda: np.abs(view_pixels(page) - framed).mean() < 1.5, timeout_s=30)
    assert not page.errors
