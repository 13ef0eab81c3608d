"""What a student sees in a real browser: the landing page, and the live demo running."""

from __future__ import annotations

import re
import time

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
    set_number(page, "Speed ×", 0.15)  # slow enough (17 s) to see it grow on a busy machine (SwiftShader)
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
    assert "shape A" in final and "D → E → C → A" in final, final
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
    assert "D → E → C → A" in status(a) and "D → E → A" in status(b)  # two different sheets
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
    for page in busy:  # paused, each keeps its slot however long a busy machine takes below
        wait_for(lambda: samples(page) > 0, timeout_s=60)
        page.get_by_role("button", name="Pause").click()
        wait_for(lambda: page.get_by_role("button", name="Resume").count() == 1, timeout_s=10)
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


def test_a_browser_that_stops_reading_stalls_nobody(server, pages):
    """A tab whose connection still stands but reads nothing (a frozen laptop) while its
    simulation runs; another tab's run goes on at its speed and finishes."""
    import msgspec
    import zstandard
    from viser import _messages as vm
    from websockets.sync.client import connect

    import viser

    camera = vm.ViewerCameraMessage(wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.3, -0.4, 0.2), fov=0.9, near=0.01,
                                    far=100.0, image_height=800, image_width=1200, look_at=(0.0, 0.0, 0.0),
                                    up_direction=(0.0, 0.0, 1.0))
    ws_url = server.url.replace("http", "ws") + "/live"
    frozen = connect(ws_url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None, compression=None)
    try:
        frozen.send(msgspec.msgpack.encode(camera.as_serializable_dict()))
        run_button = None
        while True:  # read the whole page once (until it goes quiet), to find its Run button
            try:
                frame = frozen.recv(timeout=2 if run_button else 30)
            except TimeoutError:
                break
            size = int.from_bytes(frame[8:16], "little")
            for m in msgspec.msgpack.decode(zstandard.ZstdDecompressor().decompress(frame[16:16 + size]))["messages"]:
                if m.get("type") == "GuiButtonMessage" and m["props"].get("label") == "Run":
                    run_button = m["uuid"]
        click = vm.GuiUpdateMessage(run_button, {"value": True})
        frozen.send(msgspec.msgpack.encode(click.as_serializable_dict()))  # runs, and never reads again
        wait_for(lambda: server.live()["simulations"] >= 1, timeout_s=30)
        page = pages(server.url + "/live")
        connected(page)
        set_number(page, "Speed ×", 0.5)
        start = time.monotonic()
        run(page)
        wait_for(lambda: "Success" in status(page), timeout_s=120)
        took = time.monotonic() - start
        assert took < 60, took  # 2.6 s of sim at 0.5×: seconds, not a stall
        assert server.live()["clients"] >= 2  # the frozen one is still connected
    finally:
        frozen.close()


def test_the_predictive_trigger_sees_through_a_hidden_dot(server, pages):
    page = pages(server.url + "/live")
    connected(page)
    choose(page, "Trigger", "predictive")
    page.get_by_label("A finger hides a dot", exact=True).first.check()
    set_number(page, "Speed ×", 1.0)
    run(page)
    wait_for(lambda: "Success" in status(page) or "Failure" in status(page), timeout_s=240)
    assert "Success" in status(page), status(page)
    events = page.locator("p, li").filter(has_text="hidden dot predicted").all_inner_texts()
    assert any("go straight" in e for e in events), events  # the switch came from the prediction
    assert page.errors == []
