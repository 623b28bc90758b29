"""What produced a result: package and library versions, the source commit, the command.

Every output that records results (sweep tables, the reproduce report, analysis JSON/CSV)
carries :func:`provenance` so that a number can be traced to the code and the command that
made it.
"""

from __future__ import annotations

import functools
import platform
import shlex
import subprocess
import sys
from pathlib import Path

__all__ = ["git_commit", "package_version", "provenance"]


def package_version() -> str:
    """The version of the hotcold that is running."""
    from hotcold import __version__

    return __version__


@functools.cache
def git_commit() -> str | None:
    """The commit of the source tree hotcold runs from (``+dirty`` with local edits), or
    None when it is not a git checkout or git is not installed."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no", "."],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return out + ("+dirty" if dirty else "") if out else None


def provenance(seconds: float | None = None, command: list[str] | None = None) -> dict:
    """A JSON-ready record of what is producing a result now.

    ``seconds``: the compute time the result really took (0 when everything was reused);
    ``command``: the command line (default: this process's).
    """
    import numba
    import numpy

    argv = sys.argv if command is None else command
    record = {
        "hotcold": package_version(),
        "git_commit": git_commit(),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "numba": numba.__version__,
        "command": shlex.join(["hotcold", *argv[1:]] if command is None else argv),
    }
    if seconds is not None:
        record["compute_seconds"] = round(float(seconds), 3)
    return record
