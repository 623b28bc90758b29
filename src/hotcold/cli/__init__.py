"""The `hotcold` command line."""

from __future__ import annotations

import contextlib
import gc
from typing import Annotated

import typer

from hotcold.cli.analyze import app as analyze_app
from hotcold.cli.biospace import biospace
from hotcold.cli.client import app as client_app
from hotcold.cli.compare import compare
from hotcold.cli.demo import demo
from hotcold.cli.follow import follow
from hotcold.cli.iot import keys_app, node, platform, tokens_app
from hotcold.cli.policies import app as policies_app
from hotcold.cli.reproduce import reproduce
from hotcold.cli.simulate import simulate
from hotcold.cli.sweep import sweep
from hotcold.cli.testbed import testbed
from hotcold.cli.tune import tune
from hotcold.errors import Interrupted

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


# researchers: the simulator, the paper's evaluation, studies
app.command("simulate", short_help="Simulate one setting over many seeds; print its KPIs.")(
    simulate
)
app.command("reproduce", short_help="Regenerate section 5.1: figures, claims and the report.")(
    reproduce
)
app.command("sweep", short_help="Run a parameter grid to a resumable table (Dask).")(sweep)
app.add_typer(
    policies_app,
    name="policies",
    short_help="List the followers; show a follower's options.",
)
app.command("tune", short_help="Find the best (SWS, φ) for each condition by simulation.")(tune)
app.command(
    "compare", short_help="Compare every follower over σ and speed, paired, with its costs."
)(compare)
app.add_typer(
    analyze_app,
    name="analyze",
    short_help="The rotation-angle and convergence analyses (section 4).",
)
# the robot: the testbed in simulation, the runtime on a real or simulated robot
app.command("testbed", short_help="The paper's testbed scenarios in the simulated hall (5.2).")(
    testbed
)
app.command("follow", short_help="Run the robot: follow the person on a real or simulated robot.")(
    follow
)
# the IoT system: the whole of it on loopback, then each service on its own
app.command("demo", short_help="The whole system on loopback, with the web dashboard.")(demo)
app.command("platform", short_help="Sensor platform: broadcast signed vital-sign packets.")(
    platform
)
app.command("node", short_help="Sensor node: receive, store and serve packets (REST, SSE).")(node)
app.command(
    "biospace", short_help="Biospace: find sensor nodes and serve their data to end users."
)(biospace)
app.add_typer(
    client_app, name="client", short_help="End-user client: find services, watch and export vitals."
)
app.add_typer(keys_app, name="keys")
app.add_typer(tokens_app, name="tokens")


def main(argv: list[str] | None = None) -> None:
    """Console entry point: the one error boundary of the command line.

    Exit status 0 on success; 2 with one line naming the input for every bad input (an
    option, a config or grid key, an output path); 130 with one line on Ctrl-C (143 on
    SIGTERM, 129 on SIGHUP, with the same clean-up and message); 1 with a
    traceback and a request for a bug report only for a genuine internal error.
    """
    # The command line's process: imports and numba's typing registries make about a million
    # objects that live until the process ends. With the default thresholds the collector
    # walks them again and again (80-160 ms of a 1 s `simulate`, 279 collections) and once
    # more at exit (0.2-0.5 s, the interpreter's last collection). Collections are made rarer
    # (young objects every 50,000 allocations, not 700), and everything is frozen before
    # exit: a finished command leaves no garbage whose collection matters (files are closed,
    # atexit handlers still run), and the operating system frees the memory.
    gc.set_threshold(50_000, 20, 20)
    try:
        status = run(argv)
    finally:
        gc.freeze()
    if status > 128:
        from hotcold._interrupt import forget_unhandled_interrupt

        forget_unhandled_interrupt()
    raise SystemExit(status)


def run(argv: list[str] | None = None) -> int:
    """Run the command line on ``argv`` (default: ``sys.argv[1:]``); return the exit status.

    SIGTERM and SIGHUP stop a command as Ctrl-C does (:mod:`hotcold.cli.signals`): the same
    clean-up and message, exit status 128 + the signal's number."""
    from hotcold.cli.options import stop_announcing
    from hotcold.cli.signals import stop_signals

    with stop_signals() as caught:
        try:
            return _run(argv, caught)
        finally:
            stop_announcing()


def _interrupted(signum: int | None, detail: str = "") -> int:
    """Say that the command was stopped (by which signal, when not Ctrl-C) and what it kept;
    return the exit status."""
    from hotcold.cli.signals import exit_status, signal_name

    head = "hotcold: interrupted" + (f" by {signal_name(signum)}" if signum else "")
    with contextlib.suppress(OSError):  # SIGHUP: the terminal may be gone
        typer.echo(head + (f": {detail}" if detail else ""), err=True)
    return exit_status(signum)


#: the parser's names of its value types, in a user's words
_TYPE_WORDS = (
    ("is not a valid int range.", "is not a whole number."),
    ("is not a valid int.", "is not a whole number."),
    ("is not a valid float range.", "is not a number."),
    ("is not a valid float.", "is not a number."),
)


def _plain_types(text: str) -> str:
    for internal, plain in _TYPE_WORDS:
        text = text.replace(internal, plain)
    return text


def _run(argv: list[str] | None, caught) -> int:
    try:
        status = app(args=argv, prog_name="hotcold", standalone_mode=False)
    except typer.Exit as exc:
        return int(exc.exit_code or 0)
    except (KeyboardInterrupt, typer.Abort):
        return _interrupted(caught.signum)
    except Interrupted as exc:  # a command that says what was kept and how to go on
        return _interrupted(caught.signum, str(exc))
    except typer.TyperException as exc:  # usage errors: one line, with where to find help
        ctx = getattr(exc, "ctx", None)
        where = ctx.command_path if ctx is not None else "hotcold"
        text = exc.format_message() if hasattr(exc, "format_message") else str(exc)
        typer.echo(f"{where}: error: {_plain_types(text)} (see '{where} --help')", err=True)
        return int(getattr(exc, "exit_code", 2))
    except Exception as exc:  # noqa: BLE001 - this is the boundary
        message = user_error(exc)
        if message is None:
            import traceback

            traceback.print_exc()
            _error(
                "this is a bug in hotcold, not in your input; please report it with the "
                "command line and the traceback above"
            )
            return 1
        _error(message)
        return 2
    status = int(status or 0) if isinstance(status, int) else 0
    if status == 130:  # typer turns Ctrl-C into a quiet exit status 130
        return _interrupted(caught.signum)
    return status


def user_error(exc: BaseException) -> str | None:
    """The one-line message for an error caused by the user's input, or None for a bug."""
    from pydantic import ValidationError

    from hotcold.errors import HotColdError

    if isinstance(exc, HotColdError):
        return str(exc)
    if isinstance(exc, ValidationError):
        from hotcold.sim.config import explain_validation

        return explain_validation(exc)
    if isinstance(exc, OSError) and exc.filename is not None:
        return f"{exc.filename}: {exc.strerror or exc}"
    return None


def _error(message: str) -> None:
    typer.echo(f"hotcold: error: {message}", err=True)
