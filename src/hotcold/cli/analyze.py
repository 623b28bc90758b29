"""`hotcold analyze ...`: the rotation-angle analyses of section 4 of the paper."""

from __future__ import annotations

import typer

app = typer.Typer(help="Rotation-angle analyses (geometric, numerical, exhaustive, convergence).",
                  no_args_is_help=True)
