"""`paperviz experiment`, `window`, `fit` and `converge`: the studies (paperviz.studies), their
trials on local processes or a Ray cluster (--cluster), their charts (paperviz.studies.figures)."""

from __future__ import annotations

import dataclasses
import json
from typing import Optional

import typer
from rich.table import Table

from paperviz.cli.common import (AIR_OPTION, CLUSTER_OPTION, CREASE_RULE_OPTION, FINGERS_OPTION, JSON_OPTION,
                                 SHEET_SOLVER_OPTION, USAGE_EXIT, WORKERS_OPTION, physics_options, checked, fail_with,
                                 library_error, run_option, run_options, stdout_console, trials_executor, typed)
from paperviz.sim.options import allowed


def experiment(
    trials: int = typer.Option(30, min=1, max=1000, help="Randomised trials per operation (each run in both "
                               "modes)."),
    seed: str = typer.Option("0", metavar="<int>", help=f"Seed of the draws. Must be {allowed('seed')}."),
    operation: str = typer.Option("one-handed", metavar="<one-handed|two-handed|both>", help="The operation "
                                  "(one-handed: the seed paper's swing-down), or both."),
    air: str = AIR_OPTION,
    sheet_solver: str = SHEET_SOLVER_OPTION,
    crease_rule: str = CREASE_RULE_OPTION,
    fingers: str = FINGERS_OPTION,
    refine_unresolved: bool = typer.Option(False, "--refine-unresolved", help="Run a trial whose fold the grid "
                                           "cannot resolve (crease verdict unresolved) again at half the spacing "
                                           "and twice the substeps, and count that run (docs/experiment.md)."),
    as_json: bool = JSON_OPTION,
    plot_path: Optional[str] = typer.Option(None, "--plot", metavar="PATH", help="Write a bar chart here (.png, "
                                            ".pdf, .svg, …: a format matplotlib writes) in a folder that exists."),
    workers: int = WORKERS_OPTION,
    cluster: Optional[str] = CLUSTER_OPTION,
) -> None:
    """Success rate with the vision trigger, with the predictive one and with fixed timing, beside the seed paper's."""
    from rich.progress import Progress

    from paperviz.studies.experiment import MODES, operations_of, run_experiment, summarise
    from paperviz.studies.figures import check_plot_path, plot_experiment

    seed_n = run_options({"seed": seed}).seed
    if operation not in ("one-handed", "two-handed", "both"):
        fail_with(USAGE_EXIT, f"--operation {typed(operation)}: must be 'one-handed', 'two-handed' or 'both'")
    ops = operations_of(operation)
    physics = physics_options(air, sheet_solver, crease_rule, fingers)
    if workers < 0:
        fail_with(USAGE_EXIT, f"--workers {workers}: must be an integer ≥ 0 (0: every core)")
    if plot_path is not None:
        checked("--plot", plot_path, check_plot_path)
    console = stdout_console()
    with trials_executor(cluster, workers, console, as_json) as pool:
        if as_json:
            outcomes = run_experiment(trials, seed_n, operations=ops, executor=pool, physics=physics,
                                      refine_unresolved=refine_unresolved)
        else:
            with Progress(console=console) as bar:
                task = bar.add_task("trials", total=len(MODES) * len(ops) * trials)
                outcomes = run_experiment(trials, seed_n, operations=ops, executor=pool, physics=physics,
                                          refine_unresolved=refine_unresolved,
                                          progress=lambda done, total: bar.update(task, completed=done))
    summary = {**summarise(outcomes), "physics": physics, "refine_unresolved": refine_unresolved}
    if plot_path:
        plot_experiment(summary, plot_path)
    if as_json:
        typer.echo(json.dumps(summary))
        return
    papers = sorted({p for op in summary["operations"].values() for m in op.values() for p in m["by_paper"]})
    table = Table(title=f"{trials} randomised trials per operation, each in every mode, seed {seed_n}")
    refined_col = ("run again finer",) if refine_unresolved else ()
    for col in ("operation", "mode", "success", "95 % CI", "failures", "off time", "dot hidden", *refined_col, *papers):
        table.add_column(col)
    for op, per_mode in summary["operations"].items():
        for mode in MODES:
            m = per_mode[mode]
            fails = ", ".join(f"{k} {v}" for k, v in sorted(m["failures"].items())) or "-"
            off = ", ".join(f"{k} {v}" for k, v in sorted(m["failures_off_time"].items())) or "-"
            hid = m["occluded"]
            hidden = f"{hid['successes']} of {hid['trials']}" if hid["trials"] else "-"
            again = m["refined"]
            refined = (f"{again['successes']} of {again['trials']} succeed",) if refine_unresolved else ()
            table.add_row(op, mode, f"{m['success_rate']:.1%}", f"{m['ci95'][0]:.0%}–{m['ci95'][1]:.0%}", fails, off,
                          hidden, *refined, *[f"{m['by_paper'][p]:.0%}" if p in m["by_paper"] else "-" for p in papers])
    s = summary["seed"]
    for mode in MODES:
        if mode not in s:
            continue
        sm = s[mode]
        table.add_row(f"seed paper ({s['operation']})", mode, f"{sm['success_rate']:.1%}",
                      f"{sm['ci95'][0]:.0%}–{sm['ci95'][1]:.0%}", f"{sm['successes']} of {s['trials']}", "", "",
                      *["" for _ in refined_col], *["" for _ in papers])
    console.print(table)
    console.print("off time: failures whose switch came early or late, whatever the sheet then did; dot hidden: "
                  "successes on the draws where a finger hid a dot (docs/experiment.md)")
    if plot_path:
        console.print(f"chart: {plot_path}", highlight=False)


def window(
    scenario: Optional[str] = run_option("scenario"),
    paper: Optional[str] = run_option("paper"),
    orientation: Optional[str] = run_option("orientation"),
    trigger: Optional[str] = run_option("trigger"),
    air: str = AIR_OPTION,
    sheet_solver: str = SHEET_SOLVER_OPTION,
    crease_rule: str = CREASE_RULE_OPTION,
    fingers: str = FINGERS_OPTION,
    from_s: Optional[str] = typer.Option(None, "--from", metavar="SECONDS", help="First offset from the vision "
                                           "trigger, s, ≤ 0 (default: -0.2 one-handed, -0.05 two-handed)."),
    to_s: Optional[str] = typer.Option(None, "--to", metavar="SECONDS", help="Last offset, s, ≥ 0 (default: "
                                         "0.4 one-handed, 0.05 two-handed)."),
    step_s: Optional[str] = typer.Option(None, "--step", metavar="SECONDS", help="Grid step, s, > 0 (default: "
                                           "0.02 one-handed, 0.005 two-handed); at most 401 offsets."),
    as_json: bool = JSON_OPTION,
    plot_path: Optional[str] = typer.Option(None, "--plot", metavar="PATH", help="Write the outcome against the "
                                            "offset here (.png, .pdf, .svg, …) in a folder that exists."),
    workers: int = WORKERS_OPTION,
    cluster: Optional[str] = CLUSTER_OPTION,
) -> None:
    """The switching window: the trial with each straight-edge switch forced early or late.

    The trial runs once with the vision trigger (or --trigger predictive or oracle); then,
    for each trigger (t; t1 then t2),
    open-loop with the switch forced at the vision moment + each offset of the grid. The
    window is the run of succeeding offsets around 0, its edges refined to 1 ms
    (docs/window.md)."""
    from rich.progress import Progress

    from paperviz.errors import InvalidParameter, PaperVizError
    from paperviz.studies.figures import check_plot_path, plot_window
    from paperviz.studies.window import describe_window, grid_for, outcome_colour, scan_window

    options = run_options({"scenario": scenario, "paper": paper, "orientation": orientation, "trigger": trigger})
    physics = physics_options(air, sheet_solver, crease_rule, fingers)
    given = {"from": from_s, "to": to_s, "step": step_s}
    seconds: dict[str, float | None] = {}
    for name, text in given.items():
        try:
            seconds[name] = None if text is None else float(text)
        except ValueError:
            fail_with(USAGE_EXIT, f"--{name} {typed(text)}: must be a number of seconds")
    try:
        grid = grid_for(options.scenario, seconds["from"], seconds["to"], seconds["step"])
    except InvalidParameter as err:
        value = given.get(err.name)
        fail_with(USAGE_EXIT, f"--{err.name} {typed(err.value if value is None else value)}: must be {err.allowed}")
    if workers < 0:
        fail_with(USAGE_EXIT, f"--workers {workers}: must be an integer ≥ 0 (0: every core)")
    if plot_path is not None:
        checked("--plot", plot_path, check_plot_path)
    console = stdout_console()
    config = dataclasses.replace(options.to_config(), **physics)
    try:
        with trials_executor(cluster, workers, console, as_json) as pool:
            if as_json:
                scan = scan_window(config, grid, executor=pool)
            else:
                with Progress(console=console) as bar:
                    task = bar.add_task("trials", total=None)
                    scan = scan_window(config, grid, executor=pool,
                                       progress=lambda done, total: bar.update(task, completed=done, total=total))
        if plot_path:
            plot_window(scan, plot_path)
    except PaperVizError as err:
        library_error(err)
    if as_json:
        typer.echo(json.dumps({**scan.to_dict(), "physics": physics}))
        return
    console.print(f"[bold]{scan.scenario}[/bold] on {scan.paper} ({scan.orientation} edge along α): the "
                  f"{scan.vision.get('trigger', 'vision')} trial {'succeeds' if scan.vision['success'] else 'fails: ' + str(scan.vision['failure'])} "
                  f"({' → '.join(scan.vision['shape_sequence'])}); {scan.trials} trials in {scan.wall_s:.1f} s",
                  highlight=False)
    for t in scan.switches.values():
        table = Table(title=f"{t.trigger}: end of {t.phase} ({t.edge} straight) forced at the vision moment "
                      f"{t.trigger_s:.3f} s + offset")
        for col, justify in (("offset", "right"), ("switch at", "right"), ("outcome", "left"),
                             ("shapes", "left"), ("", "left")):
            table.add_column(col, justify=justify)
        for o, r, shapes, at in zip(t.offsets_s, t.outcomes, t.shapes, t.switched_s):
            note = "vision" if o == 0 else "refined" if o in t.refined_s else ""
            table.add_row(f"{o * 1000:+.0f} ms", "-" if at is None else f"{at:.3f} s",
                          f"[{outcome_colour(r)}]{r}[/]", " → ".join(shapes), note)
        console.print(table)
        if t.skipped_offsets_s:
            console.print(f"  not run (before the phase starts): "
                          f"{', '.join(f'{o * 1000:+.0f} ms' for o in t.skipped_offsets_s)}", highlight=False)
        console.print(describe_window(t), highlight=False)
        if t.elsewhere_s:
            console.print(f"  also succeeds outside the window at "
                          f"{', '.join(f'{o * 1000:+.0f} ms' for o in t.elsewhere_s)}", highlight=False)
    if plot_path:
        console.print(f"chart: {plot_path}", highlight=False)


def fit(
    recording: str = typer.Argument(..., help="A recording: a paperviz log, a converted or raw ROS 2 bag."),
    params: str = typer.Option("bending,drag", "--params", metavar="NAME,…", help="The parameters to fit, a comma "
                               "list of bending, drag, grip_offset, servo_latency, swing_time, curl."),
    as_json: bool = JSON_OPTION,
    plot_path: Optional[str] = typer.Option(None, "--plot", metavar="PATH", help="Write both traces here (.png, "
                                            ".pdf, .svg, …) in a folder that exists (default: RECORDING-fit.png "
                                            "in the working directory)."),
    max_iterations: int = typer.Option(12, "--max-iterations", help="Evaluations of the objective least_squares "
                                       "may make (each trial of a Jacobian comes on top)."),
    scan: bool = typer.Option(True, "--scan/--no-scan", help="First scan each parameter coarsely (±1–3 of its "
                              "scales) and start from the best point (docs/fit.md)."),
    workers: int = WORKERS_OPTION,
    cluster: Optional[str] = CLUSTER_OPTION,
) -> None:
    """Fit the simulator to a recording: the parameters whose trial matches its traces and triggers.

    Each candidate trial has the recording's set-up and switches when the recording's hand
    did; its camera's bends and trigger are compared with the recording's
    (scipy.optimize.least_squares; docs/fit.md)."""
    from pathlib import Path

    from rich.progress import Progress

    from paperviz.errors import InvalidParameter, PaperVizError
    from paperviz.replay.fit_target import target_of
    from paperviz.studies.figures import check_plot_path, plot_fit
    from paperviz.studies.fit.parameters import PARAMETERS, parse_params
    from paperviz.studies.fit.solve import fit as run_fit

    try:
        names = parse_params(params)
    except InvalidParameter as err:
        which = f" ({err.value!r} is not one)" if err.value != params and err.value else ""
        fail_with(USAGE_EXIT, f"--params {typed(params)}: must be {err.allowed}{which}")
    if max_iterations < 1:
        fail_with(USAGE_EXIT, f"--max-iterations {max_iterations}: must be an integer ≥ 1")
    if workers < 0:
        fail_with(USAGE_EXIT, f"--workers {workers}: must be an integer ≥ 0 (0: every core)")
    plot_to = plot_path if plot_path is not None else f"{Path(recording).stem}-fit.png"
    checked("--plot", plot_to, check_plot_path)
    console = stdout_console()
    try:
        with trials_executor(cluster, workers, console, as_json) as pool:
            if as_json:
                result = run_fit(target_of(recording), names, executor=pool, max_iterations=max_iterations, scan=scan)
            else:
                with Progress(console=console) as bar:
                    task = bar.add_task("trials", total=None)
                    result = run_fit(target_of(recording), names, executor=pool, max_iterations=max_iterations,
                                     scan=scan,
                                     progress=lambda done, total: bar.update(task, completed=done, total=total))
        plot_fit(result, plot_to)
    except PaperVizError as err:
        library_error(err)
    plot_abs = str(Path(plot_to).absolute())
    if as_json:
        typer.echo(json.dumps({**result.to_dict(), "plot": plot_abs}))
        return
    what = "the camera's bends" if result.quantity == "seen" else "the simulator's bends"
    console.print(f"[bold]{result.label}[/bold] ({result.source}): {what} of the "
                  f"{', '.join(result.target.edges)} edge(s), {result.target.samples} frames to "
                  f"{result.target.until_s:.3f} s, switches replayed at "
                  + (", ".join(f"{s.name} {s.switch_s:.3f} s" for s in result.switches) or "none"), highlight=False)
    table = Table(title="fitted parameters (start: the simulator's defaults)")
    for col, justify in (("parameter", "left"), ("field", "left"), ("start", "right"), ("fitted", "right"),
                         ("± 1 s.e.", "right"), ("unit", "left")):
        table.add_column(col, justify=justify)
    for n in result.params:
        p = PARAMETERS[n]
        sigma = result.uncertainty[n]
        table.add_row(n, p.field, f"{result.start[n]:.4g}", f"{result.values[n]:.4g}",
                      "-" if sigma is None else f"{sigma:.2g}", p.unit or "×")
    console.print(table)
    if scan:
        console.print("least_squares began at the coarse scan's best: "
                      + ", ".join(f"{n} {v:.4g}" for n, v in result.scanned.items()), highlight=False)
    for label, r in (("before", result.before), ("after", result.after)):
        trig = ", ".join(f"{k} {'none within reach' if v is None else f'{v:+.1f} ms'}" for k, v in r.trigger_ms.items())
        console.print(f"residual {label}: RMS bend {r.rms_rad:.4f} rad"
                      + (f", trigger {trig}" if trig else "") + f", frames not measured {r.missing}", highlight=False)
    state = "converged" if result.converged else "not converged"
    console.print(f"{state}: {result.message} ({result.evaluations} trials, {result.iterations} evaluations of "
                  f"the objective, {result.wall_s:.1f} s)", highlight=False)
    console.print(f"plot: {plot_abs}", highlight=False)


def converge(
    cases: Optional[list[str]] = typer.Option(None, "--cases", metavar="NAME|PATTERN,…", help="The cases to run: "
                                              "names or shell-style patterns ('one-handed/A4/*'), comma-separated or "
                                              "the option repeated (default: every case; docs/converge.md)."),
    air: str = AIR_OPTION,
    sheet_solver: str = SHEET_SOLVER_OPTION,
    crease_rule: str = CREASE_RULE_OPTION,
    fingers: str = FINGERS_OPTION,
    as_json: bool = JSON_OPTION,
    workers: int = WORKERS_OPTION,
    cluster: Optional[str] = CLUSTER_OPTION,
) -> None:
    """Convergence: does each case's outcome hold at half the spacing and at 48 substeps?

    Every case runs at the default grid and substeps, at half the spacing with twice the
    substeps, and at the default grid with 48 substeps. A case agrees when every resolution gives the same end of the shape sequence, final
    shape and crease verdict (docs/converge.md). Cases that disagree are a measurement:
    they are listed, and the command still exits 0."""
    from rich.console import Console
    from rich.progress import Progress

    from paperviz.errors import InvalidParameter, PaperVizError
    from paperviz.studies.converge import RESOLUTIONS, run_converge, select_cases, summarise

    patterns = [p.strip() for given in (cases or []) for p in given.split(",") if p.strip()]
    try:
        chosen = select_cases(patterns)
    except InvalidParameter as err:
        fail_with(USAGE_EXIT, f"--cases {typed(err.value)}: matches no case; must be {err.allowed}")
    if workers < 0:
        fail_with(USAGE_EXIT, f"--workers {workers}: must be an integer ≥ 0 (0: every core)")
    physics = physics_options(air, sheet_solver, crease_rule, fingers)
    chosen = [dataclasses.replace(c, config=dataclasses.replace(c.config, **physics)) for c in chosen]
    console = stdout_console()
    try:
        with trials_executor(cluster, workers, console, as_json) as pool:
            with Progress(console=Console(stderr=True)) as bar:
                task = bar.add_task("trials", total=len(chosen) * len(RESOLUTIONS))
                results = run_converge(chosen, executor=pool,
                                       progress=lambda done, total: bar.update(task, completed=done))
    except PaperVizError as err:
        library_error(err)
    summary = {**summarise(results), "physics": physics}
    if as_json:
        typer.echo(json.dumps(summary))
        return
    table = Table(title="each case at the default grid, at half the spacing with twice the substeps (fine), and at "
                  "48 substeps (reference)")
    for col in ("case", "resolution", "grid, substeps", "shapes", "final", "crease", "outcome", "triggers", "shift",
                "strain", "agree"):
        table.add_column(col)
    for name, case in summary["cases"].items():
        for res in RESOLUTIONS:
            r = case[res]
            shapes = r["error"] if "error" in r else " → ".join(r["shape_sequence"])
            triggers = ", ".join(f"{k} {v:.3f} s" for k, v in r["trigger_times"].items()) or "-"
            shift = case["trigger_shift_ms"].get(res, {})
            shifted = ", ".join("missing" if v is None else f"{v:.1f} ms" for v in shift.values()) or "-"
            verdict = ("[green]yes[/]" if case["agree"] else "[red]no[/]") if res == RESOLUTIONS[0] else ""
            strain = r.get("max_strain")
            stretched = "-" if strain is None else f"{strain * 100:.2f} %"
            if strain is not None and strain > summary["converged_strain"]:
                stretched = f"[red]{stretched}[/]"
            table.add_row(name if res == RESOLUTIONS[0] else "", res,
                          f"{r['grid'][0]}×{r['grid'][1]}, {r['substeps']}", shapes, str(r["final_shape"]),
                          str(r["crease_verdict"]), "success" if r["success"] else str(r["failure"]), triggers,
                          shifted, stretched, verdict)
    console.print(table)
    worst = summary["trigger_shift_ms_max"]
    shift_text = ("no trigger fired at two resolutions" if worst is None
                  else f"triggers within {worst:.1f} ms of the default's")
    if summary["agree"]:
        console.print(f"[green]every case agrees[/] at every resolution ({len(results)} cases); {shift_text}",
                      highlight=False)
    else:
        bad = sorted({d["case"] for d in summary["disagree"]})
        console.print(f"[red]{len(bad)} of {len(results)} cases disagree[/] between resolutions (a measurement: "
                      f"exit 0); {shift_text}", highlight=False)
        for d in summary["disagree"]:
            console.print(f"  {d['case']}: {d['how']}", highlight=False)
    loose = summary["unconverged"]
    if loose:
        console.print(f"[red]{len(loose)} of {len(results) * len(RESOLUTIONS)} trials stretched more than "
                      f"{summary['converged_strain'] * 100:g} %[/]: their sheet has not converged, so an agreement "
                      f"among them proves less (docs/converge.md)", highlight=False)
