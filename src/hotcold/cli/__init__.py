"""The `hotcold` command line."""

from __future__ import annotations

import contextlib
import gc
from typing import Annotated

import typer

from hotcold.errors import Interrupted

#: the sub-commands, in the order of the help: name -> (module, attribute, short help, whether
#: it is a group of commands). A command line names one of them, and only its module is
#: imported and only its command built: typer reads the signature of every command it is
#: given (about 0.4 s for all of them on the development machine, more than a whole warm
#: `simulate` computes), so the whole tree is built only for the root's own help.
COMMANDS = {
    # researchers: the simulator, the paper's evaluation, studies
    "simulate": (
        "hotcold.cli.simulate", "simulate",
        "Simulate one setting over many seeds; print its KPIs.", False,
    ),
    "reproduce": (
        "hotcold.cli.reproduce", "reproduce",
        "Regenerate the paper's evaluation: figures, claims, the report.", False,
    ),
    "sweep": (
        "hotcold.cli.sweep", "sweep", "Run a parameter grid to a resumable table (Dask).", False,
    ),
    "policies": (
        "hotcold.cli.policies", "app", "List the followers; show a follower's options.", True,
    ),
    "tune": (
        "hotcold.cli.tune", "tune", "Find the best (SWS, φ) for each condition by simulation.",
        False,
    ),
    "compare": (
        "hotcold.cli.compare", "compare",
        "Compare every follower over σ and speed, paired, with its costs.", False,
    ),
    "analyze": (
        "hotcold.cli.analyze", "app",
        "The rotation-angle and convergence analyses (section 4).", True,
    ),
    # the robot: the testbed in simulation, the runtime on a real or simulated robot
    "testbed": (
        "hotcold.cli.testbed", "testbed",
        "The paper's testbed scenarios in the simulated hall (5.2).", False,
    ),
    "follow": (
        "hotcold.cli.follow", "follow",
        "Run the robot: follow the person on a real or simulated robot.", False,
    ),
    # the IoT system: the whole of it on loopback, then each service on its own
    "demo": (
        "hotcold.cli.demo", "demo", "The whole system on loopback, with the web dashboard.",
        False,
    ),
    "platform": (
        "hotcold.cli.iot", "platform", "Sensor platform: broadcast signed vital-sign packets.",
        False,
    ),
    "node": (
        "hotcold.cli.iot", "node", "Sensor node: receive, store and serve packets (REST, SSE).",
        False,
    ),
    "biospace": (
        "hotcold.cli.biospace", "biospace",
        "Biospace: find sensor nodes and serve their data to end users.", False,
    ),
    "client": (
        "hotcold.cli.client", "app",
        "End-user client: find services, watch and export vitals.", True,
    ),
    "keys": ("hotcold.cli.iot", "keys_app", None, True),
    "tokens": ("hotcold.cli.iot", "tokens_app", None, True),
}  # fmt: skip


def _version(value: bool) -> None:
    if value:
        from hotcold import __version__

        typer.echo(f"hotcold {__version__}")
        raise typer.Exit()


def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """Hot-Cold RSSI-only target following: simulator, analyses and tools."""


def build_app(only: str | None = None) -> typer.Typer:
    """The command line: every sub-command, or only the one named ``only``."""
    import importlib

    application = typer.Typer(
        name="hotcold",
        help="Hot-Cold RSSI-only target following: simulator, analyses and tools.",
        no_args_is_help=True,
        add_completion=False,
        pretty_exceptions_enable=False,
        # plain help: option texts hold units such as [dB] that rich markup would swallow
        rich_markup_mode=None,
    )
    application.callback()(_root)
    for name, (module, attribute, short_help, group) in COMMANDS.items():
        if only is not None and name != only:
            continue
        target = getattr(importlib.import_module(module), attribute)
        if group:
            application.add_typer(target, name=name, short_help=short_help)
        else:
            application.command(name, short_help=short_help)(target)
    return application


def __getattr__(name: str):
    # ``hotcold.cli.app``: the whole command tree, built on first use
    if name == "app":
        global app
        app = build_app()
        return app
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    command = args[0] if args and args[0] in COMMANDS else None
    try:
        status = build_app(command)(args=args, prog_name="hotcold", standalone_mode=False)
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
