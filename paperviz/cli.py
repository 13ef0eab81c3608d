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
    """Subcommands: validate, demo, and more as the project grows."""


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


def main() -> None:
    app()


if __name__ == "__main__":
    main()
