"""``hotcold follow`` end to end: a simulated follow with its log, the replay of that log
making the same decisions, and every bad argument refused with one line (exit 2)."""

from __future__ import annotations

import csv
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

import hotcold

CLI = [sys.executable, "-m", "hotcold", "follow"]
# the package under test, whatever the working folder of the command
ENV = {**os.environ, "PYTHONPATH": str(Path(hotcold.__file__).resolve().parents[1])}
DECISION = ("move", "turn_rad", "heading_rad", "halted", "indication", "window", "window_dbm")


def follow(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*CLI, *args], cwd=cwd, env=ENV, capture_output=True, text=True, timeout=300
    )


def reading_rows(path: Path) -> list[dict]:
    rows = list(csv.DictReader(path.open()))
    return [r for r in rows if r["event"] in ("ok", "lost", "missing", "rejected")]


def test_a_simulated_follow_and_the_replay_of_its_log(tmp_path: Path) -> None:
    log = tmp_path / "run.csv"
    p = follow(["--rssi", "sim", "--duration", "10", "--sigma", "4", "--log", str(log)], tmp_path)
    assert p.returncode == 0, p.stderr
    assert "stopped: duration after 10.0 s (20 periods)" in p.stdout
    assert "drive stopped: yes" in p.stdout and "final distance to the target" in p.stdout
    rows = reading_rows(log)
    assert len(rows) == 20 and rows[0]["received_s"] == "0.0"
    assert all(r["distance_m"] for r in rows)  # the simulated world knows the truth
    assert list(csv.DictReader(log.open()))[-1]["event"] == "stop"

    again = tmp_path / "replayed.csv"
    p = follow(["--rssi", f"replay:{log}", "--log", str(again), "--quiet"], tmp_path)
    assert p.returncode == 0, p.stderr
    assert "source lost: replay" in p.stdout and "ended after 20 readings" in p.stdout
    replayed = reading_rows(again)
    assert len(replayed) == len(rows)
    for a, b in zip(rows, replayed, strict=True):
        assert [a[c] for c in DECISION] == [b[c] for c in DECISION]
        assert (a["rssi_dbm"], a["event"]) == (b["rssi_dbm"], b["event"])
    assert not any(r["distance_m"] for r in replayed)  # a replay knows no truth


def test_the_prototype_preset_follows(tmp_path: Path) -> None:
    log = tmp_path / "p.csv"
    p = follow(
        [
            "--rssi",
            "sim",
            "--preset",
            "prototype",
            "--duration",
            "30",
            "--sigma",
            "6",
            "--log",
            str(log),
            "--quiet",
        ],
        tmp_path,
    )
    assert p.returncode == 0, p.stderr
    windows = {r["window"] for r in reading_rows(log)}
    assert {"open", "closed"} <= windows


iot_missing = importlib.util.find_spec("hotcold.iot") is None


def has(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:
        return False


# (arguments, text the one-line message must contain)
BAD = [
    (["--rssi", "radio"], "not one of sim, replay:FILE"),
    (["--rssi", "replay:"], "needs its argument"),
    (["--rssi", "replay:{tmp}/none.csv"], "is not a file"),
    (["--rssi", "replay:{tmp}/bad.csv"], "line 2: rssi_dbm 'loud' is not a number"),
    (["--rssi", "ble:not-an-address"], "not a Bluetooth address"),
    (["--rssi", "node:ftp://127.0.0.1/x"], "not an http:// or https:// URL"),
    (["--rssi", "sim", "--drive", "ev3"], "needs --drive sim"),
    (["--drive", "tank"], "--drive"),
    (["--sws", "0"], "--sws"),
    (["--phi", "360"], "--phi"),
    (["--halt-dbm", "nan"], "--halt-dbm"),
    (["--halt-dbm", "30"], "--halt-dbm"),
    (["--duration", "-1"], "--duration"),
    (["--speed", "0"], "--speed"),
    (["--memory", "1"], "--memory"),
    (["--stale-periods", "0"], "--stale-periods"),
    (["--log", "{tmp}/run.txt"], "must end in .csv"),
    (["--log", "{tmp}/afile/run.csv"], "--log"),
    (["--config", "{tmp}/typo.toml"], "did you mean"),
    (["--preset", "nope"], "--preset"),
]
if not has("digi.xbee"):
    BAD.append((["--rssi", "xbee:/dev/ttyUSB0", "--drive", "sim"], "pip install 'hotcold[xbee]'"))
if not has("bleak"):
    BAD.append((["--rssi", "ble:AA:BB:CC:DD:EE:FF"], "pip install 'hotcold[ble]'"))
if not has("ev3dev2"):
    BAD.append(
        (["--rssi", "replay:{tmp}/good.csv", "--drive", "ev3"], "pip install 'hotcold[ev3]'")
    )
if iot_missing:
    BAD.append((["--rssi", "node:http://127.0.0.1:9/"], "IoT layer"))


@pytest.mark.parametrize("args, message", BAD)
def test_a_bad_argument_is_one_line_and_exit_2(tmp_path: Path, args, message) -> None:
    (tmp_path / "bad.csv").write_text("time_s,rssi_dbm\n0,loud\n")
    (tmp_path / "good.csv").write_text("time_s,rssi_dbm\n0,-60\n")
    (tmp_path / "afile").write_text("")
    (tmp_path / "typo.toml").write_text("[radio]\nsigma = 2\n")
    p = follow([a.replace("{tmp}", str(tmp_path)) for a in args], tmp_path)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], p.stderr
    assert "Traceback" not in p.stderr and not (tmp_path / "run.csv").exists()


def test_a_stale_source_exits_with_the_fault_status(tmp_path: Path) -> None:
    # a replay of lost packets only: no valid reading, so the stale stop ends the run
    (tmp_path / "lost.csv").write_text(
        "time_s,rssi_dbm\n" + "".join(f"{k / 2},\n" for k in range(20))
    )
    p = follow(
        ["--rssi", f"replay:{tmp_path}/lost.csv", "--stale-periods", "4", "--quiet"], tmp_path
    )
    assert p.returncode == 3, p.stderr
    assert "stopped: stale: no valid reading for 4 periods (2 s)" in p.stdout
    assert "drive stopped: yes" in p.stdout
