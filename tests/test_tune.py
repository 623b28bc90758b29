"""`hotcold tune`: the search against a plain per-candidate reference, halving against the
full search, the paired interval, and the command line."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from hotcold.cli import run as cli_run
from hotcold.experiments.tune import (
    Condition,
    condition_config,
    paired_ci,
    search,
    stage_seeds,
)
from hotcold.policies.adaptive_table import load_table
from hotcold.sim import SimConfig, simulate

BASE = SimConfig.paper(cycles=400)


def test_stage_seeds():
    assert stage_seeds(100) == [12, 24, 48, 96, 100]
    assert stage_seeds(10) == [8, 10]
    assert stage_seeds(5) == [5]
    for n in range(2, 300, 7):
        s = stage_seeds(n)
        assert s[-1] == n and all(a < b for a, b in zip(s, s[1:], strict=False))


def test_paired_ci_is_the_student_t_interval():
    rng = np.random.default_rng(2)
    d = rng.normal(0.3, 1.0, 25)
    m, lo, hi = paired_ci(d)
    r = stats.ttest_1samp(d, 0.0).confidence_interval(0.95)
    assert m == pytest.approx(d.mean())
    assert (lo, hi) == pytest.approx((r.low, r.high))


def test_search_finds_the_known_best():
    """A constructed case whose answer is known: a rotation of 5° barely turns the robot
    away from a cold direction, so φ = 137° must win; the best and runner-up are those of a
    plain loop that runs each candidate alone and averages it."""
    cond = Condition(sigma_db=1.0, robot_speed_kmh=7.2, target_speed_kmh=3.6)
    seeds = list(range(1, 13))
    res = search(BASE, cond, [1, 3], [5.0, 137.0], seeds, halving=False)
    assert res.best[1] == 137.0
    cfg = condition_config(BASE, cond)
    plain = {}
    for s in (1, 3):
        for p in (5.0, 137.0):
            r = simulate(cfg.with_(policy={"sws": s, "phi_deg": p}), seeds)
            plain[(s, p)] = r.columns["avg_distance_m"]
    ranked = sorted(plain, key=lambda c: plain[c].mean())
    assert res.best == ranked[0] and res.runner_up == ranked[1]
    assert res.best_value == pytest.approx(plain[ranked[0]].mean(), rel=1e-12)
    m, lo, hi = paired_ci(plain[ranked[1]] - plain[ranked[0]])
    assert (res.diff_mean, *res.diff_ci) == pytest.approx((m, lo, hi))


def test_halving_finds_the_full_searchs_best_with_less_work():
    cond = Condition(sigma_db=3.0, robot_speed_kmh=7.2, target_speed_kmh=3.6)
    seeds = list(range(1, 41))
    sws, phi = [1, 2, 4, 6, 9], [60.0, 120.0, 137.0, 160.0]
    full = search(BASE, cond, sws, phi, seeds, halving=False)
    half = search(BASE, cond, sws, phi, seeds, halving=True)
    assert half.best == full.best
    assert half.best_value == pytest.approx(full.best_value, rel=1e-12)
    assert half.robot_cycles < full.robot_cycles
    assert half.survivors[-1] < len(full.candidates)


def _run(args):
    return cli_run(args)


def test_cli_writes_a_table_adaptive_loads(tmp_path, capsys):
    out = tmp_path / "t.csv"
    status = _run(
        [
            "tune",
            "--out",
            str(out),
            "--sigma",
            "0,3",
            "--robot-speed",
            "7.2",
            "--sws",
            "1:3",
            "--phi",
            "120,137",
            "--seeds",
            "6",
            "--cycles",
            "200",
        ]
    )
    assert status == 0, capsys.readouterr().err
    table = pd.read_csv(out)
    assert list(table["sigma_db"]) == [0.0, 3.0]
    assert set(table["sws"]) <= {1, 2, 3}
    assert (table["diff_ci_low"] <= table["diff_mean"]).all()
    entries = load_table(out)
    assert len(entries) == 2
    assert (tmp_path / "t.csv.provenance.json").exists()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--sigma", "a,b"], "--sigma"),
        (["--sigma", "6:0"], "start <= stop"),
        (["--sigma", "0:6:0"], "positive step"),
        (["--sws", "1.5,2"], "--sws"),
        (["--phi", "0:1000000:0.001"], "at most"),
        (["--estimator", "nope"], "--estimator"),
        (["--metric", "nope"], "--metric"),
        (["--preset", "nope"], "--preset"),
        (["--seeds", "1"], "--seeds"),
        (["--sigma", "-1"], "sigma_db"),
        (["--phi", "400"], "phi_deg"),
    ],
)
def test_cli_errors(tmp_path, capsys, args, needle):
    status = _run(["tune", "--out", str(tmp_path / "t.csv"), *args])
    err = capsys.readouterr().err
    assert status == 2
    assert needle in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "t.csv").exists()


def test_cli_refuses_a_bad_output(tmp_path, capsys):
    assert _run(["tune", "--out", str(tmp_path / "t.txt")]) == 2
    assert "--out" in capsys.readouterr().err


def test_full_search_through_the_sweep_machinery_equals_the_in_process_search(tmp_path):
    """``run_dask`` (here with ``workers=0``: the sweep's tasks in this process) reduces the
    sweep's per-run table to the same answer as the in-process full search; a second call
    finds every run stored (resumable) and rewrites no part."""
    from hotcold.experiments.tune import run_dask

    cond = Condition(sigma_db=2.0, robot_speed_kmh=10.8, target_speed_kmh=3.6)
    seeds = list(range(1, 9))
    sws, phi = [2, 5], [120.0, 137.0]
    full = search(BASE, cond, sws, phi, seeds, halving=False)
    runs = tmp_path / "runs.parquet"
    table = run_dask(BASE, [cond], sws, phi, seeds, runs, workers=0, progress=False)
    row = table.iloc[0]
    assert (row["sws"], row["phi_deg"]) == full.best
    assert (row["runner_up_sws"], row["runner_up_phi_deg"]) == full.runner_up
    assert row["value"] == pytest.approx(full.best_value, rel=1e-12)
    assert (row["diff_ci_low"], row["diff_ci_high"]) == pytest.approx(full.diff_ci)
    parts = {p: p.stat().st_mtime_ns for p in (tmp_path / "runs.parquet.parts").iterdir()}
    assert parts
    again = run_dask(BASE, [cond], sws, phi, seeds, runs, workers=0, progress=False)
    assert again.equals(table)
    after = {p: p.stat().st_mtime_ns for p in (tmp_path / "runs.parquet.parts").iterdir()}
    assert after == parts  # nothing recomputed or rewritten
