"""The command line's error boundary: every bad input exits 2 with one line that names it,
no traceback, and nothing written; Ctrl-C exits 130 within two seconds; memory stays
bounded whatever --runs is."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from process_helpers import catches

CLI = [sys.executable, "-m", "hotcold"]


def run_cli(args: list[str], cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout)


def files_under(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*"))


# (arguments, text the one-line message must contain); {tmp} is a scratch folder
BAD_INPUTS = [
    (["simulate", "--sws", "0"], "--sws"),
    (["simulate", "--sigma", "nan"], "--sigma"),
    (["simulate", "--phi", "360"], "--phi"),
    (["simulate", "--runs", "0"], "--runs"),
    (["simulate", "--runs", "1e3"], "'--runs': '1e3' is not a whole number"),
    (["simulate", "--sigma", "x"], "'--sigma': 'x' is not a number"),
    (["simulate", "--policy", "nope"], "--policy"),
    (["simulate", "--config", "{tmp}/list.json"], "top level must be an object"),
    (["simulate", "--config", "{tmp}/null.json"], "top level must be an object"),
    (["simulate", "--config", "{tmp}/nan.toml"], "robot.start.0"),
    (["simulate", "--config", "{tmp}/huge.toml"], "robot.start.0"),
    (["simulate", "--config", "{tmp}/typo.toml"], "did you mean 'sigma_db'"),
    (["simulate", "--nope"], "--nope"),
    (["sweep", "--out", "{tmp}/o/s.csv", "--sws", "0"], "--sws"),
    (["sweep", "--out", "{tmp}/o/s.csv", "--sigma", "-2"], "--sigma"),
    (["sweep", "--out", "{tmp}/o/s.csv", "--sigma", "nan"], "--sigma"),
    (["sweep", "--out", "{tmp}/o/s.csv", "--sws", "inf"], "--sws"),
    (["sweep", "--out", "{tmp}/o/s.csv", "--robot-speed", "0"], "--robot-speed"),
    (["sweep", "--out", "{tmp}/o/s.csv", "--kalman-r", "0", "--estimator", "kalman"], "--kalman-r"),
    (["sweep", "--out", "{tmp}/o/s.csv", "--grid", "{tmp}/grid_sws.json"], "'sws'"),
    (["sweep", "--out", "{tmp}/o/s.csv", "--grid", "{tmp}/grid_typo.json"], "sigm"),
    (["sweep", "--out", "{tmp}/o/s.csv", "--grid", "{tmp}/list.json"], "--grid"),
    # one list grammar (hotcold.cli.lists): empty items and lists named, ranges accepted
    (
        ["sweep", "--out", "{tmp}/o/s.csv", "--sigma", "1,,2"],
        "--sigma: '1,,2': item 2 of 3 is empty",
    ),
    (["sweep", "--out", "{tmp}/o/s.csv", "--sws", "1,"], "--sws: '1,': item 2 of 2 is empty"),
    (["sweep", "--out", "{tmp}/o/s.csv", "--sws", "3:1"], "a range needs start <= stop"),
    (["sweep", "--out", "{tmp}/o/s.csv", "--grid", "{tmp}/grid_empty.json"], "grid key 'sigma_db'"),
    (
        ["sweep", "--out", "{tmp}/o/s.csv", "--grid", "{tmp}/grid_twice.json"],
        "'sigma_db' and 'sigma'",
    ),
    (["tune", "--out", "{tmp}/o/t.csv", "--sws", "1,,2"], "--sws: '1,,2': item 2 of 3 is empty"),
    (["tune", "--out", "{tmp}/o/t.csv", "--sigma", "1e3x"], "'1e3x' is not a finite number"),
    (["sweep", "--out", "{tmp}/o/s.txt"], "--out"),
    (["sweep", "--out", "{tmp}"], "--out"),
    (["sweep", "--out", "{tmp}/afile/s.csv"], "--out"),
    (["sweep", "--out", ""], "--out"),
    (["sweep", "--out", "{tmp}/o/s.csv", "--scheduler", "tcp://127.0.0.1:1"], "scheduler"),
    (["sweep", "--out", "{tmp}/o/s.csv", "--scheduler", "not an address"], "--scheduler"),
    (["reproduce", "--out", "{tmp}/afile"], "--out"),
    (["reproduce", "--out", ""], "--out"),
    (["reproduce", "--quick", "--seeds", "7", "--out", "{tmp}/o"], "--seeds"),
    (["analyze", "geometric", "--step", "1e308", "--out", "{tmp}/o"], "--step"),
    (["analyze", "geometric", "--phi", "0", "--out", "{tmp}/o"], "--phi"),
    (
        ["analyze", "numerical", "--phi-min", "1", "--phi-max", "359", "--eps-max", "359"],
        "--phi-min",
    ),
    (["analyze", "exhaustive", "--phi-min", "200", "--phi-max", "100"], "--phi-min"),
    (["analyze", "convergence", "--phi", "180"], "--phi"),
    (["analyze", "convergence", "--phi", "90"], "--phi"),
    (["analyze", "convergence", "--cases", "100000000"], "--cases"),
    (["analyze", "exhaustive", "--out", "{tmp}/afile"], "--out"),
    (["tune", "--out", "{tmp}/o/t.csv", "--phi", "400"], "value for --phi: policy.phi_deg"),
    (["tune", "--out", "{tmp}/o/t.csv", "--target-speed", "0"], "value for --target-speed: "),
    (["testbed", "--scenario", "4"], "--scenario"),
    (["testbed", "--out", "{tmp}/afile"], "--out"),
]

# the IoT commands (issue 18, item 7); {busy} is a port something listens on already
IOT_BAD_INPUTS = [
    (["node", "--keys", "{tmp}/binary.json", "--no-announce"], "key file"),
    (
        [
            "node",
            "--keys",
            "{tmp}/keys.json",
            "--http",
            "127.0.0.1:{busy}",
            "--no-announce",
            "--listen-udp",
            "127.0.0.1:0",
        ],
        "--http",
    ),  # fmt: skip
    (["tokens", "create", "x", "--db", "{tmp}/notdb.db"], "notdb.db is not an SQLite database"),
    (["biospace", "--peer", "ftp://x", "--token-file", "{tmp}/token", "--no-discovery"], "--peer"),
    (
        ["biospace", "--http", "127.0.0.1:{busy}", "--token-file", "{tmp}/token", "--no-discovery"],
        "--http",
    ),  # fmt: skip
    (["follow", "--rssi", "node:http://127.0.0.1:99999/"], "--rssi"),
    (["follow", "--rssi", "node:http://127.0.0.1:0/"], "--rssi"),
    (["demo", "--http", "127.0.0.1:{busy}"], "--http"),
    (
        ["platform", "--id", "P1", "--key-file", "{tmp}/keys.json", "--bind", "x", "--count", "1"],
        "--bind",
    ),  # fmt: skip
    (
        [
            "platform",
            "--id",
            "P1",
            "--key-file",
            "{tmp}/keys.json",
            "--bind",
            "192.0.2.1",
            "--count",
            "1",
        ],
        "--bind: cannot send from 192.0.2.1",
    ),  # fmt: skip
    (
        ["node", "--keys", "{tmp}/keys.json", "--max-streams-per-token", "0"],
        "--max-streams-per-token",
    ),  # fmt: skip
    (
        ["biospace", "--token-file", "{tmp}/token", "--max-streams-per-token", "0"],
        "--max-streams-per-token",
    ),  # fmt: skip
]
BAD_INPUTS += IOT_BAD_INPUTS


@pytest.fixture(scope="module")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("bad")
    (tmp / "list.json").write_text("[1, 2, 3]")
    (tmp / "null.json").write_text("null")
    (tmp / "nan.toml").write_text("[robot]\nstart = [nan, 0]\n")
    (tmp / "huge.toml").write_text("[robot]\nstart = [1e308, 1e308]\n")
    (tmp / "typo.toml").write_text("[radio]\nsigma_d = 2\n")
    (tmp / "grid_sws.json").write_text(json.dumps({"sws": [0]}))
    (tmp / "grid_typo.json").write_text(json.dumps({"overrides": {"radio": {"sigm": 3}}}))
    (tmp / "grid_empty.json").write_text(json.dumps({"sigma_db": []}))
    (tmp / "grid_twice.json").write_text(json.dumps({"sigma_db": [1], "sigma": [2]}))
    (tmp / "afile").write_text("not a folder")
    (tmp / "binary.json").write_bytes(bytes(range(256)))
    (tmp / "binary.json").chmod(0o600)
    (tmp / "notdb.db").write_text("a text file, not an SQLite database\n")
    (tmp / "token").write_text("hct_not_a_real_token\n")
    from hotcold.iot.keys import add_platform

    add_platform(tmp / "keys.json", "P1")
    return tmp


@pytest.fixture(scope="module")
def busy_port():
    """A TCP port on 127.0.0.1 that something listens on for the whole module."""
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen()
        yield str(sock.getsockname()[1])


@pytest.mark.parametrize(("args", "names"), BAD_INPUTS, ids=lambda v: " ".join(v)[:60])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(
    args: list[str], names: str, scratch: Path, tmp_path: Path, busy_port: str
) -> None:
    before = files_under(scratch)
    argv = [a.replace("{tmp}", str(scratch)).replace("{busy}", busy_port) for a in args]
    started = time.monotonic()
    res = run_cli(argv, cwd=tmp_path)
    assert time.monotonic() - started < 60  # refused at once, not after a start (demo)
    lines = [
        ln
        for ln in res.stderr.splitlines()
        if ln.strip() and "%|" not in ln and not ln.startswith("hotcold: compil")
    ]
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr + res.stdout
    assert "starting" not in res.stdout  # refused before anything starts (demo)
    assert len(lines) == 1, res.stderr
    assert "error" in lines[0] and names in lines[0]
    assert files_under(scratch) == before  # no output folder, no parts, no figures
    assert files_under(tmp_path) == []  # nothing in the working directory either


def test_follow_says_when_its_node_never_answered(tmp_path: Path) -> None:
    import socket

    with socket.socket() as closed:  # bound, not listening: connections are refused
        closed.bind(("127.0.0.1", 0))
        url = f"http://127.0.0.1:{closed.getsockname()[1]}/"
        res = subprocess.run(
            [*CLI, "follow", "--rssi", f"node:{url}", "--duration", "1.5", "--quiet"],
            cwd=tmp_path, capture_output=True, text=True, timeout=120,
            env={**os.environ, "HOTCOLD_NODE_TOKEN": "hct_x"},
        )  # fmt: skip
    assert "Traceback" not in res.stderr
    assert f"warning: --rssi: node {url} never answered" in res.stderr, res.stderr
    assert "Connection refused" in res.stderr


def test_help_shows_every_unit_and_default(tmp_path: Path) -> None:
    out = run_cli(["simulate", "--help"], cwd=tmp_path).stdout
    flat = " ".join(out.split())
    for text in ("[dB]", "[km/h]", "[degrees]", "[m]", "[dB²]", "[default: 137.0]"):
        assert text in flat, text
    version = run_cli(["--version"], cwd=tmp_path)
    assert version.returncode == 0 and version.stdout.startswith("hotcold ")


def test_sweep_help_names_the_grid_keys_and_every_follower(tmp_path: Path) -> None:
    from importlib.metadata import entry_points

    from hotcold.policies.follower import ENTRY_POINT_GROUP

    flat = " ".join(run_cli(["sweep", "--help"], cwd=tmp_path).stdout.split())
    for key in ("sigma_db (--sigma)", "robot_speed_kmh (--robot-speed)", "sws (--sws)"):
        assert key.replace(" ", "") in flat.replace(" ", ""), key
    # the installed followers (a follower another test registered in this process is not
    # known to the command's own process)
    for name in (ep.name for ep in entry_points(group=ENTRY_POINT_GROUP)):
        assert name in flat.split("--policy-module")[0].split("--policy ")[-1], name
    assert "(default: reference)" in flat and "(default: the preset's, 2000)" in flat


@pytest.mark.parametrize("group", [[], ["analyze"], ["client"], ["keys"], ["tokens"]])
def test_command_lists_say_what_each_command_does_in_full(group, tmp_path: Path) -> None:
    """A command list's one-liners are whole: none is cut off with '...'."""
    out = run_cli([*group, "--help"], cwd=tmp_path).stdout
    commands = out.split("Commands:", 1)[1].strip().splitlines()
    assert commands
    for line in commands:
        name, _, text = line.strip().partition(" ")
        assert text.strip() and not text.rstrip().endswith("..."), line


def test_runs_at_the_advertised_maximum_stay_within_the_memory_bound(tmp_path: Path) -> None:
    """1,000,000 runs (the --runs maximum) of 10 cycles: blocks keep the peak far below the
    50 GB that one array per run per cycle needed; the docs state 500 MB."""
    # warm the compiled-code cache first: compiling is a one-time cost of up to ~1 GB that does
    # not grow with the number of runs
    # (3000 runs of 30 cycles take the parallel path, as the 1,000,000 runs do)
    warm = run_cli(["simulate", "--runs", "3000", "--cycles", "30"], cwd=tmp_path, timeout=600)
    assert warm.returncode == 0, warm.stderr
    code = (
        "import re, sys; from hotcold.cli import run; "
        "rc = run(['simulate', '--runs', '1000000', '--cycles', '10', '--json']); "
        # VmHWM: this process's own peak (getrusage would also count the memory of the
        # pytest process it was forked from, before the exec)
        "hwm = re.search(r'VmHWM:\\s+(\\d+)', open('/proc/self/status').read()).group(1); "
        "print('PEAK', hwm, file=sys.stderr); "
        "sys.exit(rc)"
    )
    with open(os.devnull, "w") as sink:
        res = subprocess.run(
            [sys.executable, "-c", code],
            cwd=tmp_path,
            stdout=sink,
            stderr=subprocess.PIPE,
            text=True,
            timeout=300,
        )
    assert res.returncode == 0, res.stderr
    peak_kib = int(res.stderr.split("PEAK")[-1].split()[0])
    assert peak_kib < 500 * 1024, res.stderr[-2000:]


#: how long a command may take to show that it is working (a first compilation included)
READY_WITHIN_S = 400


def interrupt(
    args: list[str],
    cwd: Path,
    ready: str,
    warm: list[str] | None = None,
    group: bool = False,
    sig: int = signal.SIGINT,
):
    """Start ``args``, wait until it has loaded, its stderr matches ``ready`` and 1.5 s have
    passed, send ``sig``, SIGINT by default (to its whole process group with ``group``, as
    Ctrl-C in a terminal does, so Dask's worker processes get it too), and return (status,
    seconds from the signal to the one-line message, stderr); the process must also have
    exited within 5 s."""
    if warm is not None:  # compile or load the cache first, so that the run starts at once
        run_cli(warm, cwd=cwd, timeout=600)
    proc = subprocess.Popen(
        [*CLI, *args],
        cwd=cwd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=group,
    )
    seen: list[bytes] = []
    said: list[float] = []  # when the one-line message arrived

    def read() -> None:
        for b in iter(lambda: proc.stderr.read(1), b""):
            seen.append(b)
            if b == b"\n" and not said and b"hotcold: interrupted" in b"".join(seen[-400:]):
                said.append(time.monotonic())

    reader = threading.Thread(target=read)
    reader.start()
    t0 = time.monotonic()
    while time.monotonic() - t0 < READY_WITHIN_S:
        text = b"".join(seen).decode(errors="replace")
        # the command line has loaded (it handles SIGTERM) and its output says it is working
        started = catches(proc.pid, signal.SIGTERM) and re.search(ready, text)
        if started and time.monotonic() - t0 > 1.5:
            break
        assert proc.poll() is None, f"finished before it could be interrupted: {text}"
        time.sleep(0.05)
    else:  # never signal a command that has not shown it is working: the test would prove nothing
        proc.kill()
        proc.wait()
        reader.join(timeout=10)
        pytest.fail(f"{args[0]} did not show {ready!r} within {READY_WITHIN_S} s: {text[-2000:]}")
    if group:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    t1 = time.monotonic()
    try:
        proc.wait(timeout=30)
    finally:
        proc.kill()
    exited = time.monotonic() - t1
    reader.join(timeout=10)
    # what the user waits for is the message (the process then tears down its libraries)
    elapsed = (said[0] - t1) if said else exited
    assert exited < 5.0, exited
    return proc.returncode, elapsed, b"".join(seen).decode(errors="replace")


def test_ctrl_c_stops_simulate(tmp_path: Path) -> None:
    status, elapsed, err = interrupt(
        ["simulate", "--runs", "20000", "--cycles", "200000", "--radio", "reference"],
        tmp_path,
        ready="",
        warm=["simulate", "--runs", "300", "--cycles", "300", "--radio", "reference"],
    )
    assert status == 130 and elapsed < 2.0, (elapsed, err)
    assert "interrupted" in err and "Traceback" not in err


#: Ctrl-C, and a process manager's stop (SIGTERM, as `timeout`, systemd or a batch
#: scheduler sends it): the same clean stop, exit 130 or 143
STOPS = pytest.mark.parametrize(
    ("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"]
)


@STOPS
def test_ctrl_c_stops_analyze_exhaustive(tmp_path: Path, sig: int, status: int) -> None:
    got, elapsed, err = interrupt(
        ["analyze", "exhaustive", "--phi-min", "1", "--phi-max", "359", "--json"],
        tmp_path,
        ready="",
        warm=["analyze", "exhaustive", "--phi-min", "135", "--phi-max", "135", "--json"],
        sig=sig,
    )
    assert got == status and elapsed < 2.0, (got, elapsed, err)
    assert "Traceback" not in err and "hotcold: interrupted" in err


@pytest.mark.parametrize("workers", ["0", "1"])
def test_ctrl_c_stops_a_sweep_and_a_rerun_resumes_it(tmp_path: Path, workers: str) -> None:
    out = tmp_path / "s.parquet"
    args = ["sweep", "--out", str(out), "--sws", "1,2,3,4,5,6,7,8", "--sigma", "0,1,2,3,4,5"]
    # 115,200,000 robot-cycles: long enough that no machine finishes before the signal
    args += ["--seeds", "40", "--seed-block", "2", "--cycles", "60000", "--workers", workers]
    # once runs have been saved (a Ctrl-C before the first one saves nothing, and says so;
    # on Dask a Ctrl-C while the workers start up reaches their imports)
    ready = r"[1-9]\d*/1920"
    # the sweep's compiled code is loaded from the cache, not compiled under the signal
    warm = ["sweep", "--out", str(tmp_path / "warm.parquet"), "--seeds", "2", "--cycles", "50"]
    status, elapsed, err = interrupt(
        args, tmp_path, ready=ready, group=workers != "0", warm=[*warm, "--workers", "0"]
    )
    assert status == 130 and elapsed < 2.0, (elapsed, err)
    assert "runs are saved" in err and "again to resume" in err and "Traceback" not in err
    assert len(err.strip().splitlines()[-1]) < 300
    assert run_cli([*args[:-2], "--workers", "0"], cwd=tmp_path, timeout=600).returncode == 0
    resumed = pd.read_parquet(out)
    fresh_out = tmp_path / "fresh.parquet"
    fresh = [*args[:-2], "--workers", "0"]
    fresh[2] = str(fresh_out)
    assert run_cli(fresh, cwd=tmp_path, timeout=600).returncode == 0
    pd.testing.assert_frame_equal(resumed, pd.read_parquet(fresh_out))


@STOPS
def test_ctrl_c_stops_reproduce(tmp_path: Path, sig: int, status: int) -> None:
    got, elapsed, err = interrupt(
        ["reproduce", "--out", str(tmp_path / "r"), "--workers", "0", "--phi-grid-only"],
        tmp_path,
        # runs have completed: everything is compiled or loaded and the sweep is computing
        ready=r"reproduce: .*\| *[1-9][0-9]*/[0-9]+ \[",
        # warm both kernels: blocks of 2 seeds x 256 settings x 300 cycles run in parallel,
        # as the 50-seed run does (a first compile cannot be interrupted within 2 s)
        warm=[
            "reproduce",
            "--quick",
            "--cycles",
            "300",
            "--workers",
            "0",
            "--phi-grid-only",
            "--no-progress",
            "--out",
            str(tmp_path / "warm"),
        ],
        sig=sig,
    )
    assert got == status and elapsed < 2.0, (got, elapsed, err[-3000:])
    assert "again to resume" in err and "Traceback" not in err


@pytest.mark.timeout(2 * READY_WITHIN_S + 120)
def test_sigterm_stops_tune_and_compare_as_ctrl_c_does(tmp_path: Path) -> None:
    """The two remaining long commands, stopped by a process manager once they compute: the
    same one-line message as Ctrl-C (what was kept, how to go on), exit 143."""
    # tune in this process says nothing until a condition is tuned, then one line each: the
    # signal comes 1.5 s after the first of seven (each takes seconds on any machine)
    tune = ["tune", "--out", str(tmp_path / "t.csv"), "--sigma", "0,1,2,3,4,5,6"]
    tune += ["--seeds", "200", "--cycles", "20000", "--workers", "0"]
    tuned = r"(?m)^σ \d+ dB, robot"
    # compare compiles every follower, then its progress bar counts runs
    compare = ["compare", "--out", str(tmp_path / "c"), "--seeds", "400", "--workers", "0"]
    compare += ["--no-costs"]
    counted = r"\| *[1-9]\d*/\d+ \["
    for args, ready in ((tune, tuned), (compare, counted)):
        status, elapsed, err = interrupt(args, tmp_path, ready=ready, sig=15)
        assert status == 143 and elapsed < 2.0, (args[0], status, elapsed, err[-2000:])
        assert "hotcold: interrupted by SIGTERM" in err and "again" in err, err[-2000:]
        assert "Traceback" not in err and "UserWarning" not in err
