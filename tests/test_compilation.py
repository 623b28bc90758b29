"""Compilation is shown as it happens, and prepared before a sweep's workers need it.

Each test compiles a follower nobody compiled before: the example follower's module copied
under a name of its own (a new module is a new source, with no cached code), so that what
is compiled, and what is shown, is known.
"""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
import uuid
from pathlib import Path

import pandas as pd
import pytest

from hotcold.compilation import compile_progress
from hotcold.policies.follower import load_policy_module
from hotcold.sim import SimConfig
from hotcold.sim.engine import prepare, simulate

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "05_your_follower.py"


def fresh_follower(folder: Path) -> tuple[str, Path]:
    """The example follower as a new module under a new name (nothing of it is cached)."""
    name = f"rise_{uuid.uuid4().hex[:8]}"
    path = folder / f"{name}.py"
    path.write_text(EXAMPLE.read_text().replace("side_rise", name))
    return name, path


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_each_compilation_is_shown_once_with_its_time_and_nothing_when_cached(
    tmp_path: Path,
) -> None:
    name, path = fresh_follower(tmp_path)
    load_policy_module(path, export=False)
    cfg = SimConfig(policy={"name": name}, cycles=20)
    log = io.StringIO()
    with compile_progress(stream=log) as report:
        simulate(cfg, seeds=[1])
    lines = log.getvalue().splitlines()
    done = [w for w, _ in report.done]
    assert done == [f"{name}'s loop (open field)", f"the simulator for {name}, one thread"]
    for what, seconds in report.done:  # a line as it starts and one as it ends, with its time
        assert f"hotcold: compiling {what} (once: cached afterwards)" in lines
        assert f"hotcold: compiled {what} in {seconds:.0f} s" in lines
    assert len(lines) == 4
    again = Terminal()
    with compile_progress(stream=again) as report:
        simulate(cfg, seeds=[2])
    assert report.done == [] and again.getvalue() == ""


def test_on_a_terminal_the_line_is_redrawn_and_cleared(tmp_path: Path) -> None:
    name, path = fresh_follower(tmp_path)
    load_policy_module(path, export=False)
    screen = Terminal()
    with compile_progress(stream=screen) as report:
        simulate(SimConfig(policy={"name": name}, cycles=20), seeds=[1])
    text = screen.getvalue()
    assert len(report.done) == 2
    # the redrawn line: carriage return, erase, what and the elapsed seconds
    assert re.search(rf"\r\033\[Khotcold: compiling {name}'s loop \(open field\): \d+ s", text)
    for what, seconds in report.done:
        assert f"\r\033[Khotcold: compiled {what} in {seconds:.0f} s\n" in text
    assert text.endswith("\n")  # nothing left half-drawn: the last line is a finished one


@pytest.mark.slow
def test_prepare_compiles_everything_simulate_then_calls(tmp_path: Path) -> None:
    name, path = fresh_follower(tmp_path)
    load_policy_module(path, export=False)
    cfgs = [SimConfig(policy={"name": name}, cycles=200, radio={"sigma_db": s}) for s in (0.0, 2.0)]
    many = range(200)  # 2 × 200 runs × 200 cycles: the parallel entry point
    cases = (
        ([1, 2], False, [f"{name}'s loop (open field)", f"the simulator for {name}, one thread"]),
        (many, False, [f"the simulator for {name}, parallel"]),
        # a recorded trajectory takes the general loop (its own simulator for both loops)
        ([1, 2], [(0, 1)], [f"{name}'s loop (general)", f"the simulator for {name}, one thread"]),
    )
    for seeds, trajectories, compiled in cases:
        with compile_progress(stream=io.StringIO()) as prepared:
            prepare(cfgs, seeds, trajectories=trajectories)
        with compile_progress(stream=io.StringIO()) as ran:
            simulate(cfgs, seeds, trajectories=trajectories)
        assert [w for w, _ in prepared.done] == compiled
        assert ran.done == [], (seeds, trajectories, ran.done)


@pytest.mark.dask
@pytest.mark.subprocess
def test_a_sweep_shows_its_compilation_before_its_workers_start(tmp_path: Path) -> None:
    name, path = fresh_follower(tmp_path)
    table = tmp_path / "t.parquet"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    argv = [sys.executable, "-m", "hotcold", "sweep", "--policy-module", str(path)]
    argv += ["--policy", name, "--sigma", "0,2", "--seeds", "4", "--cycles", "100"]
    argv += ["--workers", "2", "--no-progress", "--out", str(table)]
    out = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=900)
    assert out.returncode == 0, out.stderr
    lines = out.stderr.splitlines()
    # compiled once, in the sweep's own process, before any task went to a worker
    assert (
        lines.count(f"hotcold: compiling {name}'s loop (open field) (once: cached afterwards)") == 1
    )
    assert sum(ln.startswith(f"hotcold: compiled the simulator for {name}") for ln in lines) == 1
    assert len(pd.read_parquet(table)) == 2 * 4


def test_a_closed_stream_stops_the_display_not_the_compilation() -> None:
    """A command run in-process by a test runner leaves its captured stream closed: the
    compilations after it must go on, unshown (numba's events, sent as numba sends them)."""
    from types import SimpleNamespace

    from numba.core import event

    def compiled(name: str):
        fn = SimpleNamespace(__module__="hotcold._generated.loop_x", __name__=name)
        return {"dispatcher": SimpleNamespace(py_func=fn)}

    stream = io.StringIO()
    with compile_progress(stream=stream) as report:
        event.broadcast(
            event.Event("numba:compile", event.EventStatus.START, compiled("run_cycles"))
        )
        shown = stream.getvalue()
        stream.close()
        event.broadcast(event.Event("numba:compile", event.EventStatus.END, compiled("run_cycles")))
    assert shown == "hotcold: compiling loop_x (once: cached afterwards)\n"
    assert [w for w, _ in report.done] == ["loop_x"]
