"""An output in use: one run at a time may write a sweep's table or a reproduce folder.

:func:`output_lock` takes an exclusive ``flock`` on ``<output>.lock`` beside the output and
writes the owner's pid, host and start time into it. A second run on the same output finds
the lock held and stops at once with one line naming the owner (exit status 2 at the command
line). The operating system releases a ``flock`` when its process ends however it ends, so
the lock file of a killed run (SIGKILL, a crash) is stale and is simply taken over; a clean
end removes it. (``flock`` is advisory and local: runs on two hosts that share the output
over NFS may not see each other's lock.)
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import socket
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from hotcold.errors import HotColdError

__all__ = ["OutputInUse", "lock_path", "output_lock"]


class OutputInUse(HotColdError):
    """Another run holds the output's lock; the message names it."""


def lock_path(output: str | Path) -> Path:
    """The lock file of ``output``: ``<output>.lock`` beside it."""
    output = Path(output)
    return output.with_name(output.name + ".lock")


def _owner(path: Path) -> str:
    try:
        text = path.read_text().split()
    except OSError:
        return "another run"
    if len(text) >= 3:
        return f"pid {text[0]} on {text[1]}, started {text[2]}"
    return "another run"


@contextmanager
def output_lock(output: str | Path, what: str = "output") -> Iterator[Path]:
    """Hold the lock of ``output`` while the block runs; :class:`OutputInUse` if another
    process holds it."""
    path = lock_path(output)
    path.parent.mkdir(parents=True, exist_ok=True)
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise OutputInUse(
                f"{output}: this {what} is in use by another hotcold run ({_owner(path)}; "
                f"lock: {path}); wait for it to end or stop it"
            ) from None
        except BaseException:
            os.close(fd)
            raise
        # the file may have been removed (its owner ended) between our open and our lock:
        # then the lock is on a file nobody else will find; take the one at the path
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        stamp = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()} {socket.gethostname()} {stamp}\n".encode())
        yield path
    finally:
        with contextlib.suppress(OSError):
            path.unlink()  # before the lock is released: a waiting run then makes a new one
        os.close(fd)
