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
    """Subcommands: validate, demo, run, experiment."""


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
) -> None:
    """Run one trial: the sheet, the hand, the camera and the controller, closed loop."""
    from paperviz.errors import PaperVizError
    from paperviz.trial import TrialConfig, run_trial

    try:
        config = TrialConfig(scenario=scenario, trigger=trigger, paper=paper, seed=seed)  # type: ignore[arg-type]
        with console.status(f"running a {scenario} trial ({trigger})…", spinner="dots") if not as_json else _nothing():
            result = run_trial(config)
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


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def main() -> None:
    app()


if __name__ == "__main__":
    main()
