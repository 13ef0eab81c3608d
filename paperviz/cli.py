"""The `paperviz` command line: the library returns values, this module prints them.

Every mistake ends with one `error:` line on stderr, before any work, and the same kind of
mistake exits with the same code in every subcommand (docs/cli.md):

    0  done
    1  an input that cannot be read, an output that cannot be written, or work that failed
    2  a bad option or argument value, whatever the files hold (click's usage errors too)
    3  `inspect`: a damaged file, partly recovered
"""

from __future__ import annotations

import contextlib
import json
import shlex
from typing import IO, Any, Callable, NoReturn, Optional, TypeVar

import typer
from pydantic import ValidationError
from rich.console import Console
from rich.table import Table
from typer.core import TyperGroup

from paperviz.run_options import OCCLUSION_RANGE, RunOptions, allowed, choices, field_errors

FAILED_EXIT = 1  # an input that cannot be read, an output that cannot be written, work that failed
USAGE_EXIT = 2  # a bad option or argument value
RECOVERED_EXIT = 3  # `inspect`: a damaged file of which a part could be read
PIPE_WIDTH = 10_000  # columns of a console that is not a terminal: lines as long as they need
T = TypeVar("T")

# Recent typer carries its own copy of click (typer._click): UsageError is BadParameter's base either way.
_UsageError = typer.BadParameter.__mro__[1]


class _Commands(TyperGroup):
    """typer's own usage errors (a value that is not a number, an unknown option, a missing
    argument) end like paperviz's: one `error:` line and exit 2, not a usage box."""

    def make_context(self, info_name, args, parent=None, **extra):  # type: ignore[no-untyped-def]
        with _usage_errors():
            return super().make_context(info_name, args, parent, **extra)

    def invoke(self, ctx):  # type: ignore[no-untyped-def]
        with _usage_errors():
            return super().invoke(ctx)


@contextlib.contextmanager
def _usage_errors():  # type: ignore[no-untyped-def]
    try:
        yield
    except _UsageError as err:
        if type(err).__name__ == "NoArgsIsHelpError":  # `paperviz` alone: the help, as typer shows it
            raise
        message = err.format_message()
        _exit(USAGE_EXIT, message[:1].lower() + message[1:])


# Plain help: typer's rich panels give every flag (--json, --help) a "<bool>" value it does not take.
app = typer.Typer(help="paperviz: dynamic paper bending without creases, simulated and seen.", no_args_is_help=True,
                  cls=_Commands, rich_markup_mode=None)


def stdout_console(file: IO[str] | None = None) -> Console:
    """Rich output to stdout (or file): at the terminal's width on a terminal; into a pipe or
    a file, lines as long as they need, so no table is cut to 80 columns and no line wrapped."""
    console = Console(file=file)
    if console.is_terminal:
        return console
    return Console(file=file, width=PIPE_WIDTH, soft_wrap=True)


def _exit(code: int, message: str) -> NoReturn:
    typer.echo("error: " + " ".join(message.split()), err=True)
    raise typer.Exit(code)


CLUSTER_HELP = ("Run the trials as Ray tasks on a cluster: ray://HOST:PORT (a head's client port), auto (the "
                "cluster this machine is in) or local[:N] (a Ray instance here); default: local processes. Also "
                "PAPERVIZ_CLUSTER. Needs paperviz[cluster] (docs/cluster.md).")


@contextlib.contextmanager
def _executor(cluster: Optional[str], workers: int, console: Console, quiet: bool):
    """The executor of a sweep's trials (paperviz.cluster.open_executor); a bad --cluster or
    PAPERVIZ_CLUSTER exits 2, a missing Ray or an unreachable cluster 1."""
    from paperviz.cluster import ClusterAddressError, ClusterError, RayExecutor, open_executor, resolve_cluster

    try:
        address = resolve_cluster(cluster)
    except ClusterAddressError as err:
        where = "--cluster" if cluster is not None else "PAPERVIZ_CLUSTER"
        _exit(USAGE_EXIT, f"{where}: {err}")
    try:
        stack = contextlib.ExitStack()
        pool = stack.enter_context(open_executor(address, workers or None))
    except ClusterError as err:
        _exit(FAILED_EXIT, str(err))
    with stack:
        if isinstance(pool, RayExecutor) and not quiet:
            console.print(f"trials as Ray tasks on {address} ({pool.cpus()} CPUs)", highlight=False)
        yield pool


def _fail(err: Exception) -> NoReturn:
    """A library error: a bad value (InvalidParameter) exits 2, anything else 1."""
    from paperviz.errors import InvalidParameter

    _exit(USAGE_EXIT if isinstance(err, InvalidParameter) else FAILED_EXIT, str(err))


def _flag(field: str) -> str:
    return "--" + field.replace("_", "-")


def _typed(value: object) -> str:
    return shlex.join(value) if isinstance(value, (tuple, list)) else shlex.quote(str(value))


def _run_options(values: dict[str, Any]) -> RunOptions:
    """The options as typed (None: not given, the model's default), checked by RunOptions:
    a bad value ends the command with one line per option, in the API's words, exit 2."""
    given = {k: v for k, v in values.items() if v is not None}
    try:
        return RunOptions.from_text(given)
    except ValidationError as exc:
        for e in field_errors(exc):
            typer.echo(f"error: {_flag(e['field'])} {_typed(given.get(e['field'], ''))}: {e['message']}", err=True)
        raise typer.Exit(USAGE_EXIT) from None


def _checked(flag: str, value: str, check: Callable[[str], T]) -> T:
    """An output path checked before the work: a bad name exits 2, a folder that is missing
    or a path that cannot be written 1; the line names the option."""
    from paperviz.errors import InvalidParameter, PaperVizError

    try:
        return check(value)
    except InvalidParameter as err:
        _exit(USAGE_EXIT, f"{flag} {_typed(value)}: must be {err.allowed}")
    except PaperVizError as err:
        _exit(FAILED_EXIT, f"{flag} {err}")


def _run_option(field: str) -> Any:
    """A `paperviz run` option for a RunOptions field: the field's name in kebab case, its
    description and range as the help, its default; the value stays text for RunOptions."""
    info = RunOptions.model_fields[field]
    if field == "occlusion":
        metavar, extra = "START_S DURATION_S", f" Must be {OCCLUSION_RANGE}."
    elif choices(field):
        metavar, extra = "<" + "|".join(choices(field)) + ">", ""
    else:
        metavar, extra = f"<{getattr(info.annotation, '__name__', 'value')}>", f" Must be {allowed(field)}."
    default = None if info.default is None else str(info.default)
    return typer.Option(default, _flag(field), metavar=metavar, show_default=default is not None,
                        help=f"{info.description}{extra}")


@app.callback()
def _group() -> None:
    """Subcommands: serve, validate, demo, run, inspect, convert, experiment, window, fit (docs/cli.md)."""


@app.command()
def validate(as_json: bool = typer.Option(False, "--json", help="Print one JSON object.")) -> None:
    """Compare the sheet model with beam theory: a clamped strip drooping under its own weight."""
    from paperviz.paper.validation import run_validation

    console = stdout_console()
    cases = run_validation()
    if as_json:
        typer.echo(json.dumps({"cases": [c.to_dict() for c in cases]}))
        return
    table = Table(title="Cantilever droop: simulation vs reference")
    for col in ("case", "grid", "simulated (mm)", "reference (mm)", "reference", "error"):
        table.add_column(col)
    for c in cases:
        table.add_row(c.name, c.grid, f"{c.simulated * 1e3:.3f}", f"{c.reference * 1e3:.3f}",
                      c.reference_model, f"{c.relative_error:.1%}")
    console.print(table)


@app.command()
def demo(
    scenario: str = typer.Option("staged", help="A scripted scenario: " + "two-handed: straight, precurve-up, "
                                 "precurve-down, direct, staged; one-handed: swing-fast, swing-slow."),
    seed: str = typer.Option("0", metavar="<int>", help="Seed of the sheet's random imperfections. "
                             f"Must be {allowed('seed')}."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Run one scripted control-point scenario headless and say what the sheet did."""
    from paperviz.control.scripted import ONE_HAND_SCRIPTS, TWO_HAND_SCRIPTS, run_one_hand, run_two_hand
    from paperviz.errors import PaperVizError

    seed_n = _run_options({"seed": seed}).seed
    if scenario not in TWO_HAND_SCRIPTS and scenario not in ONE_HAND_SCRIPTS:
        names = ", ".join(f"'{name}'" for name in [*TWO_HAND_SCRIPTS, *ONE_HAND_SCRIPTS])
        _exit(USAGE_EXIT, f"--scenario {_typed(scenario)}: must be one of {names}")
    console = stdout_console()
    table = TWO_HAND_SCRIPTS if scenario in TWO_HAND_SCRIPTS else ONE_HAND_SCRIPTS
    runner = run_two_hand if scenario in TWO_HAND_SCRIPTS else run_one_hand
    try:
        with console.status(f"simulating {scenario}…", spinner="dots") if not as_json else contextlib.nullcontext():
            result = runner(scenario, seed_n)
    except PaperVizError as err:
        _fail(err)
    if as_json:
        typer.echo(json.dumps(result.to_dict()))
        return
    script = table[scenario]
    console.print(f"[bold]{scenario}[/bold]: {script.description}")
    changes = result.run.shape_changes(result.settle_s)
    console.print("shape sequence: " + " → ".join(s for s, _ in changes))
    for s, t in changes:
        console.print(f"  {t:6.3f} s  shape {s}")
    if result.creased:
        first = result.run.creases[0]
        console.print(f"[red]crease formed[/red] at {first.time_s:.3f} s on a grid line parallel to {first.line} "
                      f"at x={first.x_m * 1e3:+.1f} mm, y={first.y_m * 1e3:+.1f} mm "
                      f"({len(result.run.creases)} creased grid edges)")
    else:
        console.print("[green]no crease[/green]")


@app.command()
def run(
    scenario: Optional[str] = _run_option("scenario"),
    trigger: Optional[str] = _run_option("trigger"),
    paper: Optional[str] = _run_option("paper"),
    seed: Optional[str] = _run_option("seed"),
    fps: Optional[str] = _run_option("fps"),
    noise_sigma: Optional[str] = _run_option("noise_sigma"),
    stiffness_factor: Optional[str] = _run_option("stiffness_factor"),
    orientation: Optional[str] = _run_option("orientation"),
    grip_offset_m: Optional[str] = _run_option("grip_offset_m"),
    occlusion: Optional[tuple[str, str]] = _run_option("occlusion"),
    occluded_marker: Optional[str] = _run_option("occluded_marker"),
    servo_latency_s: Optional[str] = _run_option("servo_latency_s"),
    swing_time_factor: Optional[str] = _run_option("swing_time_factor"),
    curl_per_m: Optional[str] = _run_option("curl_per_m"),
    curl_axis: Optional[str] = _run_option("curl_axis"),
    exposure_s: Optional[str] = _run_option("exposure_s"),
    drag_factor: Optional[str] = _run_option("drag_factor"),
    as_json: bool = typer.Option(False, "--json", help="Print the result as one JSON object (with \"log\": the "
                                 "log's absolute path, when recorded)."),
    record: Optional[str] = typer.Option(None, "--record", metavar="PATH", help="Write the trial's log (MCAP) "
                                         "to this path (a .mcap file in a folder that exists)."),
) -> None:
    """Run one trial: the sheet, the hand, the camera and the controller, closed loop.

    The options are RunOptions' fields (paperviz/run_options.py), the HTTP API's names in
    kebab case, checked with the same ranges and messages."""
    typed = dict(locals())  # the options by their field names, before anything else is bound
    from paperviz.errors import PaperVizError
    from paperviz.log.writer import check_path
    from paperviz.trial import run_trial

    options = _run_options({name: typed[name] for name in RunOptions.model_fields})
    log = _checked("--record", record, check_path).absolute() if record is not None else None
    console = stdout_console()
    config = options.to_config()
    try:
        with console.status(f"running a {config.scenario} trial ({config.trigger})…", spinner="dots") \
                if not as_json else contextlib.nullcontext():
            result = run_trial(config, log)
    except PaperVizError as err:
        _fail(err)
    if as_json:
        typer.echo(json.dumps({**result.to_dict(), **({"log": str(log)} if log else {})}))
        return
    verdict = "[green]success[/green]" if result.success else f"[red]failure: {result.failure}[/red]"
    console.print(f"[bold]{config.scenario}[/bold] on {config.paper}, trigger {config.trigger}, "
                  f"seed {config.seed}: {verdict}")
    console.print("shape sequence: " + " → ".join(result.shape_sequence))
    for s in result.switches:
        console.print(f"  {s.time_s:6.3f} s  end of {s.phase:<11} ({s.reason})")
    console.print(f"crease: {'yes' if result.crease else 'no'}   slip: {'yes' if result.slip else 'no'}   "
                  f"{result.sim_s:.2f} s simulated in {result.wall_s:.2f} s ({result.rtf:.2f}× real time)")
    if config.trigger == "predictive":
        console.print(f"predicted: a hidden dot's position came from the sheet model in {result.predicted_frames} "
                      f"of {result.frames} camera frames")
    if log:
        console.print(f"log: {log}", highlight=False)


@app.command()
def inspect(
    file: str = typer.Argument(..., help="A paperviz log or any MCAP file (a ROS 2 bag too)."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as one JSON object."),
    decode: bool = typer.Option(True, help="ROS 2 bags: decode every message first, to find topics that cannot be."),
) -> None:
    """Summarise a log without reading its messages: topics, counts, duration, metadata.

    A ROS 2 bag (profile ros2) is also decoded message by message (unless --no-decode): a
    topic that cannot be decoded ends it with one error line naming the topic and why.

    Exit codes: 0 a sound file; 1 unreadable (one `error:` line); 3 damaged or unfinished
    but partly recovered (the summary of what was read, and what was lost)."""
    from rich.text import Text

    from paperviz.errors import PaperVizError
    from paperviz.log.reader import LogReader

    try:
        summary = LogReader(file).summary()
        if decode and summary.profile == "ros2" and not summary.recovered:
            from paperviz.log.ros2 import check_bag

            check_bag(file)
    except PaperVizError as err:
        _fail(err)
    if as_json:
        typer.echo(json.dumps(summary.to_dict()))
        if summary.recovered:
            raise typer.Exit(RECOVERED_EXIT)
        return
    console = stdout_console()
    kind = f"profile {summary.profile}" if summary.profile else "paperviz log" if "source" in summary.metadata \
        else "plain MCAP"
    table = Table(title=f"{summary.path} ({kind}, {'indexed' if summary.indexed else 'no index'})")
    for col, justify in (("topic", "left"), ("schema", "left"), ("messages", "right")):
        table.add_column(col, justify=justify)
    for t in summary.topics:
        table.add_row(t.name, t.schema or "-", str(t.messages))
    console.print(table)
    console.print(f"{summary.messages} messages over {summary.duration_s:.3f} s "
                  f"({summary.start_ns / 1e9:.3f} s to {summary.end_ns / 1e9:.3f} s)")
    if summary.metadata:
        console.print("metadata:")
        for key, value in summary.metadata.items():
            try:  # nested values (the trial's config) are JSON: shown compactly
                parsed = json.loads(value)
                if isinstance(parsed, (dict, list)):
                    value = json.dumps(parsed, separators=(",", ":"))
            except ValueError:
                pass
            lines = value.splitlines() or [""]
            more = f" … ({len(lines)} lines; --json has them all)" if len(lines) > 1 else ""
            console.print(Text(f"  {key}: {lines[0]}{more}"), soft_wrap=True)
    if summary.recovered or not summary.indexed:
        text = f"damaged or unfinished: {summary.note}" if summary.recovered else summary.note
        console.print(Text(text, style="yellow"), soft_wrap=True)
    if summary.recovered:
        raise typer.Exit(RECOVERED_EXIT)


@app.command()
def experiment(
    trials: int = typer.Option(30, min=1, max=1000, help="Randomised trials per operation (each run in both "
                               "modes)."),
    seed: str = typer.Option("0", metavar="<int>", help=f"Seed of the draws. Must be {allowed('seed')}."),
    operation: str = typer.Option("one-handed", metavar="<one-handed|two-handed|both>", help="The operation "
                                  "(one-handed: the seed paper's swing-down), or both."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    plot_path: Optional[str] = typer.Option(None, "--plot", metavar="PATH", help="Write a bar chart here (.png, "
                                            ".pdf, .svg, …: a format matplotlib writes) in a folder that exists."),
    workers: int = typer.Option(0, help="Processes (0: every core)."),
    cluster: Optional[str] = typer.Option(None, "--cluster", metavar="ray://HOST:PORT|auto", help=CLUSTER_HELP),
) -> None:
    """Success rate with the vision trigger, with the predictive one and with fixed timing, beside the seed paper's."""
    from rich.progress import Progress

    from paperviz.experiment import MODES, check_plot_path, operations_of, plot, run_experiment, summarise

    seed_n = _run_options({"seed": seed}).seed
    if operation not in ("one-handed", "two-handed", "both"):
        _exit(USAGE_EXIT, f"--operation {_typed(operation)}: must be 'one-handed', 'two-handed' or 'both'")
    ops = operations_of(operation)
    if workers < 0:
        _exit(USAGE_EXIT, f"--workers {workers}: must be an integer ≥ 0 (0: every core)")
    if plot_path is not None:
        _checked("--plot", plot_path, check_plot_path)
    console = stdout_console()
    with _executor(cluster, workers, console, as_json) as pool:
        if as_json:
            outcomes = run_experiment(trials, seed_n, operations=ops, executor=pool)
        else:
            with Progress(console=console) as bar:
                task = bar.add_task("trials", total=len(MODES) * len(ops) * trials)
                outcomes = run_experiment(trials, seed_n, operations=ops, executor=pool,
                                          progress=lambda done, total: bar.update(task, completed=done))
    summary = summarise(outcomes)
    if plot_path:
        plot(summary, plot_path)
    if as_json:
        typer.echo(json.dumps(summary))
        return
    papers = sorted({p for op in summary["operations"].values() for m in op.values() for p in m["by_paper"]})
    table = Table(title=f"{trials} randomised trials per operation, each in every mode, seed {seed_n}")
    for col in ("operation", "mode", "success", "95 % CI", "failures", "off time", "dot hidden", *papers):
        table.add_column(col)
    for op, per_mode in summary["operations"].items():
        for mode in MODES:
            m = per_mode[mode]
            fails = ", ".join(f"{k} {v}" for k, v in sorted(m["failures"].items())) or "-"
            off = ", ".join(f"{k} {v}" for k, v in sorted(m["failures_off_time"].items())) or "-"
            hid = m["occluded"]
            hidden = f"{hid['successes']} of {hid['trials']}" if hid["trials"] else "-"
            table.add_row(op, mode, f"{m['success_rate']:.1%}", f"{m['ci95'][0]:.0%}–{m['ci95'][1]:.0%}", fails, off,
                          hidden, *[f"{m['by_paper'][p]:.0%}" if p in m["by_paper"] else "-" for p in papers])
    s = summary["seed"]
    for mode in MODES:
        if mode not in s:
            continue
        sm = s[mode]
        table.add_row(f"seed paper ({s['operation']})", mode, f"{sm['success_rate']:.1%}",
                      f"{sm['ci95'][0]:.0%}–{sm['ci95'][1]:.0%}", f"{sm['successes']} of {s['trials']}", "", "",
                      *["" for _ in papers])
    console.print(table)
    console.print("off time: failures whose switch came early or late, whatever the sheet then did; dot hidden: "
                  "successes on the draws where a finger hid a dot (docs/experiment.md)")
    if plot_path:
        console.print(f"chart: {plot_path}", highlight=False)


@app.command()
def convert(
    bag: str = typer.Argument(..., help="A rosbag2 MCAP file (profile ros2, CDR messages)."),
    out: str = typer.Argument(..., help="The paperviz log to write (.mcap)."),
    joints_topic: Optional[str] = typer.Option(None, "--joints-topic", help="Bag topic of sensor_msgs/msg/JointState "
                                               "(default: the one topic of that type)."),
    image_topic: Optional[str] = typer.Option(None, "--image-topic", help="Bag topic of "
                                              "sensor_msgs/msg/CompressedImage or Image (default: the one topic of "
                                              "those types)."),
    scenario: Optional[str] = typer.Option(None, metavar="<" + "|".join(choices("scenario")) + ">",
                                           help="Calibrate the camera as that trial would and add curvature from "
                                           "the frames (default: no curvature)."),
    paper: str = typer.Option("A4", metavar="<" + "|".join(choices("paper")) + ">",
                              help="Paper preset for the calibration."),
    skip_undecodable: bool = typer.Option(False, "--skip-undecodable", help="Import even when other topics of "
                                          "the bag cannot be decoded."),
) -> None:
    """Import a ROS 2 bag: joint states and camera frames (and curvature seen in them) as a paperviz log."""
    from rich.progress import Progress

    from paperviz.errors import PaperVizError  # LogError, BagImportError, InvalidParameter, …
    from paperviz.log.ros2 import ImportOptions, VisionSetup, import_bag
    from paperviz.log.writer import check_path

    setup = _run_options({"scenario": scenario, "paper": paper})  # the same names and checks as `run`
    console = stdout_console()
    try:
        check_path(out)
        options = ImportOptions(joints_topic=joints_topic, image_topic=image_topic,
                                vision=VisionSetup(setup.scenario, setup.paper) if scenario else None,
                                skip_undecodable=skip_undecodable)
        if console.is_terminal:
            with Progress(console=console, transient=True) as bar:
                task = bar.add_task("converting", total=None)
                report = import_bag(bag, out, options,
                                    progress=lambda done, total: bar.update(task, completed=done, total=total))
        else:
            report = import_bag(bag, out, options)
    except PaperVizError as err:
        _fail(err)
    counts = ", ".join(f"{topic} {n}" for topic, n in report.counts.items() if n or topic != "/vision/curvature")
    curvature = "curvature added" if report.curvature == "added" else (
        "no curvature: give --scenario and --paper to calibrate" if report.curvature == "no-calibration" else
        "no frames, no curvature")
    typer.echo(f"{report.out}: {counts} from {report.bag.name} ({report.duration_ns / 1e9:.2f} s, "
               f"{len(report.skipped)} bag topics not imported; {curvature})")


@app.command()
def window(
    scenario: Optional[str] = _run_option("scenario"),
    paper: Optional[str] = _run_option("paper"),
    orientation: Optional[str] = _run_option("orientation"),
    trigger: Optional[str] = _run_option("trigger"),
    from_s: Optional[str] = typer.Option(None, "--from", metavar="SECONDS", help="First offset from the vision "
                                           "trigger, s, ≤ 0 (default: -0.2 one-handed, -0.05 two-handed)."),
    to_s: Optional[str] = typer.Option(None, "--to", metavar="SECONDS", help="Last offset, s, ≥ 0 (default: "
                                         "0.4 one-handed, 0.05 two-handed)."),
    step_s: Optional[str] = typer.Option(None, "--step", metavar="SECONDS", help="Grid step, s, > 0 (default: "
                                           "0.02 one-handed, 0.005 two-handed); at most 401 offsets."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    plot_path: Optional[str] = typer.Option(None, "--plot", metavar="PATH", help="Write the outcome against the "
                                            "offset here (.png, .pdf, .svg, …) in a folder that exists."),
    workers: int = typer.Option(0, help="Processes (0: every core)."),
    cluster: Optional[str] = typer.Option(None, "--cluster", metavar="ray://HOST:PORT|auto", help=CLUSTER_HELP),
) -> None:
    """The switching window: the trial with each straight-edge switch forced early or late.

    The trial runs once with the vision trigger (or --trigger predictive or oracle); then,
    for each trigger (t; t1 then t2),
    open-loop with the switch forced at the vision moment + each offset of the grid. The
    window is the run of succeeding offsets around 0, its edges refined to 1 ms
    (docs/window.md)."""
    from rich.progress import Progress

    from paperviz.errors import InvalidParameter, PaperVizError
    from paperviz.experiment import check_plot_path
    from paperviz.window import describe_window, grid_for, outcome_colour, plot_window, scan_window

    options = _run_options({"scenario": scenario, "paper": paper, "orientation": orientation, "trigger": trigger})
    given = {"from": from_s, "to": to_s, "step": step_s}
    seconds: dict[str, float | None] = {}
    for name, text in given.items():
        try:
            seconds[name] = None if text is None else float(text)
        except ValueError:
            _exit(USAGE_EXIT, f"--{name} {_typed(text)}: must be a number of seconds")
    try:
        grid = grid_for(options.scenario, seconds["from"], seconds["to"], seconds["step"])
    except InvalidParameter as err:
        value = given.get(err.name)
        _exit(USAGE_EXIT, f"--{err.name} {_typed(err.value if value is None else value)}: must be {err.allowed}")
    if workers < 0:
        _exit(USAGE_EXIT, f"--workers {workers}: must be an integer ≥ 0 (0: every core)")
    if plot_path is not None:
        _checked("--plot", plot_path, check_plot_path)
    console = stdout_console()
    config = options.to_config()
    try:
        with _executor(cluster, workers, console, as_json) as pool:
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
        _fail(err)
    if as_json:
        typer.echo(json.dumps(scan.to_dict()))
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


@app.command()
def fit(
    recording: str = typer.Argument(..., help="A recording: a paperviz log, a converted or raw ROS 2 bag."),
    params: str = typer.Option("bending,drag", "--params", metavar="NAME,…", help="The parameters to fit, a comma "
                               "list of bending, drag, grip_offset, servo_latency, swing_time, curl."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    plot_path: Optional[str] = typer.Option(None, "--plot", metavar="PATH", help="Write both traces here (.png, "
                                            ".pdf, .svg, …) in a folder that exists (default: RECORDING-fit.png "
                                            "in the working directory)."),
    max_iterations: int = typer.Option(12, "--max-iterations", help="Evaluations of the objective least_squares "
                                       "may make (each trial of a Jacobian comes on top)."),
    scan: bool = typer.Option(True, "--scan/--no-scan", help="First scan each parameter coarsely (±1–3 of its "
                              "scales) and start from the best point (docs/fit.md)."),
    workers: int = typer.Option(0, help="Processes (0: every core)."),
    cluster: Optional[str] = typer.Option(None, "--cluster", metavar="ray://HOST:PORT|auto", help=CLUSTER_HELP),
) -> None:
    """Fit the simulator to a recording: the parameters whose trial matches its traces and triggers.

    Each candidate trial has the recording's set-up and switches when the recording's hand
    did; its camera's bends and trigger are compared with the recording's
    (scipy.optimize.least_squares; docs/fit.md)."""
    from pathlib import Path

    from rich.progress import Progress

    from paperviz.errors import InvalidParameter, PaperVizError
    from paperviz.experiment import check_plot_path
    from paperviz.fit import PARAMETERS, fit as run_fit, parse_params, plot_fit

    try:
        names = parse_params(params)
    except InvalidParameter as err:
        which = f" ({err.value!r} is not one)" if err.value != params and err.value else ""
        _exit(USAGE_EXIT, f"--params {_typed(params)}: must be {err.allowed}{which}")
    if max_iterations < 1:
        _exit(USAGE_EXIT, f"--max-iterations {max_iterations}: must be an integer ≥ 1")
    if workers < 0:
        _exit(USAGE_EXIT, f"--workers {workers}: must be an integer ≥ 0 (0: every core)")
    plot_to = plot_path if plot_path is not None else f"{Path(recording).stem}-fit.png"
    _checked("--plot", plot_to, check_plot_path)
    console = stdout_console()
    try:
        with _executor(cluster, workers, console, as_json) as pool:
            if as_json:
                result = run_fit(recording, names, executor=pool, max_iterations=max_iterations, scan=scan)
            else:
                with Progress(console=console) as bar:
                    task = bar.add_task("trials", total=None)
                    result = run_fit(recording, names, executor=pool, max_iterations=max_iterations, scan=scan,
                                     progress=lambda done, total: bar.update(task, completed=done, total=total))
        plot_fit(result, plot_to)
    except PaperVizError as err:
        _fail(err)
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


def _plugged_in() -> None:
    """Commands other packages plug in (entry points in the group "paperviz.commands"): the web
    layer's `serve`. The library itself knows none of them."""
    from importlib.metadata import entry_points

    for ep in entry_points(group="paperviz.commands"):
        try:
            app.command(ep.name)(ep.load())
        except (ImportError, AttributeError) as err:  # a broken install: say so, keep the rest working
            console_err = Console(stderr=True)
            console_err.print(f"warning: the command {ep.name!r} could not be loaded: {err}")


_plugged_in()


def main() -> None:
    app()


if __name__ == "__main__":
    main()
