"""Compile and start-up cost of ``hotcold simulate --runs 1``, whole processes, as ratios.

The package is copied to a temporary folder (``--src``: the ``src`` folder to copy, this
checkout's by default, so that an older checkout can be measured the same way) and run from
there with a cache folder of its own, which starts empty:

* cold: the first run, which compiles what it uses, against the warm run (cache filled);
* after an edit to another follower's module (a comment appended to ``gradient.py``), and
  after one to Hot-Cold's own module (``hotcold.py``), each against the warm run;
* start-up: the warm run against ``python -c "import numpy, numba"``, alternated.

Prints one line per measurement; run as ``python benchmarks/bench_compile.py [--src DIR]``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
COMMAND = ["-m", "hotcold", "simulate", "--runs", "1"]


def _run(args: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, *args], env=env, capture_output=True, text=True, timeout=3600
    )
    seconds = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed:\n{done.stderr[-2000:]}")
    return seconds


def _append(path: Path) -> None:
    path.write_text(path.read_text() + "\n# an edit (bench_compile)\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--src", type=Path, default=HERE.parent / "src")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="hotcold-bench-compile-") as tmp:
        root = Path(tmp) / "src"
        shutil.copytree(args.src, root, ignore=shutil.ignore_patterns("__pycache__", "*.nb?"))
        env = {
            **os.environ,
            "PYTHONPATH": str(root),
            "HOTCOLD_CACHE_DIR": str(Path(tmp) / "cache"),
        }
        env.pop("NUMBA_CACHE_DIR", None)
        cold = _run(COMMAND, env)
        warm = statistics.median(_run(COMMAND, env) for _ in range(3))
        print(f"cold  {cold:7.1f} s   warm {warm:5.2f} s   cold/warm {cold / warm:6.1f}x")
        _append(root / "hotcold" / "policies" / "gradient.py")
        other = _run(COMMAND, env)
        print(f"after an edit to gradient.py  {other:6.1f} s   {other / warm:6.1f}x warm")
        _append(root / "hotcold" / "policies" / "hotcold.py")
        own = _run(COMMAND, env)
        print(f"after an edit to hotcold.py   {own:6.1f} s   {own / warm:6.1f}x warm")
        _run(COMMAND, env)  # warm again after the edit
        sim, bare = [], []
        for _ in range(args.repeats):  # alternated: both see the same load
            sim.append(_run(COMMAND, env))
            bare.append(_run(["-c", "import numpy, numba"], env))
        s, b = statistics.median(sim), statistics.median(bare)
        print(
            f"start-up: simulate --runs 1 {s:5.2f} s, import numpy, numba {b:5.2f} s "
            f"(medians of {args.repeats}, alternated): {s / b:4.2f}x"
        )


if __name__ == "__main__":
    main()
