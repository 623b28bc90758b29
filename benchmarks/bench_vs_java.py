"""A 7,000,000 robot-cycle ``hotcold simulate`` as a whole process against a headless Java
transcription of the published simulator's loop (``benchmarks/java/ReferenceSim.java``):
3,500 runs of 2,000 cycles, Hot-Cold SWS 4 in the reference model, σ = 2 dB, both timed
from the start of the process to its exit, alternated (medians of ``--repeats``). Skipped
when no JDK (``javac``, ``java``) is on the PATH. The compile cache is warmed first.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
RUNS, CYCLES = 3500, 2000
SIMULATE = [
    sys.executable, "-m", "hotcold", "simulate", "--radio", "reference", "--sigma", "2",
    "--runs", str(RUNS), "--cycles", str(CYCLES), "--json",
]  # fmt: skip


def _time(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, timeout=1800)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    if shutil.which("javac") is None or shutil.which("java") is None:
        print("skipped: no JDK (javac, java) on the PATH")
        return 0
    with tempfile.TemporaryDirectory(prefix="hotcold-bench-java-") as tmp:
        subprocess.run(["javac", "-d", tmp, str(HERE / "java" / "ReferenceSim.java")], check=True)
        java = ["java", "-cp", tmp, "ReferenceSim", str(RUNS), str(CYCLES), "2.0"]
        _time(SIMULATE)  # compile or load, and warm the file cache
        _time(java)
        ours, theirs = [], []
        for _ in range(args.repeats):
            ours.append(_time(SIMULATE))
            theirs.append(_time(java))
    o, j = statistics.median(ours), statistics.median(theirs)
    print(
        f"{RUNS * CYCLES:,} robot-cycles, whole processes, medians of {args.repeats} "
        f"alternated: hotcold simulate {o:.2f} s, Java transcription {j:.2f} s: "
        f"hotcold takes {o / j:.2f}x the Java time"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
