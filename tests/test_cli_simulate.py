"""`hotcold simulate` over the real command-line parser."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hotcold.cli import app
from hotcold.sim import SimConfig, simulate

runner = CliRunner()
FAR = Path(__file__).with_name("data") / "far_start.toml"


def test_json_output_has_params_runs_and_summary() -> None:
    res = runner.invoke(
        app,
        [
            "simulate",
            "--radio",
            "reference",
            "--sigma",
            "2",
            "--runs",
            "3",
            "--seed",
            "4",
            "--cycles",
            "300",
            "--sws",
            "5",
            "--json",
        ],
    )
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["params"]["policy"]["sws"] == 5
    assert out["params"]["radio"]["model"] == "reference"
    assert out["params"]["radio"]["sigma_db"] == 2.0
    assert [r["seed"] for r in out["runs"]] == [4, 5, 6]
    cfg = SimConfig.reference(cycles=300, radio={"sigma_db": 2.0}, policy={"sws": 5})
    want = simulate(cfg, [4, 5, 6]).runs
    for r, w in zip(out["runs"], want.itertuples(), strict=True):
        assert r["avg_distance_m"] == pytest.approx(w.avg_distance_m, rel=1e-12)
        assert r["cycles_in_halt"] == w.cycles_in_halt
    mean = sum(r["avg_distance_m"] for r in out["runs"]) / 3
    assert out["summary"]["avg_distance_m"]["mean"] == pytest.approx(mean)
    assert set(out["summary"]) == {"avg_distance_m", "cycles_in_range", "cycles_in_halt"}


def test_human_table_lists_every_seed() -> None:
    res = runner.invoke(
        app,
        ["simulate", "--runs", "2", "--seed", "7", "--cycles", "200", "--policy", "trilateration"],
    )
    assert res.exit_code == 0, res.output
    assert "trilateration" in res.stdout
    assert "mean" in res.stdout and " 7 " in res.stdout and " 8 " in res.stdout


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["--sws", "0"], "--sws"),
        (["--sigma", "-1"], "--sigma"),
        (["--sigma", "nan"], "--sigma"),
        (["--robot-speed", "0"], "--robot-speed"),
        (["--target-speed", "-3"], "--target-speed"),
        (["--runs", "0"], "--runs"),
        (["--phi", "inf"], "--phi"),
        (["--phi", "360"], "--phi"),
        (["--policy", "follow"], "--policy"),
        (["--radio", "friis"], "--radio"),
        (["--cycles", "0"], "--cycles"),
        (["--seed", "-1"], "--seed"),
        (["--on-signal-loss", "panic"], "--on-signal-loss"),
    ],
)
def test_bad_arguments_exit_2_naming_the_option(args: list[str], option: str) -> None:
    res = runner.invoke(app, ["simulate", *args])
    assert res.exit_code == 2
    assert option in res.output


def test_config_file_overrides_and_rejects_unknown_keys(tmp_path) -> None:
    good = tmp_path / "good.toml"
    good.write_text("cycles = 150\n[policy]\nsws = 2\n[radio]\nsigma_db = 1.5\n")
    res = runner.invoke(app, ["simulate", "--config", str(good), "--runs", "1", "--json"])
    assert res.exit_code == 0, res.output
    params = json.loads(res.stdout)["params"]
    assert params["cycles"] == 150 and params["policy"]["sws"] == 2
    assert params["radio"]["sigma_db"] == 1.5
    res = runner.invoke(
        app, ["simulate", "--config", str(good), "--sws", "6", "--runs", "1", "--json"]
    )
    assert json.loads(res.stdout)["params"]["policy"]["sws"] == 6
    bad = tmp_path / "bad.toml"
    bad.write_text("[policy]\nsw = 2\n")
    res = runner.invoke(app, ["simulate", "--config", str(bad)])
    assert res.exit_code == 2
    assert "policy.sw" in res.output and "sws" in res.output


def test_signal_loss_option_reaches_the_simulation() -> None:
    # the robot starts far out of range; standing and carrying on give different distances
    args = ["simulate", "--cycles", "40", "--runs", "1", "--json", "--config"]
    out = {}
    for mode in ("stop", "continue"):
        res = runner.invoke(app, [*args, str(FAR), "--on-signal-loss", mode])
        assert res.exit_code == 0, res.output
        out[mode] = json.loads(res.stdout)
        assert out[mode]["params"]["policy"]["on_signal_loss"] == mode
    assert out["stop"]["runs"][0]["avg_distance_m"] != out["continue"]["runs"][0]["avg_distance_m"]
