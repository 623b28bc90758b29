"""SIGTERM and SIGHUP stop every long command as Ctrl-C does: the same clean-up and one-line
message, the state saved, exit status 128 + the signal (143, 129), no library warnings, no
half-written files; and a second run on an output that is in use is refused in one line.

Every test synchronises on an event (a line of output, a file appearing), never on a fixed
sleep, and every process has a timeout."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pandas as pd
import pytest

from hotcold.cli.signals import exit_status, stop_signals
from process_helpers import catches

CLI = [sys.executable, "-m", "hotcold"]


def run_cli(args: list[str], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout)


class Running:
    """A command started in its own session, its stderr read as it comes."""

    def __init__(self, args: list[str], cwd: Path) -> None:
        self.proc = subprocess.Popen(
            [*CLI, *args],
            cwd=cwd,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            start_new_session=True,
        )
        self.chunks: list[bytes] = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        for b in iter(lambda: self.proc.stderr.read1(4096), b""):
            self.chunks.append(b)

    @property
    def err(self) -> str:
        return b"".join(self.chunks).decode(errors="replace")

    def wait_for(self, ready: Callable[[], bool], what: str, timeout: float = 300) -> None:
        t0 = time.monotonic()
        while not ready():
            assert self.proc.poll() is None, f"ended before {what}: {self.err[-3000:]}"
            assert time.monotonic() - t0 < timeout, f"no {what} within {timeout} s: {self.err}"
            time.sleep(0.02)

    def stop(self, sig: int, timeout: float = 30) -> tuple[int, float]:
        """Send ``sig`` to the command (not its group: as `timeout` or kill does); return its
        status and the seconds it took to exit; its stderr is then read to the end (every
        process that shares it, multiprocessing's resource tracker included, has ended)."""
        t0 = time.monotonic()
        self.proc.send_signal(sig)
        try:
            status = self.proc.wait(timeout=timeout)
        finally:
            self.kill()
        took = time.monotonic() - t0
        self.reader.join(timeout=60)
        assert not self.reader.is_alive(), "a child process still holds stderr"
        return status, took

    def kill(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=30)


def assert_clean(err: str) -> None:
    for noise in ("Traceback", "leaked semaphore", "UserWarning", "CommClosedError"):
        assert noise not in err, err[-3000:]


def test_stop_signals_raise_keyboardinterrupt_and_are_restored() -> None:
    before = signal.getsignal(signal.SIGTERM)
    with stop_signals() as caught:
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)  # the handler runs at once; never reached
        assert caught.signum == signal.SIGTERM
    assert signal.getsignal(signal.SIGTERM) is before
    assert (exit_status(None), exit_status(signal.SIGTERM), exit_status(signal.SIGHUP)) == (
        130,
        143,
        129,
    )


def test_an_ignored_signal_stays_ignored() -> None:  # nohup
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        with stop_signals():
            assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGHUP, previous)


# 48 settings x 40 seeds, one seed per task (48 runs of 60,000 cycles): long enough that no
# machine finishes before the signal; each task's part is saved as it ends
SWEEP = ["--sws", "1,2,3,4,5,6,7,8", "--sigma", "0,1,2,3,4,5", "--seeds", "40"]
SWEEP += ["--seed-block", "1", "--cycles", "60000"]


def warm_sweep(tmp_path: Path) -> None:
    """Load (or compile) the sweep's code first, so that the signal meets the runs."""
    warm = ["sweep", "--out", str(tmp_path / "warm.csv"), "--seeds", "1", "--cycles", "50"]
    assert run_cli([*warm, "--workers", "0"], tmp_path).returncode == 0


@pytest.mark.parametrize("workers", ["0", "1"])
def test_sigterm_stops_a_sweep_as_ctrl_c_does_and_a_rerun_resumes(
    tmp_path: Path, workers: str
) -> None:
    warm_sweep(tmp_path)
    out = tmp_path / "s.parquet"
    parts = tmp_path / "s.parquet.parts"
    args = ["sweep", "--out", str(out), *SWEEP, "--workers", workers]
    cmd = Running(args, tmp_path)
    try:
        cmd.wait_for(lambda: any(parts.glob("part-*.parquet")), "a saved part")
        status, took = cmd.stop(signal.SIGTERM)
    finally:
        cmd.kill()
    err = cmd.err
    assert status == 143 and took < 10, (status, took, err[-3000:])
    last = err.strip().splitlines()[-1]
    assert re.match(r"hotcold: interrupted by SIGTERM: \d[\d,]* of 1,920 runs are saved", last)
    assert "again to resume" in last
    assert_clean(err)
    assert list(parts.glob("part-*.parquet")) and not list(parts.glob(".*.tmp"))
    assert not Path(f"{out}.lock").exists()  # the output's lock is released
    # the saved parts are kept: a rerun computes only the rest
    short = [*args[:-2], "--workers", "0", "--cycles", "60000"]
    done = run_cli(short, tmp_path)
    assert done.returncode == 0, done.stderr
    assert re.search(r"1,920 runs -> .* \(\d+ computed, [1-9]\d* reused", done.stdout)
    assert len(pd.read_parquet(out)) == 1920


def test_sigterm_before_any_run_leaves_no_parts_folder(tmp_path: Path) -> None:
    warm_sweep(tmp_path)
    out = tmp_path / "s.csv"
    # one task of 48 runs of 2,000,000 cycles: minutes, so nothing is saved before the signal
    args = ["sweep", "--out", str(out), "--sws", "1,2,3,4,5,6,7,8", "--sigma", "0,1,2,3,4,5"]
    args += ["--seeds", "1", "--cycles", "2000000", "--workers", "0"]
    cmd = Running(args, tmp_path)
    try:
        cmd.wait_for(lambda: "0/48" in cmd.err, "the progress bar")
        status, _ = cmd.stop(signal.SIGTERM)
    finally:
        cmd.kill()
    assert status == 143, cmd.err
    assert "hotcold: interrupted by SIGTERM: no run of 48 was finished" in cmd.err
    assert_clean(cmd.err)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["warm.csv", "warm.csv.parts", "warm.csv.provenance.json"]
    )


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
def test_a_signal_stops_simulate_as_ctrl_c_does(tmp_path: Path, sig: int) -> None:
    warm = ["simulate", "--runs", "1", "--cycles", "30", "--radio", "reference"]
    assert run_cli(warm, tmp_path).returncode == 0
    # minutes of work; the command has begun once it handles the signal
    args = ["simulate", "--runs", "1", "--cycles", "100000000", "--radio", "reference"]
    cmd = Running(args, tmp_path)
    try:
        cmd.wait_for(
            lambda: catches(cmd.proc.pid, sig), f"a {signal.Signals(sig).name} handler", 120
        )
        status, took = cmd.stop(sig)
    finally:
        cmd.kill()
    name = signal.Signals(sig).name
    assert status == exit_status(sig) and took < 10, (status, took, cmd.err[-2000:])
    assert f"hotcold: interrupted by {name}" in cmd.err
    assert_clean(cmd.err)


def test_sigterm_stops_follow_and_keeps_its_log(tmp_path: Path) -> None:
    log = tmp_path / "run.csv"
    args = ["follow", "--duration", "0", "--realtime", "1", "--quiet", "--log", str(log)]
    cmd = Running(args, tmp_path)
    try:
        cmd.wait_for(lambda: log.exists() and len(log.read_text().splitlines()) >= 3, "a log")
        status, took = cmd.stop(signal.SIGTERM)
    finally:
        cmd.kill()
    assert status == 143 and took < 10, (status, took, cmd.err)
    assert "hotcold: interrupted by SIGTERM: the drive was stopped; the log is in" in cmd.err
    assert_clean(cmd.err)
    assert (
        log.read_text().splitlines()[-1].split(",")[1:2] == ["stop"]
        or "stop" in (log.read_text().splitlines()[-1])
    )


def test_sigterm_stops_testbed_and_leaves_no_half_written_file(tmp_path: Path) -> None:
    out = tmp_path / "tb"
    warm = ["testbed", "--scenario", "1", "--noise", "normal", "--iterations", "1"]
    assert (
        run_cli([*warm, "--statistics", "0", "--out", str(tmp_path / "w")], tmp_path).returncode
        == 0
    )
    args = ["testbed", "--statistics", "0", "--out", str(out)]
    cmd = Running(args, tmp_path)
    try:  # the outputs are being written (into a staging folder)
        cmd.wait_for(lambda: any(out.glob(".*/samples.csv")), "the first output")
        status, _ = cmd.stop(signal.SIGTERM)
    finally:
        cmd.kill()
    assert status == 143, cmd.err
    assert "hotcold: interrupted by SIGTERM: no file was written" in cmd.err
    assert_clean(cmd.err)
    assert not out.exists() or list(out.iterdir()) == []


def test_a_second_sweep_on_an_output_in_use_stops_in_one_line(tmp_path: Path) -> None:
    warm_sweep(tmp_path)
    out = tmp_path / "s.parquet"
    lock = tmp_path / "s.parquet.lock"
    args = ["sweep", "--out", str(out), *SWEEP, "--workers", "0"]
    first = Running(args, tmp_path)
    try:
        first.wait_for(lambda: lock.exists() and lock.read_text().strip(), "the lock")
        assert lock.read_text().split()[0] == str(first.proc.pid)
        second = run_cli([*args[:-2], "--workers", "1"], tmp_path, timeout=120)
        assert second.returncode == 2, second.stderr
        lines = [ln for ln in second.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1, second.stderr
        assert "in use by another hotcold run" in lines[0] and f"pid {first.proc.pid}" in lines[0]
        assert_clean(second.stderr + second.stdout)
        status, _ = first.stop(signal.SIGTERM)
    finally:
        first.kill()
    assert status == 143, first.err
    assert not lock.exists()  # released on the way out


def test_a_stale_lock_of_a_killed_run_is_taken_over(tmp_path: Path) -> None:
    out = tmp_path / "s.csv"
    lock = tmp_path / "s.csv.lock"
    lock.write_text("999999999 elsewhere 2020-01-01T00:00:00+0000\n")  # held by no process
    args = ["sweep", "--out", str(out), "--seeds", "1", "--cycles", "50", "--workers", "0"]
    res = run_cli([*args, "--no-progress"], tmp_path)
    assert res.returncode == 0, res.stderr
    assert out.exists() and not lock.exists()


def test_reproduce_on_a_folder_in_use_exits_2_at_once(tmp_path: Path, capsys) -> None:
    from hotcold.cli import run
    from hotcold.experiments.lock import output_lock

    out = tmp_path / "r"
    with output_lock(out, "reproduce folder"):  # as another run would hold it
        status = run(["reproduce", "--out", str(out), "--quick", "--workers", "0"])
    err = capsys.readouterr().err
    assert status == 2 and "in use by another hotcold run" in err, err
    assert f"pid {os.getpid()}" in err and not out.exists()


def test_no_dashboard_port_warning_when_another_cluster_holds_8787(tmp_path: Path) -> None:
    import socket

    holder = socket.socket()
    try:
        try:  # as another Dask cluster's dashboard would (if none holds it already)
            holder.bind(("127.0.0.1", 8787))
            holder.listen()
        except OSError:
            pass
        args = ["sweep", "--out", str(tmp_path / "s.csv"), "--seeds", "2", "--cycles", "50"]
        res = run_cli([*args, "--workers", "1", "--no-progress"], tmp_path, timeout=300)
    finally:
        holder.close()
    assert res.returncode == 0, res.stderr
    assert "8787" not in res.stderr and "UserWarning" not in res.stderr, res.stderr
