"""The live page's widgets in one tab, and the run they ask for.

`LivePage(client)` lays the page out for a 1280×720 projector (playback first, so Run is on
screen, then the trial's parameters and the events, the what-ifs, watching and the legend
folded; the colour bar, the plots and the camera image on the right) and holds the handles;
`show_preset(name)` sets the Trial controls to a what-if's trial (its note says what else it
changes), and a note under the Paper says before Run when the operation cannot succeed on
it; `request()` turns the widgets' values into a validated start (a bad value is refused
here, before any worker is asked).
"""

from __future__ import annotations

from dataclasses import asdict

import viser
from pydantic import ValidationError

from paperviz.sim.limits import known_failure
from paperviz.sim.what_if import WHAT_IFS, what_if
from paperviz.errors import PaperVizError
from paperviz.sim.options import field_errors
from webapp.live.channel import StartRequest
from webapp.live.legend import INTRO, LEGEND
from webapp.live.plots import LivePlots
from webapp.ui.options import OptionWidgets
from webapp.ui.colour_bar import add_colour_bar
from webapp.ui.page import StatusLine, add_reset_view, blank_image, dock, look_from, open_page

READY = "Choose a set-up, then start it with the green button."
OCCLUSION = {"two-handed": (1.3, 0.3), "one-handed": (1.25, 0.2)}  # a finger hides a dot around the switch
TRIAL_FIELDS = ("scenario", "paper", "orientation", "stiffness_factor", "trigger", "noise_sigma")
# At 1280×720 the 3D view keeps 1280 − 270 − 290 = 720 px between the two panels.
CONTROLS_WIDTH = 270  # the left panel (the trial and playback controls), px
PANEL_WIDTH = 290  # the right panel (the colour bar, the plots, the camera image), px


class Refused(Exception):
    """The widgets hold a value a trial does not take; the message says which and why."""


class LivePage:
    """The widgets of one live tab (see the module docstring)."""

    def __init__(self, client: viser.ClientHandle) -> None:
        gui = client.gui
        open_page(gui, INTRO)
        self.status = StatusLine(gui, READY)
        with gui.add_folder("Playback"):
            self.speed = gui.add_slider("Speed ×", 0.05, 1.0, 0.05, 0.5, hint="slow motion; 1× is real time")
            self.run_button = gui.add_button("Run", color="green", icon=viser.Icon.PLAYER_PLAY)
            self.pause_button = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE, disabled=True)
            self.step_button = gui.add_button("Step one frame", icon=viser.Icon.PLAYER_TRACK_NEXT, disabled=True)
            self.reset_button = gui.add_button("Reset", icon=viser.Icon.REFRESH)
            self.reset_view_button = add_reset_view(gui)
        with gui.add_folder("Trial"):
            self.preset_note = gui.add_markdown("", visible=False)
            self.trial = OptionWidgets(gui, TRIAL_FIELDS[:2], initial={"scenario": "one-handed"})
            self.paper_note = gui.add_markdown("", visible=False)
            for name in TRIAL_FIELDS[2:]:
                self.trial.add(gui, name)
            self.occlude = gui.add_checkbox("A finger hides a dot", False,
                                            hint="a fingertip covers one printed dot around the switch")
            self.seed = self.trial.add(gui, "seed")
        self.preset: str | None = None  # the what-if the controls show (Run repeats it)
        for handle in (*self.trial.handles.values(), self.occlude):
            handle.on_update(self._changed_by_hand)
        with gui.add_folder("What if…", expand_by_default=False):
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
        with panel.add_tab("Plots and camera", viser.Icon.CHART_LINE):
            self.colour_bar = add_colour_bar(gui)
            self.plots = LivePlots(gui)
            self.image_note = gui.add_markdown("**The camera's view** (what vision sees, 500 fps)")
            self.image = gui.add_image(blank_image(), label=None, format="jpeg")
        dock(gui, panel, PANEL_WIDTH, CONTROLS_WIDTH)
        look_from(client, (0.26, -0.36, 0.2), (0.0, -0.02, -0.06))

    def show_preset(self, name: str) -> None:
        """Set the Trial controls to what what-if `name` runs and say what else it changes (its
        program); Run repeats it until a control is changed by hand."""
        w = what_if(name)
        config = w.trial_config()
        for field in TRIAL_FIELDS:
            self.trial.set(field, getattr(config, field))
        self.occlude.value = config.occlusion is not None
        self.preset = name
        self.preset_note.content = (f"**What if: {w.title}.** The controls show its trial. {w.explains} "
                                    "Run repeats it; change a control to leave it.")
        self.preset_note.visible = True
        self._note_paper()

    def _changed_by_hand(self, event) -> None:
        """A person changed a Trial control (the page's own sets come with no client): the
        controls no longer show the what-if, so Run runs what they show."""
        if event.client is None:
            return
        self.preset = None
        self.preset_note.visible = False
        self._note_paper()

    def _note_paper(self) -> None:
        """Say before Run when this operation cannot succeed on this paper, and why."""
        why = known_failure(self.trial.value("scenario"), self.trial.value("paper"))
        self.paper_note.content = f"⚠ {why}" if why else ""
        self.paper_note.visible = why is not None

    def request(self) -> StartRequest:
        """The run the controls show (a what-if's, program and all, while they show one);
        Refused, saying why, when a value is not one a trial takes."""
        preset = self.preset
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
        self.plots.clear()
        self.events_md.content = "—"
