"""One stop policy for every command: SIGTERM and SIGHUP are Ctrl-C.

A process manager (``timeout``, systemd, a batch scheduler) stops a job with SIGTERM; a
closed terminal sends SIGHUP. Python's default for both is to die on the spot: no clean-up,
no message, multiprocessing's "leaked semaphore" warnings, half-written folders. While a
command runs, :func:`stop_signals` makes both raise ``KeyboardInterrupt`` in the main thread,
exactly as Ctrl-C does, so every command's Ctrl-C path (what it saves, what it says, how it
stops its workers) is also its path on SIGTERM and SIGHUP. The exit status then says which
signal stopped it: 128 + the signal's number (130 for SIGINT, 143 for SIGTERM, 129 for
SIGHUP), as a shell reports a process the signal killed.

A signal that is ignored when the command starts (``nohup``, a parent that ignores SIGHUP)
stays ignored.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["STOP_SIGNALS", "exit_status", "signal_name", "stop_signals"]

#: the signals that stop a command as Ctrl-C does (SIGINT keeps Python's own handler)
STOP_SIGNALS = tuple(s for s in (signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s)


class _Caught:
    """The first stop signal a command received (None: none, or only Ctrl-C)."""

    def __init__(self) -> None:
        self.signum: int | None = None


_caught = _Caught()


def _handler(signum: int, frame: object) -> None:
    if _caught.signum is None:
        _caught.signum = signum
    raise KeyboardInterrupt


@contextmanager
def stop_signals() -> Iterator[_Caught]:
    """While the block runs, SIGTERM and SIGHUP raise ``KeyboardInterrupt`` (as SIGINT does);
    the previous handlers are restored after it. Outside the main thread (signals cannot be
    handled there) it changes nothing."""
    _caught.signum = None
    if threading.current_thread() is not threading.main_thread():
        yield _caught
        return
    previous = {}
    for sig in STOP_SIGNALS:
        old = signal.getsignal(sig)
        if old is signal.SIG_IGN:  # nohup and friends: the user asked to ignore it
            continue
        previous[sig] = old
        signal.signal(sig, _handler)
    try:
        yield _caught
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old if old is not None else signal.SIG_DFL)


def signal_name(signum: int | None) -> str:
    """``SIGTERM`` for 15, ``SIGINT`` for None (Ctrl-C)."""
    return signal.Signals(signum or signal.SIGINT).name


def exit_status(signum: int | None) -> int:
    """The exit status of a command stopped by ``signum`` (None: Ctrl-C): 128 + its number."""
    return 128 + int(signum or signal.SIGINT)
