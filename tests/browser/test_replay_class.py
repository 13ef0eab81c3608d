"""The replay page for a class, in a real browser: a page opened after eight GETs of
/replay that never opened their websocket (students whose tabs stalled, or a script) shows
its own link, and an address over its cap is told why on the page."""

from __future__ import annotations

import urllib.error
import urllib.request

from tests.browser.live_page import markdown, shown_time, wait_for
from webapp.replay.views import MAX_PAGES_PER_ADDRESS

LINK = "/replay?a=one-handed-A4-vision&b=one-handed-A5-vision&t=1.2&align=trigger"


def test_a_page_opened_after_8_unconnected_gets_shows_its_link(server, pages):
    for _ in range(8):
        urllib.request.urlopen(server.url + LINK, timeout=60).read()
    page = pages(server.url + LINK)
    wait_for(lambda: shown_time(markdown(page, "A ")) == 1.2, timeout_s=120)
    wait_for(lambda: shown_time(markdown(page, "B ")) is not None, timeout_s=60)
    assert "A5" in markdown(page, "B ") and page.errors == []


def test_an_address_over_its_cap_reads_why_on_the_page(server, pages):
    for _ in range(MAX_PAGES_PER_ADDRESS):
        try:
            urllib.request.urlopen(server.url + "/replay", timeout=60).read()
        except urllib.error.HTTPError:
            break
    page = pages(server.url + LINK)
    text = page.locator("body").inner_text()
    assert "from your address" in text and "reload" in text, text
