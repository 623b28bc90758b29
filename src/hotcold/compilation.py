"""What the compiler is doing, shown while it does it.

The first run after an install or an edit compiles the entry points it needs
(``hotcold.policies.codegen``) before it computes anything: from seconds to a few minutes,
more on a loaded machine. :func:`compile_progress` reports each compilation of a generated
entry point as it starts and ends (what it is, how long it took, how many so far), from
numba's own compilation events; on a terminal a line with the elapsed time is redrawn
every half second while one runs. Nothing is shown when everything is cached.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Iterator
from typing import IO

__all__ = ["CompileReport", "compile_progress", "describe"]

#: the compiled functions of a generated module that are worth a line of their own (the
#: others are compiled inside them)
ENTRY_NAMES = frozenset({"run_cycles", "simulate_block", "simulate_block_serial", "step_batch"})
_GENERATED = "hotcold._generated."


def describe(module: str, name: str) -> str | None:
    """A user's name for the compiled function ``name`` of the module ``module``, or
    ``None`` when it is not one of the generated entry points."""
    if not module.startswith(_GENERATED) or name not in ENTRY_NAMES:
        return None
    mod = sys.modules.get(module)
    what = getattr(mod, "WHAT", None) or module[len(_GENERATED) :]
    if name == "simulate_block":
        return f"{what}, parallel"
    if name == "simulate_block_serial":
        return f"{what}, one thread"
    return what


class CompileReport:
    """The compilations seen so far: ``done`` as ``(what, seconds)`` in order."""

    def __init__(self) -> None:
        self.done: list[tuple[str, float]] = []
        self.running: list[tuple[str, float]] = []


@contextlib.contextmanager
def compile_progress(
    enabled: bool = True, stream: IO[str] | None = None, prefix: str = "hotcold: "
) -> Iterator[CompileReport]:
    """Report on ``stream`` (standard error) each compilation of a generated entry point
    that happens inside the block (in any thread of this process)."""
    report = CompileReport()
    if not enabled:
        yield report
        return
    from numba.core import event

    out = stream if stream is not None else sys.stderr
    tty = bool(getattr(out, "isatty", lambda: False)())
    lock = threading.Lock()
    stop = threading.Event()
    drawn = [False]  # a redrawn line is on the terminal
    gone = [False]  # the stream was closed: nothing more is shown (the work goes on)

    def emit(text: str) -> None:
        if gone[0]:
            return
        try:
            out.write(text)
            out.flush()
        except (ValueError, OSError):  # closed (a test runner's capture, a closed pipe)
            gone[0] = True

    def clear() -> None:
        if drawn[0]:
            emit("\r\033[K")
            drawn[0] = False

    def draw() -> None:
        if report.running:
            what, t0 = report.running[-1]
            n = len(report.done)
            so_far = f", {n} done" if n else ""
            emit(f"\r\033[K{prefix}compiling {what}{so_far}: {time.monotonic() - t0:.0f} s")
            drawn[0] = True

    class Listener(event.Listener):
        def on_start(self, ev: event.Event) -> None:
            what = _what(ev)
            if what is None:
                return
            with lock:
                report.running.append((what, time.monotonic()))
                if tty:
                    draw()
                else:
                    emit(f"{prefix}compiling {what} (once: cached afterwards)\n")

        def on_end(self, ev: event.Event) -> None:
            what = _what(ev)
            if what is None:
                return
            with lock:
                for i in range(len(report.running) - 1, -1, -1):
                    if report.running[i][0] == what:
                        _, t0 = report.running.pop(i)
                        break
                else:
                    return
                seconds = time.monotonic() - t0
                report.done.append((what, seconds))
                if tty:
                    clear()
                emit(f"{prefix}compiled {what} in {seconds:.0f} s\n")
                if tty:
                    draw()

    def ticker() -> None:
        while not stop.wait(0.5):
            with lock:
                if report.running:
                    draw()

    listener = Listener()
    event.register("numba:compile", listener)
    thread = None
    if tty:
        thread = threading.Thread(target=ticker, name="hotcold-compile-progress", daemon=True)
        thread.start()
    try:
        yield report
    finally:
        event.unregister("numba:compile", listener)
        stop.set()
        if thread is not None:
            thread.join()
        with lock:
            clear()


def _what(ev) -> str | None:
    dispatcher = ev.data.get("dispatcher") if isinstance(ev.data, dict) else None
    fn = getattr(dispatcher, "py_func", None)
    if fn is None:
        return None
    return describe(fn.__module__, fn.__name__)
