"""The `hotcold` command line."""

from __future__ import annotations

from typing import Annotated

import typer

from hotcold.cli.analyze import app as analyze_app
from hotcold.cli.reproduce import reproduce
from hotcold.cli.simulate import simulate
from hotcold.cli.sweep import sweep

app = typer.Typer(
    name="hotcold",
    help="Hot-Cold RSSI-only target following: simulator, analyses and tools.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # plain help: option texts hold units such as [dB] that rich markup would swallow
    rich_markup_mode=None,
)


def _version(value: bool) -> None:
    if value:
        from hotcold import __version__

        typer.echo(f"hotcold {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """Hot-Cold RSSI-only target following: simulator, analyses and tools."""


app.command("simulate")(simulate)
app.command("reproduce")(reproduce)
app.command("sweep")(sweep)
app.add_typer(analyze_app, name="analyze")


def main() -> None:
    """Console entry point."""
    app()
