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
