"""The live page on a 1280×720 projector: the 3D view, Run, the colour bar and both plots on
screen at once; the shape plot's axis names A…E; after a run the legends read numbers, not
uPlot's "--", and every bend drawn stays inside the bend plot (its range holds the peaks).

uPlot draws its axes and lines on a canvas, so the page is opened with a small recorder of
what each 2D canvas draws (RECORDER): the text of every fillText since its last clear, and the
vertical extent (px) of every stroked path with its colour.
"""

from __future__ import annotations

import re

import pytest

from paperviz.sim.what_if import WHAT_IFS
from tests.browser.conftest import ARTIFACTS
from tests.browser.live_page import connected, run, set_number, status, wait_for

PROJECTOR = {"width": 1280, "height": 720}
RECORDER = """(() => {
  const ctx = CanvasRenderingContext2D.prototype;
  const text = ctx.fillText, stroke = ctx.stroke, clear = ctx.clearRect;
  ctx.clearRect = function (x, y) {
    if (x === 0 && y === 0) { this.canvas.__texts = []; this.canvas.__strokes = []; }
    return clear.apply(this, arguments);
  };
  ctx.fillText = function (t, x, y) {
    (this.canvas.__texts ||= []).push({text: String(t), x, y});
    return text.apply(this, arguments);
  };
  for (const name of ["moveTo", "lineTo"]) {
    const f = Path2D.prototype[name];
    Path2D.prototype[name] = function (x, y) { if (Number.isFinite(y)) (this.__ys ||= []).push(y); return f.call(this, x, y); };
  }
  ctx.stroke = function (path) {
    if (path && path.__ys && path.__ys.length)
      (this.canvas.__strokes ||= []).push({style: String(this.strokeStyle), top: Math.min(...path.__ys),
                                           bottom: Math.max(...path.__ys)});
    return stroke.apply(this, arguments);
  };
})();"""
# What a chart drew, in css px from the viewport's top: its texts, its lines and its plot area.
DRAWN = """(title) => {
  const chart = [...document.querySelectorAll(".uplot")].find(u => u.querySelector(".u-title")?.textContent.startsWith(title));
  const canvas = chart.querySelector("canvas"), over = chart.querySelector(".u-over");
  const c = canvas.getBoundingClientRect(), o = over.getBoundingClientRect(), k = canvas.height / c.height;
  return {texts: (canvas.__texts || []).map(t => ({text: t.text, x: t.x / k + c.left, y: t.y / k + c.top})),
          strokes: (canvas.__strokes || []).map(s => ({style: s.style, top: s.top / k + c.top, bottom: s.bottom / k + c.top})),
          plot: {left: o.left, top: o.top, bottom: o.bottom}, legend: chart.querySelector(".u-legend").innerText};
}"""
BEND_LINES = ("#1f77b4", "#d62728")  # α and β, camera and true (webapp/live/plots.py)


@pytest.fixture(scope="module")
def projector(server, browser, request):
    """One /live tab at 1280×720 with the canvas recorder, connected."""
    page = browser.new_page(viewport=PROJECTOR)
    page.errors = []
    page.on("pageerror", lambda e: page.errors.append(str(e)))
    page.add_init_script(RECORDER)
    page.goto(server.url + "/live", wait_until="load")
    connected(page)
    page.get_by_text("Shape over time").wait_for(timeout=60_000)
    yield page
    if request.session.testsfailed:
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "test_layout-projector.png"))
    page.close()


def on_screen(box: dict | None) -> bool:
    return (box is not None and box["x"] >= 0 and box["y"] >= 0 and box["x"] + box["width"] <= PROJECTOR["width"]
            and box["y"] + box["height"] <= PROJECTOR["height"])


def chart(page, title: str):
    return page.locator(".uplot").filter(has=page.locator(".u-title", has_text=title)).first


def test_the_view_run_the_colour_bar_and_both_plots_fit_a_projector(projector):
    page = projector
    view = page.locator("canvas").first.bounding_box()
    assert view["width"] > 700 and view["height"] >= 700, view  # the 3D view is the biggest thing on screen
    assert on_screen(page.get_by_role("button", name="Run", exact=True).bounding_box())
    assert on_screen(page.locator(".paperviz-colour-bar").bounding_box())
    for title in ("Edge bend", "Shape over time"):
        box = chart(page, title).bounding_box()
        assert on_screen(box) and box["height"] > 120, (title, box)  # the whole chart, legend and all
    # The less used folders start closed: their titles show, not what is in them.
    for folder in ("What if…", "Watch another tab", "Legend"):
        assert page.get_by_text(folder, exact=True).first.is_visible(), folder
    assert not page.get_by_role("button", name=WHAT_IFS[0].title, exact=True).is_visible()
    assert not page.get_by_role("button", name="Watch", exact=True).is_visible()
    assert not page.get_by_text("are named after the more curved edge").is_visible()
    assert page.errors == []


def test_the_shape_plot_names_the_letters_a_at_the_top(projector):
    drawn = projector.evaluate(DRAWN, "Shape over time")
    axis = [t for t in drawn["texts"] if t["x"] < drawn["plot"]["left"]]  # left of the plot area: the y axis
    assert [t["text"] for t in sorted(axis, key=lambda t: t["y"])] == list("ABCDE"), drawn["texts"]


def test_after_a_run_the_legends_read_numbers_and_the_bends_stay_on_the_chart(projector):
    page = projector
    before = page.evaluate(DRAWN, "Edge bend")["legend"]
    assert "--" not in before
    set_number(page, "Speed ×", 1.0)
    run(page)
    wait_for(lambda: "Success" in status(page), timeout_s=240)
    wait_for(lambda: re.search(r"A \d", page.evaluate(DRAWN, "Shape over time")["legend"]), timeout_s=10)
    bend, shape = page.evaluate(DRAWN, "Edge bend"), page.evaluate(DRAWN, "Shape over time")
    for drawn in (bend, shape):
        assert "--" not in drawn["legend"], drawn["legend"]
    legend = " ".join(bend["legend"].split())
    for reading in (r"β camera −?\d+\.\d\d", r"β true −?\d+\.\d\d", r"trigger fired ×\d", r"edge not seen \d+\.\d\d s"):
        assert re.search(reading, legend), (reading, legend)
    assert re.search(r"A \d+\.\d\d s", " ".join(shape["legend"].split())), shape["legend"]  # its time in A
    # Every bend line lies inside the plot area: the y range holds the run's highest and lowest bends.
    lines = [s for s in bend["strokes"] if s["style"] in BEND_LINES]
    assert len(lines) >= 2, bend["strokes"]
    top, bottom = bend["plot"]["top"], bend["plot"]["bottom"]
    assert min(s["top"] for s in lines) >= top - 1 and max(s["bottom"] for s in lines) <= bottom + 1, (lines, bend["plot"])
    # ... and uses it: the peak reaches the upper part of the chart, not a sliver in its middle.
    assert min(s["top"] for s in lines) < top + 0.35 * (bottom - top)
    assert page.errors == []
