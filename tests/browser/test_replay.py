"""The replay page in a real browser: a shipped session scrubbed to its trigger, side by side
with a simulation and with a robot's recording, and the link that reopens a view."""

from __future__ import annotations

import json
import re
import time
import urllib.request
from urllib.parse import unquote

from tests.browser.live_page import (
    canvas_variance,
    choose_containing,
    markdown,
    set_number,
    shown_time,
    wait_for,
)

A = "one-handed-A4-vision"
ROBOT = "robot-one-handed-A4-synthetic"


def opened(page) -> None:
    page.get_by_role("button", name="Open").wait_for(timeout=60_000)


def image_src(page, n: int) -> str:
    """The address of the n-th camera image of the side panel (0: A's, 1: B's): a new image
    is a new blob address."""
    srcs = [s for s in page.locator("img").evaluate_all("els => els.map(e => e.src)") if s.startswith("blob:")]
    return srcs[n] if len(srcs) > n else ""


def test_a_shipped_session_scrubbed_to_its_trigger_shows_that_moment(server, pages):
    page = pages(server.url + "/replay")
    opened(page)
    choose_containing(page, "A", "one-handed A4 vision")
    page.get_by_role("button", name="Open").click()
    wait_for(lambda: shown_time(markdown(page, "A ")) is not None, timeout_s=60)
    first = image_src(page, 0)
    page.get_by_role("button", name="Go to A's trigger").click()
    wait_for(lambda: shown_time(markdown(page, "A ")) == 1.356, timeout_s=30)
    status = markdown(page, "A ")
    assert "phase swing-down" in status and "shape E" in status, status
    wait_for(lambda: image_src(page, 0) not in ("", first), timeout_s=20)  # the camera frame of that moment
    set_number(page, "Time (s)", 0.5)  # scrub by the timeline
    wait_for(lambda: shown_time(markdown(page, "A ")) == 0.5, timeout_s=30)
    assert "phase grasp" in markdown(page, "A ") or "phase swing-up" in markdown(page, "A ")
    assert page.errors == []


def _both_advance(page) -> tuple[float, float]:
    """A's and B's shown times, read in one go (the page updates both in one message)."""
    texts = page.locator("p").evaluate_all("els => els.map(e => e.innerText)")
    ta = next((shown_time(t) for t in texts if t.startswith("A ")), None)
    tb = next((shown_time(t) for t in texts if t.startswith("B ")), None)
    assert ta is not None and tb is not None
    return ta, tb


def test_side_by_side_with_a_simulation_one_clock_drives_both(server, pages):
    page = pages(server.url + "/replay")
    opened(page)
    choose_containing(page, "A", "one-handed A4 vision")
    choose_containing(page, "Compare with", "a simulation")
    page.get_by_role("button", name="Open").click()
    wait_for(lambda: "the simulation" in markdown(page, "A:"), timeout_s=120)
    wait_for(lambda: shown_time(markdown(page, "B ")) is not None, timeout_s=30)
    plot_before = page.locator("canvas").nth(1).screenshot()
    page.get_by_role("button", name="Play").click()
    first = _both_advance(page)
    time.sleep(2.0)
    later = _both_advance(page)
    assert later[0] > first[0] and later[1] > first[1]  # one clock, both moving
    assert abs((later[1] - later[0]) - (first[1] - first[0])) < 1e-6  # at the same pace
    assert "so B's trigger comes" in markdown(page, "A's trigger at")
    assert page.locator("canvas").nth(1).screenshot() != plot_before  # the comparison plot is drawn
    assert canvas_variance(page) > 50
    assert page.errors == []


def test_side_by_side_with_a_robots_recording_aligned_at_the_trigger(server, pages):
    page = pages(server.url + f"/replay?a={A}&b={ROBOT}&align=trigger&t=1.356")
    opened(page)
    wait_for(lambda: shown_time(markdown(page, "B ")) is not None, timeout_s=60)
    a, b = markdown(page, "A "), markdown(page, "B ")
    assert shown_time(a) == 1.356 and "synthetic robot" in b
    assert abs(shown_time(b) - 1.360) < 0.003  # its own trigger (found in its camera's bends)
    assert "so B's trigger comes" in markdown(page, "A's trigger at")
    wait_for(lambda: image_src(page, 1) != "", timeout_s=20)  # the robot's camera frame shows
    assert page.errors == []


def test_the_link_reopens_the_same_view(server, pages):
    page = pages(server.url + f"/replay?a={A}&b=two-handed-A4-vision&t=1.39&align=trigger")
    opened(page)
    wait_for(lambda: shown_time(markdown(page, "A ")) == 1.39, timeout_s=60)
    link = markdown(page, "Link to this view:")
    assert f"a={A}" in unquote(link) and "b=two-handed-A4-vision" in link and "align=trigger" in link
    assert "t=1.390" in link
    b_time = shown_time(markdown(page, "B "))
    again = pages(server.url + link.split("`")[-2] if "`" in link else server.url + link.split(": ", 1)[1].strip())
    opened(again)
    wait_for(lambda: shown_time(markdown(again, "A ")) == 1.39, timeout_s=60)
    assert shown_time(markdown(again, "B ")) == b_time


def test_keys_play_and_step_and_export_gives_a_png(server, pages):
    page = pages(server.url + f"/replay?a={A}&t=1.0")
    opened(page)
    wait_for(lambda: shown_time(markdown(page, "A ")) == 1.0, timeout_s=60)
    page.get_by_text("paperviz · replay").first.click()  # the page has the focus, not a text field
    page.keyboard.press("ArrowRight")
    wait_for(lambda: shown_time(markdown(page, "A ")) == 1.002, timeout_s=20)
    page.keyboard.press("ArrowLeft")
    page.keyboard.press("ArrowLeft")
    wait_for(lambda: shown_time(markdown(page, "A ")) == 0.998, timeout_s=20)
    page.keyboard.press("Space")
    wait_for(lambda: (shown_time(markdown(page, "A ")) or 0) > 1.05, timeout_s=30)
    page.keyboard.press("Space")
    with page.expect_download(timeout=60_000) as download:
        page.get_by_role("button", name="Export PNG").click()
    path = download.value.path()
    assert download.value.suggested_filename.endswith(".png")
    assert open(path, "rb").read(8) == b"\x89PNG\r\n\x1a\n"


def test_the_hardware_path_a_robots_bag_beside_a_simulation_of_it(server, pages):
    """The shipped robot bag (a raw rosbag2) converts on opening and plays beside a
    simulation with the parameters its label gives, aligned at the trigger."""
    page = pages(server.url + f"/replay?a={ROBOT}&b=sim&align=trigger&t=1.39")
    opened(page)
    wait_for(lambda: "the simulation" in markdown(page, "A:"), timeout_s=120)
    wait_for(lambda: shown_time(markdown(page, "B ")) is not None, timeout_s=30)
    ta, tb = _both_advance(page)
    assert ta == 1.39 and abs(tb - 1.386) < 0.01  # the simulation's trigger (1.356 s) against the bag's (1.360 s)
    gap = markdown(page, "A's trigger at")
    assert "A's trigger at 1.360 s, B's at 1.356 s" in gap and "B's clock = A's − 4.0 ms" in gap
    assert "so B's trigger comes at the same moment as A's (at 1.360 s on A's clock)" in gap
    wait_for(lambda: image_src(page, 0) != "" and image_src(page, 1) != "", timeout_s=20)
    assert page.errors == []


def stored_runs(server) -> list[str]:
    with urllib.request.urlopen(server.url + "/api/sessions") as r:
        return sorted(s["id"] for s in json.load(r)["sessions"] if s["kind"] == "run")


def test_a_simulation_for_b_is_shown_from_the_start_and_stored_once(server, pages):
    """At the first moment B shows its first frame at a time of its own trial (not −0.002 s
    and no sheet), the alignment names both triggers' times, and a second page load shows
    the same stored run instead of storing another copy."""
    url = server.url + f"/replay?a={A}&b=sim&align=trigger"
    page = pages(url)
    opened(page)
    wait_for(lambda: "the simulation" in markdown(page, "A:"), timeout_s=180)
    wait_for(lambda: shown_time(markdown(page, "B ")) is not None, timeout_s=30)
    b = markdown(page, "B ")
    assert float(re.search(r"t = (-?[\d.]+) s", b).group(1)) >= 0.0, b
    wait_for(lambda: image_src(page, 1) != "", timeout_s=20)  # B's first camera frame
    sentence = markdown(page, "A's trigger at")
    assert "(each in its own trial). Aligned at the trigger: B's clock = A's" in sentence
    assert "B's trigger comes at the same moment as A's" in sentence
    assert canvas_variance(page) > 50
    runs = stored_runs(server)
    again = pages(url)
    opened(again)
    wait_for(lambda: "the simulation" in markdown(again, "A:"), timeout_s=120)
    assert markdown(again, "A:") == markdown(page, "A:")  # the same run, by its label
    assert stored_runs(server) == runs
    assert page.errors == [] and again.errors == []
