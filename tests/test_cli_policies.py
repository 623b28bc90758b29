"""`hotcold policies`, `--policy-module` and `-O`: a follower written outside the package,
used from the command line, in this process and in a sweep's worker processes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "05_your_follower.py"

pytestmark = pytest.mark.subprocess


def _hotcold(*args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "HOTCOLD_POLICY_MODULES"}
    return subprocess.run(
        [sys.executable, "-m", "hotcold", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )


def test_policies_list_and_show_read_the_registry_and_the_fields() -> None:
    out = _hotcold("policies", "list", "--policy-module", str(EXAMPLE))
    assert out.returncode == 0, out.stderr
    for name in ("hotcold", "trilateration", "static", "particle_filter", "gradient", "side_rise"):
        assert name in out.stdout
    shown = _hotcold("policies", "show", "side_rise", "--policy-module", str(EXAMPLE), "--json")
    assert shown.returncode == 0, shown.stderr
    doc = json.loads(shown.stdout)
    rows = {r["option"]: r for r in doc["options"]}
    assert rows["turn_deg"]["default"] == "30.0" and rows["turn_deg"]["bounds"] == "> 0, <= 180"
    assert rows["turn_deg"]["description"].startswith("turn of the course")
    assert rows["halt_distance_m"]["shared"] and not rows["leg"]["shared"]
    tri = json.loads(_hotcold("policies", "show", "trilateration", "--json").stdout)
    assert "design" in {r["option"] for r in tri["options"]}


def test_simulate_runs_a_users_follower_with_its_options() -> None:
    args = ["simulate", "--policy-module", str(EXAMPLE), "--policy", "side_rise", "--runs", "3"]
    out = _hotcold(*args, "-O", "turn_deg=45", "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["params"]["policy"]["name"] == "side_rise"
    assert doc["params"]["policy"]["turn_deg"] == 45.0
    assert len(doc["runs"]) == 3
    other = json.loads(_hotcold(*args, "-O", "turn_deg=90", "--json").stdout)
    assert [r["avg_distance_m"] for r in other["runs"]] != [
        r["avg_distance_m"] for r in doc["runs"]
    ]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--policy", "sidee_rise"], "unknown follower 'sidee_rise'; did you mean 'side_rise'?"),
        (["--policy", "side_rise", "-O", "turn_deg=500"], "policy.turn_deg"),
        (["--policy", "side_rise", "-O", "trun_deg=5"], "did you mean 'turn_deg'?"),
        (["--policy", "side_rise", "-O", "turn_deg"], "expected KEY=VALUE"),
        (["--policy", "side_rise", "--sws", "3"], "policy.sws: not an option of follower"),
    ],
)
def test_bad_follower_input_is_refused_in_one_line(args: list[str], message: str) -> None:
    out = _hotcold("simulate", "--policy-module", str(EXAMPLE), *args, "--runs", "1")
    assert out.returncode == 2
    assert message in out.stderr
    assert "Traceback" not in out.stderr


def test_a_missing_policy_module_is_named() -> None:
    out = _hotcold("simulate", "--policy-module", "no/such/file.py", "--runs", "1")
    assert out.returncode == 2 and "no/such/file.py" in out.stderr


@pytest.mark.dask
def test_a_sweeps_workers_know_the_users_follower(tmp_path: Path) -> None:
    table = tmp_path / "t.parquet"
    out = _hotcold(
        "sweep",
        "--policy-module",
        str(EXAMPLE),
        "--policy",
        "hotcold,side_rise",
        "--sigma",
        "0,2",
        "--seeds",
        "4",
        "--cycles",
        "200",
        "--workers",
        "2",
        "--no-progress",
        "--out",
        str(table),
    )
    assert out.returncode == 0, out.stderr
    t = pd.read_parquet(table)
    assert len(t) == 2 * 2 * 4 and set(t["policy"]) == {"hotcold", "side_rise"}
    mine = t[t["policy"] == "side_rise"]
    assert mine["turn_deg"].eq(30.0).all() and mine["sws"].isna().all()
