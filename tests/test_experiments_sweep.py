"""Sweeps: grid expansion, tidy rows, split-independence, Dask with 1 and 2 workers, resume."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from hotcold.cli import app
from hotcold.experiments import Grid, expand, run_sweep
from hotcold.experiments.sweep import parts_dir, plan_tasks, read_parts
from hotcold.sim import SimConfig, simulate

CYCLES = 200


def _grid(seeds: int = 6) -> list[Grid]:
    return [
        Grid(
            preset=["reference", "paper"],
            sws=[2, 4],
            sigma_db=[0.0, 3.0],
            seeds=list(range(1, seeds + 1)),
            cycles=CYCLES,
        ),
        Grid(
            policy=["trilateration", "static"],
            sws=[2, 4],  # irrelevant to these policies: collapsed
            sigma_db=[3.0],
            seeds=list(range(1, seeds + 1)),
            cycles=CYCLES,
        ),
    ]


def _sorted(df: pd.DataFrame) -> pd.DataFrame:
    return df.sort_values(["point_key", "seed"]).reset_index(drop=True)


def test_grid_expands_collapses_and_keys_are_stable() -> None:
    points = expand(_grid())
    assert len(points) == 2 * 2 * 2 + 2  # trilateration/static ignore the SWS axis
    assert len({p.key for p in points}) == len(points)
    assert [p.key for p in expand(_grid())] == [p.key for p in points]
    ekf = Grid(estimator=["mean", "kalman"], kalman_r=[1.0, 4.0], seeds=[1]).points()
    assert len(ekf) == 3  # R only varies the Kalman estimator
    assert {p.config.policy.variant for p in points if p.preset == "paper"} == {"algorithm1"}


def test_rows_carry_every_parameter_and_match_simulate(tmp_path: Path) -> None:
    table = run_sweep(_grid(3), tmp_path / "t.parquet", workers=0, progress=False)
    assert len(table) == 10 * 3 and not table.duplicated(["point_key", "seed"]).any()
    for col in (
        "preset",
        "policy",
        "sws",
        "phi_deg",
        "sigma_db",
        "robot_speed_kmh",
        "estimator",
        "kalman_r",
        "radio_model",
        "seed",
        "avg_distance_m",
        "cycles_in_range",
        "cycles_in_halt",
        "decisions",
        "correct_decisions",
    ):
        assert col in table.columns
    row = table[
        (table.preset == "reference")
        & (table.policy == "hotcold")
        & (table.sws == 4)
        & (table.sigma_db == 3.0)
    ]
    cfg = SimConfig.reference(cycles=CYCLES, radio={"sigma_db": 3.0}, policy={"sws": 4})
    direct = simulate(cfg, seeds=[1, 2, 3]).runs
    assert row["avg_distance_m"].tolist() == direct["avg_distance_m"].tolist()
    assert row["cycles_in_halt"].tolist() == direct["cycles_in_halt"].tolist()
    assert pd.read_parquet(tmp_path / "t.parquet").equals(table)


def test_split_does_not_change_results(tmp_path: Path) -> None:
    a = run_sweep(_grid(), tmp_path / "a.parquet", workers=0, seed_block=1, progress=False)
    b = run_sweep(
        _grid(), tmp_path / "b.csv", workers=0, seed_block=4, max_configs=3, progress=False
    )
    pd.testing.assert_frame_equal(
        a.drop(columns="halt_dbm"), b.drop(columns="halt_dbm"), check_dtype=False
    )
    assert len(plan_tasks(expand(_grid()), seed_block=1)) > len(
        plan_tasks(expand(_grid()), seed_block=4)
    )


def test_dask_one_worker_via_scheduler_and_two_workers_agree(tmp_path: Path) -> None:
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        one = run_sweep(
            _grid(),
            tmp_path / "one.parquet",
            scheduler=cluster.scheduler_address,
            seed_block=2,
            progress=False,
        )
    two = run_sweep(_grid(), tmp_path / "two.parquet", workers=2, seed_block=3, progress=False)
    inproc = run_sweep(_grid(), tmp_path / "in.parquet", workers=0, progress=False)
    pd.testing.assert_frame_equal(one, two)
    pd.testing.assert_frame_equal(one, inproc)


def test_killed_sweep_resumes_to_the_identical_table(tmp_path: Path) -> None:
    out = tmp_path / "k.parquet"
    args = [
        sys.executable,
        "-c",
        "from hotcold.cli import main; main()",
        "sweep",
        "--out",
        str(out),
        "--preset",
        "reference,paper",
        "--sws",
        "1,3,5",
        "--sigma",
        "0,2",
        "--seeds",
        "8",
        "--cycles",
        str(CYCLES),
        "--workers",
        "1",
        "--seed-block",
        "1",
        "--no-progress",
        "--crash-after",
        "3",
    ]
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.run(args, capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == -9, proc.stderr[-2000:]
    assert not out.exists()
    partial = read_parts(parts_dir(out))
    assert partial is not None and len(partial) == 3 * 12  # 3 tasks of 12 settings x 1 seed
    grid = Grid(
        preset=["reference", "paper"],
        sws=[1, 3, 5],
        sigma_db=[0.0, 2.0],
        seeds=list(range(1, 9)),
        cycles=CYCLES,
    )
    computed: list[int] = []
    resumed = run_sweep(
        grid,
        out,
        workers=0,
        seed_block=1,
        progress=False,
        on_task=lambda t: computed.append(t.rows),
    )
    assert sum(computed) == 12 * 8 - len(partial)  # only the missing rows
    fresh = run_sweep(grid, tmp_path / "fresh.parquet", workers=0, seed_block=5, progress=False)
    assert not resumed.duplicated(["point_key", "seed"]).any()
    pd.testing.assert_frame_equal(resumed, fresh)
    # a rerun of a finished sweep computes nothing and keeps the table
    computed.clear()
    again = run_sweep(grid, out, workers=0, progress=False, on_task=lambda t: computed.append(1))
    assert computed == [] and again.equals(resumed)


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["--seeds", "0"], "--seeds"),
        (["--scheduler", "not an address"], "--scheduler"),
        (["--out", "/proc/hotcold-not-writable"], "--out"),
        (["--workers", "-1"], "--workers"),
    ],
)
def test_reproduce_rejects_bad_options(argv: list[str], option: str) -> None:
    result = CliRunner().invoke(app, ["reproduce", *argv])
    assert result.exit_code == 2
    assert option in result.output


def test_sweep_rejects_bad_options(tmp_path: Path) -> None:
    r = CliRunner().invoke(app, ["sweep", "--out", str(tmp_path / "x.txt")])
    assert r.exit_code == 2 and "--out" in r.output
    r = CliRunner().invoke(app, ["sweep", "--out", str(tmp_path / "x.csv"), "--sws", "a,b"])
    assert r.exit_code == 2 and "--sws" in r.output
    r = CliRunner().invoke(app, ["sweep", "--out", str(tmp_path / "x.csv"), "--policy", "nope"])
    assert r.exit_code == 2
