"""B as a simulation: the "Simulation for B" folder (A's parameters, adjustable before it runs)
and the "Fit the simulator to A" folder (a fit job on the server, webapp/fits.py, followed
without blocking the page; then the simulation with the fitted parameters). Either run goes
to a simulation worker and is stored as a run the first time its parameters are asked for
(reuse.py: the same parameters by the same code are that run again), and is shown as B."""

from __future__ import annotations

import dataclasses
import logging
import threading
from typing import TYPE_CHECKING, Any, Callable, Protocol

import viser

from paperviz.errors import InvalidParameter
from paperviz.sim.config import config_from_dict
from paperviz.studies.fit.parameters import DEFAULT_PARAMS, PARAMETERS, parse_params
from paperviz.studies.fit.solve import MAX_ITERATIONS, FitResult
from webapp.fits import FitJob, FitsBusy
from webapp.replay.recordings import FITTED, SIMULATION, RecordingsPanel, Side, open_side
from webapp.replay.reuse import simulated_session
from webapp.runs import RunFailed
from webapp.simulations import AtCapacity
from webapp.ui.options import OptionWidgets

if TYPE_CHECKING:
    from paperviz.replay.player import Player
    from webapp.sessions import Session, SessionStore
    from webapp.ui.page import Guard

log = logging.getLogger("paperviz.replay")

FIT_FOLLOW_S = 0.5  # how often the page reads a running fit's progress
SIM_FIELDS = ("paper", "trigger", "stiffness_factor", "seed")  # what the page lets one change of A's


class Page(Protocol):
    """What of the replay page (webapp/replay/page.py) B's simulation reads and sets."""

    client: Any
    app: Any
    store: "SessionStore"
    recordings: RecordingsPanel
    guard: "Guard"
    say: Callable[[str], None]
    a: Side | None
    b: Side | None
    b_is: str | None
    closed: bool

    @property
    def player(self) -> "Player | None": ...

    def set_b(self, side_b: Side, align: str = "start", offset: float = 0.0) -> None: ...

    def changed(self) -> None: ...


class SimulatedB:
    """The two folders, and B made by them for `page` (its A, its B, its status line)."""

    def __init__(self, page: Page) -> None:
        self.page = page
        gui = page.client.gui
        with gui.add_folder("Simulation for B", expand_by_default=False) as self.sim_folder:
            gui.add_markdown("The simulation for B takes A's parameters; change them here before it runs.")
            self.sim = OptionWidgets(gui, SIM_FIELDS, initial={"paper": "A4", "trigger": "vision"}, hints=False)
            self.sim_button = gui.add_button("Run the simulation", icon=viser.Icon.PLAYER_PLAY)
        with gui.add_folder("Fit the simulator to A"):
            gui.add_markdown("Finds the parameters whose simulation matches A's bends and trigger best "
                             "(docs/fit.md), then shows that simulation as B.")
            self.fit_boxes = {name: gui.add_checkbox(f"Fit {name}", name in DEFAULT_PARAMS, hint=p.description)
                              for name, p in PARAMETERS.items()}
            self.fit_iterations = gui.add_number("Max evaluations", MAX_ITERATIONS, min=1, max=100, step=1)
            self.fit_button = gui.add_button("Simulate with fitted parameters", icon=viser.Icon.CHART_LINE)
            self.fit_status = gui.add_markdown("")

    def wire(self) -> None:
        self.sim_button.on_click(self.page.guard.on(self.simulate))
        self.fit_button.on_click(self.page.guard.on(self.simulate_fitted))

    # ----------------------------------------------------------------------- A's parameters

    def prefill(self, rec) -> None:
        """The "Simulation for B" widgets from A's recording."""
        c = rec.config or {}
        if rec.summary.paper in self.sim["paper"].options:
            self.sim.set("paper", rec.summary.paper)
        if c.get("trigger") in self.sim["trigger"].options:
            self.sim.set("trigger", c["trigger"])
        self.sim.set("stiffness_factor", c.get("stiffness_factor", 1.0))
        self.sim.set("seed", int(c.get("seed", rec.summary.seed or 0)))

    def simulate(self, align: str | None = None, offset: float = 0.0) -> None:
        """B: a simulation with A's parameters (as set under "Simulation for B"), run to the end."""
        page = self.page
        if page.a is None:
            page.say("Open a recording as A first.")
            return
        rec = page.a.recording
        base = dict(rec.config or {})
        if not base.get("scenario"):
            base["scenario"] = rec.summary.operation or "one-handed"
        v = self.sim.values()
        base.update(paper=v["paper"], trigger=v["trigger"], stiffness_factor=float(v["stiffness_factor"]),
                    seed=int(v["seed"]))
        config = dataclasses.asdict(config_from_dict(base, ignore_unknown=True))
        page.say("Simulating B with A's parameters …")
        session = self._run(config, "replay")
        if session is None:
            return
        self._show_as_b(session, "sim", align, offset)
        page.say(f"**A:** {rec.label} · **B:** the simulation with A's parameters: {page.b.recording.label}. "
                 "Press **Play** (or space).")

    def _run(self, config: dict, who: str, prefix: str = "") -> "Session | None":
        """The run of config: the one stored when these parameters were simulated by this
        code before (webapp/replay/reuse.py), else a trial run to the end on a simulation
        worker and stored; its session, or None when it could not be had (said on the page,
        after prefix)."""
        page = self.page
        try:
            session, _ = simulated_session(page.app, config, who)
        except AtCapacity as err:
            return self._say_none(f"{prefix}every simulation slot is busy ({err}); try again in a few seconds.")
        except RunFailed as err:
            return self._say_none(f"{prefix}the simulation could not run: {err}")
        return session if session is not None else self._say_none("The simulation ran but its log cannot be read.")

    def _show_as_b(self, session: "Session", kind: str, align: str | None, offset: float) -> None:
        """The simulated run as B ("sim" or "fit"), aligned at align (default: at the trigger
        when A has one)."""
        page = self.page
        page.recordings.refresh()
        start = "trigger" if page.a.recording.trigger_s is not None else "start"
        page.set_b(open_side(page.store, session), align or start, offset)
        page.b_is = kind
        page.recordings.pick_b.value = SIMULATION if kind == "sim" else FITTED

    def _say_none(self, text: str) -> None:
        self.page.say(text[:1].upper() + text[1:])

    # ----------------------------------------------------------------------- fitted parameters

    def fitted_params(self) -> tuple[str, ...]:
        return tuple(n for n, box in self.fit_boxes.items() if box.value)

    def check_fit_boxes(self, names: str) -> None:
        """Tick the parameters a link names (fit=bending,drag)."""
        try:
            wanted = set(parse_params(names))
        except InvalidParameter as err:
            self.fit_status.content = f"The link's fit={names!r} is not a list of parameters: {err.allowed}."
            return
        for n, box in self.fit_boxes.items():
            box.value = n in wanted

    def simulate_fitted(self, align: str | None = None, offset: float = 0.0, t: float | None = None) -> None:
        """B: the simulation with the parameters fitted to A (a fit job on the server, followed
        here without blocking the page), its values and residuals under "Fit the simulator to A"."""
        page = self.page
        if page.a is None:
            page.say("Open a recording as A first.")
            return
        params = self.fitted_params()
        if not params:
            self.fit_status.content = "Tick at least one parameter to fit."
            return
        session = page.store.get(page.a.session_id)
        if session is None:
            page.say("A is no longer stored here.")
            return
        try:
            job = page.app.fits.start(session, params, int(self.fit_iterations.value))
        except FitsBusy as err:
            self.fit_status.content = f"**Not now:** {err}; try again when it is done."
            return
        page.say(f"Fitting the simulator to **{page.a.recording.label}** …")
        self.fit_status.content = f"**Fitting** {', '.join(params)} to A …"
        a_id = page.a.session_id
        threading.Thread(target=page.guard, args=(lambda: self._follow_fit(job, a_id, align, offset, t),),
                         daemon=True, name="paperviz-replay-fit").start()

    def _follow_fit(self, job: FitJob, a_id: str, align: str | None, offset: float, t: float | None) -> None:
        """Show a fit's progress until it ends, then its result and B (unless A changed meanwhile)."""
        page = self.page

        def gone() -> bool:
            return page.closed or page.a is None or page.a.session_id != a_id

        while not job.finished.wait(FIT_FOLLOW_S):
            if gone():
                return
            self.fit_status.content = (f"**Fitting** {', '.join(job.params)} to A: {job.done} of about "
                                       f"{max(job.total, job.done)} trials …")
        if gone():
            return
        if job.result is None:
            self.fit_status.content = f"**The fit did not work:** {job.error}"
            page.say("The fit did not work (see **Fit the simulator to A**).")
            return
        result = job.result
        self.fit_status.content = fit_summary(result)
        page.say("Fitted; simulating B with the fitted parameters …")
        session = self._run(dataclasses.asdict(result.config), "replay fit", "Fitted, but ")
        if session is None:
            return
        rec = page.a.recording
        self._show_as_b(session, "fit", align, offset)
        if t is not None and page.player is not None:
            page.player.seek(t)
        page.changed()
        values = ", ".join(f"{n} {v:.3g}" for n, v in result.values.items())
        page.say(f"**A:** {rec.label} · **B:** the simulation with fitted parameters ({values}; RMS bend "
                 f"{result.before.rms_rad:.3f} → {result.after.rms_rad:.3f} rad): {page.b.recording.label}. "
                 "Press **Play** (or space).")


def fit_summary(result: FitResult) -> str:
    """The fitted values and the residual before and after, as the page shows them."""
    rows = ["| parameter | default | fitted | ± 1 s.e. |", "|---|---|---|---|"]
    for n in result.params:
        p, sigma = PARAMETERS[n], result.uncertainty[n]
        unit = f" {p.unit}" if p.unit else ""
        rows.append(f"| {n} | {result.start[n]:.4g}{unit} | **{result.values[n]:.4g}**{unit} | "
                    f"{'—' if sigma is None else f'{sigma:.2g}'} |")

    def residual(r) -> str:
        trig = "".join(f", trigger {k} {'none' if v is None else f'{v:+.0f} ms'}" for k, v in r.trigger_ms.items())
        return f"RMS bend {r.rms_rad:.3f} rad{trig}"

    state = "converged" if result.converged else "stopped at the evaluation limit"
    return (f"**Fitted to A** ({result.evaluations} trials, {result.wall_s:.0f} s, {state}):\n\n" + "\n".join(rows)
            + f"\n\n**Residual** (A against the simulation with A's switches): before {residual(result.before)}; "
            f"**after {residual(result.after)}**.\n\nShown as B: the simulation with these parameters, its own "
            "camera deciding its switches.")
