"""`python -m paperviz.cli`: the `paperviz` command."""

from paperviz.cli import main

main()
