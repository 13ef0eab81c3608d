"""The `paperviz` command line: the library returns values, this module prints them."""

from __future__ import annotations

import json

import typer
from rich.console import Console
from rich.table import Table

app = typer.Typer(help="paperviz: dynamic paper bending without creases, simulated and seen.", no_args_is_help=True)
console = Console()


@app.callback()
def _group() -> None:
    """Subcommands: validate, demo, run, inspect, convert, experiment."""


@app.command()
def validate(as_json: bool = typer.Option(False, "--json", help="Print one JSON object.")) -> None:
    """Compare the sheet model with beam theory: a clamped strip drooping under its own weight."""
    from paperviz.paper.validation import run_validation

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
    seed: int = typer.Option(0, help="Seed of the sheet's random imperfections."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Run one scripted control-point scenario headless and say what the sheet did."""
    from paperviz.control.scripted import ONE_HAND_SCRIPTS, TWO_HAND_SCRIPTS, run_one_hand, run_two_hand
    from paperviz.errors import PaperVizError

    if scenario not in TWO_HAND_SCRIPTS and scenario not in ONE_HAND_SCRIPTS:
        names = ", ".join([*TWO_HAND_SCRIPTS, *ONE_HAND_SCRIPTS])
        typer.echo(f"error: unknown scenario {scenario!r}: choose one of {names}", err=True)
        raise typer.Exit(2)
    table = TWO_HAND_SCRIPTS if scenario in TWO_HAND_SCRIPTS else ONE_HAND_SCRIPTS
    runner = run_two_hand if scenario in TWO_HAND_SCRIPTS else run_one_hand
    try:
        with console.status(f"simulating {scenario}…", spinner="dots") if not as_json else _nothing():
            result = runner(scenario, seed)
    except PaperVizError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None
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
    scenario: str = typer.Option("two-handed", help="two-handed or one-handed"),
    trigger: str = typer.Option("vision", help="vision, open-loop or oracle"),
    paper: str = typer.Option("A4", help="paper-sim, A4, A5, B5 or Letter"),
    seed: int = typer.Option(0, help="Seed of the trial's randomness."),
    as_json: bool = typer.Option(False, "--json", help="Print the result as one JSON object."),
    record: str = typer.Option(None, "--record", help="Write the trial's log (MCAP) to this path."),
) -> None:
    """Run one trial: the sheet, the hand, the camera and the controller, closed loop."""
    from paperviz.errors import PaperVizError
    from paperviz.trial import TrialConfig, run_trial

    try:
        config = TrialConfig(scenario=scenario, trigger=trigger, paper=paper, seed=seed)  # type: ignore[arg-type]
        with console.status(f"running a {scenario} trial ({trigger})…", spinner="dots") if not as_json else _nothing():
            result = run_trial(config, record)
    except PaperVizError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None
    if as_json:
        typer.echo(json.dumps(result.to_dict()))
        return
    verdict = "[green]success[/green]" if result.success else f"[red]failure: {result.failure}[/red]"
    console.print(f"[bold]{scenario}[/bold] on {paper}, trigger {trigger}, seed {seed}: {verdict}")
    console.print("shape sequence: " + " → ".join(result.shape_sequence))
    for s in result.switches:
        console.print(f"  {s.time_s:6.3f} s  end of {s.phase:<11} ({s.reason})")
    console.print(f"crease: {'yes' if result.crease else 'no'}   slip: {'yes' if result.slip else 'no'}   "
                  f"{result.sim_s:.2f} s simulated in {result.wall_s:.2f} s ({result.rtf:.2f}× real time)")
    if record:
        console.print(f"log: {record}")


RECOVERED_EXIT = 3  # `inspect`: a damaged file of which a part could be read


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
        typer.echo("error: " + " ".join(str(err).split()), err=True)
        raise typer.Exit(1) from None
    if as_json:
        typer.echo(json.dumps(summary.to_dict()))
        if summary.recovered:
            raise typer.Exit(RECOVERED_EXIT)
        return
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
    trials: int = typer.Option(30, min=1, max=1000, help="Randomised swing-down trials (each run in both modes)."),
    seed: int = typer.Option(0, help="Seed of the draws."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    plot_path: str = typer.Option(None, "--plot", help="Write a bar chart (PNG) here."),
    workers: int = typer.Option(0, help="Processes (0: every core)."),
) -> None:
    """Success rate of the swing-down with the vision trigger against fixed timing."""
    from rich.progress import Progress

    from paperviz.experiment import MODES, plot, run_experiment, summarise

    if as_json:
        outcomes = run_experiment(trials, seed, workers=workers or None)
    else:
        with Progress(console=console) as bar:
            task = bar.add_task("trials", total=2 * trials)
            outcomes = run_experiment(trials, seed, workers=workers or None,
                                      progress=lambda done, total: bar.update(task, completed=done))
    summary = summarise(outcomes)
    if plot_path:
        plot(summary, plot_path)
    if as_json:
        typer.echo(json.dumps(summary))
        return
    table = Table(title=f"swing-down: {trials} randomised trials, seed {seed}")
    for col in ("mode", "success", "95 % CI", "failures", *sorted(summary[MODES[0]]["by_paper"])):
        table.add_column(col)
    for mode in MODES:
        m = summary[mode]
        fails = ", ".join(f"{k} {v}" for k, v in sorted(m["failures"].items())) or "-"
        table.add_row(mode, f"{m['success_rate']:.1%}", f"{m['ci95'][0]:.0%}–{m['ci95'][1]:.0%}", fails,
                      *[f"{m['by_paper'][p]:.0%}" for p in sorted(m["by_paper"])])
    console.print(table)
    console.print("seed paper, 30 real trials: 90 % with vision, 63.3 % with fixed timing")
    if plot_path:
        console.print(f"chart: {plot_path}")


@app.command()
def convert(
    bag: str = typer.Argument(..., help="A rosbag2 MCAP file (profile ros2, CDR messages)."),
    out: str = typer.Argument(..., help="The paperviz log to write (.mcap)."),
    joints_topic: str = typer.Option(None, "--joints-topic", help="Bag topic of sensor_msgs/msg/JointState "
                                     "(default: the one topic of that type)."),
    image_topic: str = typer.Option(None, "--image-topic", help="Bag topic of sensor_msgs/msg/CompressedImage or "
                                    "Image (default: the one topic of those types)."),
    scenario: str = typer.Option(None, help="two-handed or one-handed: calibrate the camera as that trial would "
                                 "and add curvature from the frames (default: no curvature)."),
    paper: str = typer.Option("A4", help="Paper preset for the calibration: paper-sim, A4, A5, B5 or Letter."),
    skip_undecodable: bool = typer.Option(False, "--skip-undecodable", help="Import even when other topics of "
                                          "the bag cannot be decoded."),
) -> None:
    """Import a ROS 2 bag: joint states and camera frames (and curvature seen in them) as a paperviz log."""
    from rich.progress import Progress

    from paperviz.errors import PaperVizError  # LogError, BagImportError, InvalidParameter, …
    from paperviz.log.ros2 import ImportOptions, VisionSetup, import_bag

    try:
        options = ImportOptions(joints_topic=joints_topic, image_topic=image_topic,
                                vision=VisionSetup(scenario, paper) if scenario else None,
                                skip_undecodable=skip_undecodable)
        if console.is_terminal:
            with Progress(console=console, transient=True) as bar:
                task = bar.add_task("converting", total=None)
                report = import_bag(bag, out, options,
                                    progress=lambda done, total: bar.update(task, completed=done, total=total))
        else:
            report = import_bag(bag, out, options)
    except PaperVizError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(1) from None
    counts = ", ".join(f"{topic} {n}" for topic, n in report.counts.items() if n or topic != "/vision/curvature")
    curvature = "curvature added" if report.curvature == "added" else (
        "no curvature: give --scenario and --paper to calibrate" if report.curvature == "no-calibration" else
        "no frames, no curvature")
    typer.echo(f"{report.out}: {counts} from {report.bag.name} ({report.duration_ns / 1e9:.2f} s, "
               f"{len(report.skipped)} bag topics not imported; {curvature})")


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def main() -> None:
    app()


if __name__ == "__main__":
    main()
