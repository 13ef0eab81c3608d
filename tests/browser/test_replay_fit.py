"""The replay page's "Simulate with fitted parameters" in a real browser: beside the shipped
robot bag, the fit runs on the server (its progress shown), then its values and residuals
and, as B, the simulation with the fitted parameters."""

from __future__ import annotations

import re

from tests.browser.live_page import markdown, set_number, shown_time, wait_for

ROBOT = "robot-one-handed-A4-synthetic"


def test_simulate_with_fitted_parameters_beside_a_robots_recording(server, pages):
    page = pages(server.url + f"/replay?a={ROBOT}&t=1.39")
    page.get_by_role("button", name="Simulate with fitted parameters").wait_for(timeout=60_000)
    wait_for(lambda: "synthetic robot" in markdown(page, "A "), timeout_s=60)
    set_number(page, "Max evaluations", 2)  # a short fit; docs/fit.md has the full one's figures
    page.get_by_role("button", name="Simulate with fitted parameters").click()
    wait_for(lambda: markdown(page, "Fitting bending, drag to A"), timeout_s=30)  # its progress
    wait_for(lambda: markdown(page, "Fitted to A"), timeout_s=240)
    folder = page.locator("table").filter(has_text="fitted").first.inner_text()
    values = {row.split()[0]: float(row.split()[2]) for row in folder.splitlines()[1:] if row.split()}
    assert set(values) == {"bending", "drag"} and all(0.5 < v < 2.0 for v in values.values()), folder
    residual = markdown(page, "Residual")
    before, after = (float(x) for x in re.findall(r"RMS bend ([\d.]+) rad", residual))
    assert after <= before, residual
    wait_for(lambda: "the simulation with fitted parameters" in markdown(page, "A:"), timeout_s=120)
    assert f"RMS bend {before:.3f} → {after:.3f} rad" in markdown(page, "A:")
    # B is a whole trial on one of the server's two simulation slots, which the suite's other
    # tabs may still hold for a while: as long to appear as the fitted run's message above.
    wait_for(lambda: shown_time(markdown(page, "B ")) is not None, timeout_s=120)
    assert "one-handed A4 vision" in markdown(page, "B ")  # B: the closed-loop trial with the fitted values
    assert "so B's trigger comes" in markdown(page, "A's trigger at")
    link = markdown(page, "Link to this view:")
    assert "b=fit" in link and "fit=bending%2Cdrag" in link
    assert page.errors == []
