"""What a student sees in a real browser: the landing page, and the live demo running."""

from __future__ import annotations

import re

from tests.browser.live_page import (
    canvas_variance,
    choose,
    connected,
    run,
    samples,
    set_number,
    status,
    wait_for,
)


def test_the_landing_page_says_what_paperviz_is_and_links_on(server, pages):
    page = pages(server.url + "/")
    assert page.title() == "paperviz"
    assert "robot hand" in page.locator("p.lead").inner_text()
    assert page.locator("a#live").get_attribute("href") == "/live"
    assert page.locator("a#api").get_attribute("href") == "/docs"
    assert "Replay" in page.locator("#replay").inner_text()
    assert page.errors == []


def test_run_shows_the_sheet_reaching_a_and_the_plot_filling(server, pages):
    page = pages(server.url + "/live")
    connected(page)
    set_number(page, "Speed ×", 0.3)  # slow enough to see it grow on a busy machine (SwiftShader)
    plot_before = page.locator("canvas").nth(1).screenshot()
    run(page)
    seen = [wait_for(lambda: samples(page), timeout_s=120)]
    assert canvas_variance(page) > 50  # the 3D view shows something: the sheet, the hand, the floor

    def finished() -> bool:
        text = status(page)
        seen.append(samples(text))
        return "Success" in text

    wait_for(finished, timeout_s=180)
    final = status(page)
    assert "shape A" in final and "D → C → E → A" in final, final
    # The plot grew as the run went, to every camera frame of it (500 a second of sim time).
    simulated_s = float(re.search(r"([\d.]+) s simulated", final).group(1))
    assert seen == sorted(seen) and abs(seen[-1] - 500 * simulated_s) <= 3, (seen[-1], simulated_s)
    assert any(0 < n < seen[-1] for n in seen), seen
    assert page.locator("canvas").nth(1).screenshot() != plot_before
    assert page.errors == []


def test_two_tabs_each_run_their_own_simulation(server, pages):
    a, b = pages(server.url + "/live"), pages(server.url + "/live")
    for page, paper in ((a, "A4"), (b, "A5")):
        connected(page)
        choose(page, "Paper", paper)
        set_number(page, "Speed ×", 0.5)
    run(a)
    run(b)
    wait_for(lambda: server.live()["simulations"] == 2, timeout_s=60)
    wait_for(lambda: "Success" in status(a) and "Success" in status(b), timeout_s=240)
    assert "one-handed, A4, vision" in status(a) and "one-handed, A5, vision" in status(b)
    assert "D → C → E → A" in status(a) and "D → E → A" in status(b)  # two different sheets
    wait_for(lambda: server.live()["simulations"] == 0, timeout_s=10)


def test_closing_a_tab_frees_its_simulation(server, pages):
    wait_for(lambda: server.live()["simulations"] == 0, timeout_s=30)  # the earlier tests' runs are over
    page = pages(server.url + "/live")
    connected(page)
    set_number(page, "Speed ×", 0.05)  # a long run
    run(page)
    wait_for(lambda: samples(page) > 5, timeout_s=60)
    live = server.live()
    (mine,) = [t["id"] for t in live["tabs"] if t["running"]]
    assert live["simulations"] == 1
    page.close()
    wait_for(lambda: server.live()["simulations"] == 0, timeout_s=5)
    wait_for(lambda: mine not in [t["id"] for t in server.live()["tabs"]], timeout_s=5)


def test_a_tab_over_the_cap_is_told_why_and_can_watch(server, pages):
    busy = [pages(server.url + "/live") for _ in range(2)]
    for page in busy:
        connected(page)
        set_number(page, "Speed ×", 0.05)
        run(page)
    wait_for(lambda: server.live()["simulations"] == 2, timeout_s=60)
    late = pages(server.url + "/live")
    connected(late)
    run(late)
    wait_for(lambda: "All 2 simulations are running" in status(late), timeout_s=30)
    late.get_by_text("Watch another tab").click()
    late.get_by_label("Running", exact=True).first.click()
    late.get_by_role("option").first.click()
    late.get_by_role("button", name="Watch").click()
    wait_for(lambda: "watching tab" in status(late) and samples(late) > 0, timeout_s=30)
    assert server.live()["simulations"] == 2  # watching takes no slot
