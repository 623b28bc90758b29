"""`hotcold analyze ...`: JSON output, files written, exit status 2 on bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hotcold.cli.analyze import app

runner = CliRunner()


def run_json(args: list[str], tmp_path: Path) -> dict:
    result = runner.invoke(app, [*args, "--out", str(tmp_path), "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_geometric_json(tmp_path: Path) -> None:
    obj = run_json(["geometric"], tmp_path)
    assert obj["interval_deg"] == pytest.approx([120.0, 144.0], abs=1e-7)
    assert (tmp_path / "geometric_construction.png").stat().st_size > 1000
    assert (tmp_path / "geometric_points.csv").read_text().startswith("phi,point,x,y")


def test_numerical_json(tmp_path: Path) -> None:
    obj = run_json(["numerical", "--phi-min", "137", "--phi-max", "140"], tmp_path)
    assert [row["phi"] for row in obj["per_phi"]] == [137, 138, 139, 140]
    assert obj["best_phi"] == 139
    assert obj["best_mean_rotations"] == pytest.approx(16.78, abs=0.005)
    row140 = obj["per_phi"][3]
    assert 0 < row140["valid_fraction"] < 1
    for name in ("rotations_heatmap.png", "rotations_per_phi.png", "rotations_heatmap.csv"):
        assert (tmp_path / name).exists()


def test_exhaustive_json(tmp_path: Path) -> None:
    obj = run_json(
        ["exhaustive", "--phi-min", "134", "--phi-max", "136", "--rho-max", "20"], tmp_path
    )
    assert obj["runs"] == 3 * 360 * 11 * 10
    assert obj["capped_runs"] == 0
    assert {row["phi"] for row in obj["per_phi"]} == {134, 135, 136}
    assert (tmp_path / "steps_heatmap.png").exists()
    header = (tmp_path / "steps_heatmap.csv").read_text().splitlines()[0]
    assert header.startswith("phi,tau_1") and "mean" in header


def test_exhaustive_reports_walks_that_never_halt(tmp_path: Path) -> None:
    args = ["exhaustive", "--phi-min", "178", "--phi-max", "181", "--rho-max", "14"]
    obj = run_json([*args, "--tau-min", "2", "--tau-max", "3", "--max-steps", "3000"], tmp_path)
    rows = {row["phi"]: row for row in obj["per_phi"]}
    # 180: on a line, proven never to halt; 178, 179, 181: slow spirals, some stopped at the cap
    assert obj["non_converging_phis"] == [180] and rows[180]["non_converging_runs"] > 0
    assert set(obj["capped_phis"]) <= {178, 179, 181} and obj["capped_runs"] > 0
    assert obj["non_converging_runs"] == sum(r["non_converging_runs"] for r in rows.values())
    for r in rows.values():
        per_phi = 360 * 5 * 2
        assert r["halted_runs"] + r["non_converging_runs"] + r["capped_runs"] == per_phi
    assert obj["best_phi"] is None or obj["best_phi"] not in obj["non_converging_phis"]
    assert obj["elapsed_s"] >= 0
    lines = (tmp_path / "steps_per_phi.csv").read_text().splitlines()
    assert lines[0] == "phi,mean_steps,halted_runs,non_converging_runs,capped_runs"
    row180 = next(line for line in lines if line.startswith("180,")).split(",")
    assert int(row180[3]) == rows[180]["non_converging_runs"]
    heat = (tmp_path / "steps_heatmap.csv").read_text().splitlines()[0]
    assert heat.endswith("mean,non_converging_runs,capped_runs")
    assert (tmp_path / "steps_per_phi.png").stat().st_size > 1000
    table = runner.invoke(app, [*args, "--tau-max", "2", "--out", str(tmp_path)])
    assert table.exit_code == 0 and "never halt" in table.stdout
    assert "at phi 180" in " ".join(table.stdout.split())


def test_convergence_json(tmp_path: Path) -> None:
    obj = run_json(["convergence", "--phi", "137", "--cases", "2000", "--walks", "10"], tmp_path)
    assert obj["r1"]["s"] == pytest.approx(0.7331, abs=1e-4)
    assert obj["r3"]["t"] == pytest.approx(2.0965, abs=1e-4)
    assert obj["violations"] == 0 and obj["checked_cases"] > 0
    assert obj["printed_values_phi_mean"] == pytest.approx(136.8, abs=0.01)
    assert (tmp_path / "convergence_thresholds.png").exists()


def test_human_table(tmp_path: Path) -> None:
    result = runner.invoke(
        app, ["numerical", "--phi-min", "139", "--phi-max", "139", "--out", str(tmp_path)]
    )
    assert result.exit_code == 0
    assert "139" in result.stdout and "16.7764" in result.stdout


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["numerical", "--phi-min", "150", "--phi-max", "140"], "--phi-min"),
        (["numerical", "--eps-min", "-1"], "--eps-min"),
        (["numerical", "--theta-max", "360"], "--theta-max"),
        (["exhaustive", "--tau-min", "0"], "--tau-min"),
        (["exhaustive", "--phi-max", "360"], "--phi-max"),
        (["exhaustive", "--rho-min", "50", "--rho-max", "20"], "--rho-min"),
        (["exhaustive", "--max-steps", "0"], "--max-steps"),
        (["convergence", "--phi", "400"], "--phi"),
        (["convergence", "--phi", "nan"], "--phi"),
        (["convergence", "--target-step", "inf"], "--target-step"),
        (["geometric", "--phi", "0"], "--phi"),
        (["geometric", "--step", "-1"], "--step"),
    ],
)
def test_bad_input_exits_2(args: list[str], option: str, tmp_path: Path) -> None:
    result = runner.invoke(app, [*args, "--out", str(tmp_path)])
    assert result.exit_code == 2, result.output
    assert option in result.output
