"""Run every benchmark in this folder (each ``bench_*.py`` as its own process)."""

from __future__ import annotations

import pathlib
import subprocess
import sys


def main() -> int:
    here = pathlib.Path(__file__).parent
    status = 0
    for path in sorted(here.glob("bench_*.py")):
        print(f"== {path.name}", flush=True)
        status |= subprocess.run([sys.executable, str(path), *sys.argv[1:2]]).returncode
    return status


if __name__ == "__main__":
    raise SystemExit(main())
