"""The live page's widgets in one tab, and the run they ask for.

`LivePage(client)` lays the page out (the trial's parameters, playback, what-ifs, watching,
events, legend; the camera image and the plots on the right) and holds the handles;
`request(preset)` turns the widgets' values into a validated start (a bad value is refused
here, before any worker is asked).
"""

from __future__ import annotations

from dataclasses import asdict

import viser
from pydantic import ValidationError

from paperviz.sim.what_if import WHAT_IFS, what_if
from paperviz.errors import PaperVizError
from paperviz.sim.options import field_errors
from paperviz.view.plots import BEND_RANGE_RAD, PlotHistory
from webapp.live.channel import StartRequest
from webapp.live.legend import INTRO, LEGEND
from webapp.ui.options import OptionWidgets
from webapp.ui.page import StatusLine, blank_image, dock, look_from, open_page

READY = "Choose a set-up, then start it with the green button."
OCCLUSION = {"two-handed": (1.3, 0.3), "one-handed": (1.25, 0.2)}  # a finger hides a dot around the switch
TRIAL_FIELDS = ("scenario", "paper", "orientation", "stiffness_factor", "trigger", "noise_sigma")
BEND_SERIES = (
    {"label": "t (s)"},
    {"label": "α camera", "stroke": "#1f77b4", "width": 2},
    {"label": "β camera", "stroke": "#d62728", "width": 2},
    {"label": "α true", "stroke": "#1f77b4", "width": 1, "dash": [4, 4]},
    {"label": "β true", "stroke": "#d62728", "width": 1, "dash": [4, 4]},
    {"label": "straight +", "stroke": "#888888", "width": 1, "dash": [2, 3]},
    {"label": "straight −", "stroke": "#888888", "width": 1, "dash": [2, 3]},
    {"label": "trigger fired", "stroke": "#f5a623", "width": 0, "points": {"show": True, "size": 7, "fill": "#f5a623"}},
    {"label": "hand switched", "stroke": "#111111", "width": 0,
     "points": {"show": True, "size": 13, "fill": "#2ca02c", "width": 2}},
    {"label": "edge not seen", "stroke": "#e41a1c", "width": 0, "points": {"show": True, "size": 4, "fill": "#e41a1c"}},
)
BEND_SCALES = {"x": {"time": False}, "y": {"range": list(BEND_RANGE_RAD), "auto": False}}
SHAPE_SERIES = ({"label": "t (s)"}, *({"label": k, "stroke": c, "width": 0, "points": {"show": True, "size": 5, "fill": c}}
                                      for k, c in (("A", "#2ca02c"), ("B", "#9467bd"), ("C", "#7f7f7f"),
                                                   ("D", "#ff7f0e"), ("E", "#8c564b"))))
SHAPE_SCALES = {"x": {"time": False}, "y": {"range": [0.5, 5.5], "auto": False}}


class Refused(Exception):
    """The widgets hold a value a trial does not take; the message says which and why."""


class LivePage:
    """The widgets of one live tab (see the module docstring)."""

    def __init__(self, client: viser.ClientHandle) -> None:
        gui = client.gui
        open_page(gui, INTRO)
        self.status = StatusLine(gui, READY)
        with gui.add_folder("Trial"):
            self.trial = OptionWidgets(gui, TRIAL_FIELDS, initial={"scenario": "one-handed"})
            self.occlude = gui.add_checkbox("A finger hides a dot", False,
                                            hint="a fingertip covers one printed dot around the switch")
            self.seed = self.trial.add(gui, "seed")
        with gui.add_folder("Playback"):
            self.speed = gui.add_slider("Speed ×", 0.05, 1.0, 0.05, 0.5, hint="slow motion; 1× is real time")
            self.run_button = gui.add_button("Run", color="green", icon=viser.Icon.PLAYER_PLAY)
            self.pause_button = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE, disabled=True)
            self.step_button = gui.add_button("Step one frame", icon=viser.Icon.PLAYER_TRACK_NEXT, disabled=True)
            self.reset_button = gui.add_button("Reset", icon=viser.Icon.REFRESH)
        with gui.add_folder("What if…"):
            gui.add_markdown("Each preset changes one thing and shows a failure the paper describes.")
            self.what_if_buttons = {w.name: gui.add_button(w.title, hint=w.explains) for w in WHAT_IFS}
        with gui.add_folder("Watch another tab", expand_by_default=False):
            self.watch_note = gui.add_markdown("While every simulation slot is busy you can watch one here.")
            self.watch_choice = gui.add_dropdown("Running", ("(none)",), initial_value="(none)")
            self.watch_button = gui.add_button("Watch")
        with gui.add_folder("Events", expand_by_default=True):
            self.events_md = gui.add_markdown("—")
        with gui.add_folder("Legend", expand_by_default=False):
            gui.add_markdown(LEGEND)
        panel = gui.add_panel()
        with panel.add_tab("Camera and curvature", viser.Icon.CAMERA):
            self.image_note = gui.add_markdown("**The camera's view** (what vision sees, 500 fps)")
            self.image = gui.add_image(blank_image(), label=None, format="jpeg")
            empty = PlotHistory(0.0)
            self.bend_plot = gui.add_uplot(data=empty.bend_series(), series=BEND_SERIES, scales=BEND_SCALES,
                                           title="Edge bend (rad) over time (s)", aspect=1.5)
            self.shape_plot = gui.add_uplot(data=empty.shape_series(), series=SHAPE_SERIES, scales=SHAPE_SCALES,
                                            title="Shape over time: A (top) … E (bottom)", aspect=2.4)
        dock(gui, panel, 400)
        look_from(client, (0.26, -0.36, 0.2), (0.0, -0.02, -0.06))

    def request(self, preset: str | None = None) -> StartRequest:
        """The run the widgets ask for (a what-if preset sets its own trial); Refused, saying
        why, when a value is not one a trial takes."""
        try:
            if preset is not None:
                config = what_if(preset).trial_config(seed=int(self.seed.value))
            else:
                scenario = self.trial.value("scenario")
                hidden = list(OCCLUSION[scenario]) if self.occlude.value and scenario in OCCLUSION else None
                config = self.trial.options(occlusion=hidden).to_config()
        except ValidationError as err:
            raise Refused("; ".join(f"{e['field']} {e['message']}" for e in field_errors(err))) from None
        except PaperVizError as err:
            raise Refused(str(err)) from None
        label = f"{config.scenario}, {config.paper}, {config.trigger}" + (f" ({preset})" if preset else "")
        return StartRequest(asdict(config), preset, float(self.speed.value), label)

    def reset_plots(self) -> None:
        empty = PlotHistory(0.0)
        self.bend_plot.data = empty.bend_series()
        self.shape_plot.data = empty.shape_series()
        self.events_md.content = "—"
