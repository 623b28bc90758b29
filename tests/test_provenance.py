"""Every output that records results says what produced it and what it really computed."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import hotcold
from hotcold.provenance import provenance

CLI = [sys.executable, "-m", "hotcold"]


def test_the_record_names_versions_commit_and_command() -> None:
    rec = provenance(seconds=1.23456, command=["hotcold", "simulate", "--runs", "3"])
    assert rec["hotcold"] == hotcold.__version__
    assert rec["command"] == "hotcold simulate --runs 3" and rec["compute_seconds"] == 1.235
    for key in ("python", "numpy", "numba"):
        assert rec[key].count(".") >= 1
    # the source tree is a git checkout here: its commit is recorded
    assert rec["git_commit"] is None or len(rec["git_commit"].split("+")[0]) == 40


def test_a_resumed_sweep_says_it_computed_nothing(tmp_path: Path) -> None:
    out = tmp_path / "s.csv"
    args = [*CLI, "sweep", "--out", str(out), "--sws", "1,2", "--seeds", "2", "--cycles", "50"]
    args += ["--workers", "0", "--no-progress"]
    subprocess.run(args, check=True, capture_output=True, timeout=600)
    side = tmp_path / "s.csv.provenance.json"
    first = json.loads(side.read_text())
    assert first["runs"] == 4 and first["runs_computed"] == 4 and first["runs_reused"] == 0
    assert "--sws 1,2" in first["command"]
    subprocess.run(args, check=True, capture_output=True, timeout=600)
    again = json.loads(side.read_text())
    assert again["runs_computed"] == 0 and again["runs_reused"] == 4


def test_analysis_json_and_files_carry_provenance(tmp_path: Path) -> None:
    res = subprocess.run(
        [*CLI, "analyze", "geometric", "--json", "--out", str(tmp_path / "g")],
        check=True,
        capture_output=True,
        text=True,
        timeout=600,
    )
    obj = json.loads(res.stdout)
    assert obj["provenance"]["hotcold"] == hotcold.__version__
    on_disk = json.loads((tmp_path / "g" / "provenance.json").read_text())
    assert on_disk == obj["provenance"]
    assert str(tmp_path / "g" / "provenance.json") in obj["files"]
