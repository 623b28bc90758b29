"""Validating option callbacks shared by the commands (bad input exits with status 2)."""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Annotated

import typer

from hotcold.fields import format_number

__all__ = [
    "announce_compile",
    "stop_announcing",
    "finite_float",
    "nonempty_path",
    "output_dir",
    "output_file",
]


def finite_float(
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> Callable[[typer.Context, typer.CallbackParam, float | None], float | None]:
    """A callback that accepts only finite floats within [lo, hi] (or open bounds)."""

    def describe() -> str:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        low = "-inf" if lo is None else format_number(lo)
        high = "inf" if hi is None else format_number(hi)
        return f"{left}{low}, {high}{right}"

    def check(ctx: typer.Context, param: typer.CallbackParam, value: float | None) -> float | None:
        if value is None or ctx.resilient_parsing:
            return value
        bad = not math.isfinite(value)
        if lo is not None:
            bad = bad or value < lo or (lo_open and value == lo)
        if hi is not None:
            bad = bad or value > hi or (hi_open and value == hi)
        if bad:
            raise typer.BadParameter(f"{value!r} is not a finite number in {describe()}")
        return value

    return check


def nonempty_path(text: str) -> Path:
    """Parse a path option; an empty one is refused (it would mean the current folder)."""
    if not str(text).strip():
        raise typer.BadParameter("an empty path names no file or folder")
    return Path(text)


def _writable_ancestor(path: Path, option: str) -> None:
    """The nearest existing ancestor of ``path`` must be a directory we may write in."""
    probe = path.parent
    while not probe.exists():
        if probe == probe.parent:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise typer.BadParameter(f"{probe} is not a directory", param_hint=option)
    _probe_write(probe, option)


def _probe_write(folder: Path, option: str) -> None:
    """Create and remove a temporary file in ``folder`` (permission bits do not tell, for
    root or on special file systems, whether anything can be created there)."""
    import tempfile

    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=".hotcold-write-test-")
        os.close(fd)
        os.unlink(name)
    except OSError as exc:
        raise typer.BadParameter(
            f"cannot write in {folder} ({exc.strerror or exc})", param_hint=option
        ) from None


def output_dir(path: Path, option: str) -> Path:
    """Check, without creating anything, that ``path`` can be (or is) a writable directory."""
    if str(path).strip() == "":
        raise typer.BadParameter("an empty path is not a directory", param_hint=option)
    if path.exists():
        if not path.is_dir():
            raise typer.BadParameter(f"{path} exists and is not a directory", param_hint=option)
        _probe_write(path, option)
        return path
    _writable_ancestor(path, option)
    return path


def output_file(path: Path, option: str, suffixes: tuple[str, ...] = ()) -> Path:
    """Check, without creating anything, that ``path`` can be written as a file."""
    if str(path).strip() == "" or path.name == "":
        raise typer.BadParameter("an empty path is not a file", param_hint=option)
    if suffixes and path.suffix not in suffixes:
        raise typer.BadParameter(f"must end in {' or '.join(suffixes)}", param_hint=option)
    if path.is_dir():
        raise typer.BadParameter(f"{path} is a directory, not a file", param_hint=option)
    if path.exists() and not os.access(path, os.W_OK):
        raise typer.BadParameter(f"{path} is not writable", param_hint=option)
    if not path.exists():
        _writable_ancestor(path, option)
    return path


_SHOWING: list = []


def announce_compile() -> None:
    """From here to the command's end, show on stderr each compilation as it happens
    (``hotcold.compilation``): the first run after an install or an edit compiles the entry
    points it uses before it computes anything."""
    if _SHOWING:
        return
    import atexit
    import contextlib

    from hotcold.compilation import compile_progress

    stack = contextlib.ExitStack()
    stack.enter_context(compile_progress())
    _SHOWING.append(stack)
    atexit.register(stop_announcing)


def stop_announcing() -> None:
    """End what :func:`announce_compile` began (at the command's end)."""
    while _SHOWING:
        _SHOWING.pop().close()


#: where a sweep's tasks run: an existing Dask scheduler, or a local cluster of N workers
SchedulerOption = Annotated[
    str | None,
    typer.Option(
        "--scheduler",
        help="Address of an existing Dask scheduler, "
        "e.g. tcp://10.0.0.5:8786 (default: a local cluster).",
    ),
]
WorkersOption = Annotated[
    int,
    typer.Option(
        "--workers",
        min=0,
        max=256,
        help="Local cluster worker processes (0: run in this process).",
    ),
]
#: testing and quick studies: shorter runs than the paper's (hidden from --help)
CyclesOption = Annotated[
    int | None,
    typer.Option(
        "--cycles",
        min=1,
        max=100_000_000,
        hidden=True,
        help="Cycles per run (default: the paper's 2000).",
    ),
]
