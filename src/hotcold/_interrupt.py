"""Keep the exit status of a handled interrupt under ``python -m hotcold`` (stdlib only: it
is used before the command line has loaded)."""

from __future__ import annotations

import contextlib


def forget_unhandled_interrupt() -> None:
    """CPython remembers a ``KeyboardInterrupt`` that left any code run by ``PyRun_*`` (a
    flag set in ``run_eval_code_obj``, even when the interrupt was later caught); ``python
    -m`` consults it after the module's ``SystemExit`` and then kills itself with SIGINT
    (status -2) instead of exiting with 143 or 130. Running an empty string through
    ``PyRun`` resets that flag. (The console script ``hotcold`` exits at once on
    ``SystemExit``.)"""
    import ctypes

    with contextlib.suppress(Exception):  # another interpreter: nothing to forget
        ctypes.pythonapi.PyRun_SimpleString(b"")
