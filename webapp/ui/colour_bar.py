"""The key to the 3D view: the curvature colour bar in 1/m (concave / flat / convex) and what
the crease lines and the camera's frustum are, as one HTML strip in a page's panel."""

from __future__ import annotations

import viser

from paperviz.view.sheet import BAND_COLORS, BAND_STEP_PER_M, FLAT_BAND
from webapp.ui.scene import CAMERA_COLOR, CREASE_COLOR

TICK_EVERY = 2  # a tick under every other band: 10 1/m apart


def _rgb(c: tuple[int, int, int]) -> str:
    return f"rgb({c[0]},{c[1]},{c[2]})"


def colour_bar_html() -> str:
    """The strip's HTML: one cell per band of the sheet's colours, its centre's curvature
    under every other one, and the three words; then the crease and camera swatches."""
    n = len(BAND_COLORS)
    cells = "".join(f'<div style="background:{_rgb(c)};height:18px"></div>' for c in BAND_COLORS)
    ticks = "".join(f'<div style="text-align:center">{_tick(i - FLAT_BAND)}</div>' for i in range(n))
    grid = f"display:grid;grid-template-columns:repeat({n},1fr)"
    return (
        '<div class="paperviz-colour-bar" style="font-size:0.8em;line-height:1.3;margin:2px 0 6px 0">'
        f"<div><b>Sheet curvature</b> (1/m, bands {BAND_STEP_PER_M:g} 1/m wide)</div>"
        f'<div style="{grid};border:1px solid #888;margin-top:3px">{cells}</div>'
        f'<div style="{grid}">{ticks}</div>'
        '<div style="display:flex;justify-content:space-between"><span>◀ concave</span><span>flat</span>'
        "<span>convex ▶</span></div>"
        '<div style="margin-top:4px">'
        f'<span style="display:inline-block;width:18px;height:4px;background:{_rgb(CREASE_COLOR)};'
        'vertical-align:middle"></span> a crease · '
        f'<span style="display:inline-block;width:14px;height:10px;border:2px solid {_rgb(CAMERA_COLOR)};'
        'vertical-align:middle"></span> the 500 fps camera</div>'
        "</div>"
    )


def _tick(band_from_flat: int) -> str:
    """The tick under a band: its centre's curvature (1/m), every TICK_EVERY bands from flat."""
    if band_from_flat % TICK_EVERY:
        return ""
    value = band_from_flat * BAND_STEP_PER_M
    return "0" if value == 0 else f"{value:+.0f}".replace("-", "−")


def add_colour_bar(gui: viser.GuiApi) -> viser.GuiHtmlHandle:
    """Put the key to the 3D view where the page adds it (its folder or panel)."""
    return gui.add_html(colour_bar_html())
