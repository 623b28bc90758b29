"""The testbed of the paper's section 5.2.2: scenario geometry as the paper gives it, the
configuration it makes of the one engine, the command line, and what the scenarios show."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hotcold.cli import run
from hotcold.errors import ConfigError
from hotcold.sim import simulate
from hotcold.testbed import run_scenario, scenario, scenario_config

HALL = (35.0, 40.0)


def test_scenario_geometry_as_the_paper_gives_it() -> None:
    s1, s2, s3 = scenario(1), scenario(2), scenario(3)
    # 1st: static target at (5, 5); robot at (30, 35) heading 50°, facing away from it
    assert s1.waypoints == ((0.0, 5.0, 5.0),)
    assert (s1.robot_start, s1.robot_heading_deg) == ((30.0, 35.0), 50.0)
    to_target = math.degrees(math.atan2(5 - 35, 5 - 30)) % 360
    assert abs((to_target - 50.0) % 360 - 180.0) < 1.0  # 230.2°: straight behind it
    # 2nd: (5, 5) at 0 s, the destination at 28 s; robot at (30, 5) heading 0°
    assert (s2.robot_start, s2.robot_heading_deg) == ((30.0, 5.0), 0.0)
    assert s2.waypoints[0] == (0.0, 5.0, 5.0) and s2.waypoints[-1][0] == 28.0
    # 3rd: (5, 11.5) 10 s after the start, (30, 25) 20 s later, (5, 35) 20.5 s later
    assert s3.waypoints == (
        (0.0, 5.0, 5.0),
        (10.0, 5.0, 11.5),
        (30.0, 30.0, 25.0),
        (50.5, 5.0, 35.0),
    )
    assert 60.0 - s3.waypoints[-1][0] == pytest.approx(9.5)  # the paper's 9.5 s at the end
    assert (s3.robot_start, s3.robot_heading_deg) == ((30.0, 5.0), 0.0)


def test_scenario2_destination_inside_the_hall() -> None:
    # the printed (50, 35) is outside the hall; (30, 35) is 39.05 m away: 5.02 km/h in 28 s
    t, x, y = scenario(2).waypoints[-1]
    assert (x, y) == (30.0, 35.0)
    assert math.hypot(x - 5, y - 5) / t * 3.6 == pytest.approx(5.0, abs=0.05)
    assert math.hypot(50 - 5, 35 - 5) / 28 * 3.6 == pytest.approx(6.96, abs=0.01)
    # the clipped reading keeps the printed line and speed up to the wall x = 35
    t, x, y = scenario(2, scenario2_destination="clipped").waypoints[-1]
    assert x == 35.0 and y == pytest.approx(5 + 30 * 30 / 45)
    assert t == pytest.approx(28 * 30 / 45)
    for number in (1, 2, 3):
        for _, px, py in scenario(number).waypoints:
            assert 0 <= px <= HALL[0] and 0 <= py <= HALL[1]
    with pytest.raises(ConfigError, match="scenario2_destination"):
        scenario(2, scenario2_destination="elsewhere")
    with pytest.raises(ConfigError, match="scenario"):
        scenario(4)


def test_config_is_the_paper_setting_of_the_one_engine() -> None:
    cfg = scenario_config(3, "elevated")
    assert (cfg.arena.width_m, cfg.arena.height_m) == HALL
    assert cfg.world.hall.width_m == 35.0 and cfg.world.hall.height_m == 40.0
    assert cfg.robot.safety == "ultrasonic"
    assert cfg.cycles * cfg.cycle_s == 60.0
    assert cfg.robot.speed_kmh == 10.0 and cfg.mobility.speed_kmh == 5.0
    assert cfg.robot.turn_cycles * cfg.cycle_s == 2.5
    assert (cfg.policy.sws, cfg.policy.phi_deg) == (4, 137.0)
    assert cfg.radio.frequency_hz == 2.435e9  # 802.15.4 channel 17
    itf = cfg.radio.interference
    assert itf.enabled and itf.wifi_center_hz == 2.437e9
    assert [(p.x, p.y, p.tx_power_dbm, p.antenna_gain_dbi) for p in itf.interferers] == [
        (0.0, 0.0, 13.0, 5.0),
        (35.0, 40.0, 13.0, 5.0),
    ]
    assert not scenario_config(3, "normal").radio.interference.enabled
    with pytest.raises(ConfigError, match="noise"):
        scenario_config(1, "loud")


def test_prototype_preset_keeps_the_programs_own_settings() -> None:
    cfg = scenario_config(1, "elevated", preset="prototype")
    assert cfg.policy.variant == "prototype" and cfg.policy.halt_dbm == -50.0
    assert cfg.robot.safety == "ultrasonic_prototype"
    assert cfg.robot.start == (30.0, 35.0) and cfg.world.hall is not None
    assert cfg.radio.interference.enabled
    with pytest.raises(ConfigError, match="preset"):
        scenario_config(1, "normal", preset="reference")
    with pytest.raises(ConfigError, match="iterations"):
        run_scenario(1, "normal", iterations=0)


def test_the_engine_walks_the_target_through_the_waypoints() -> None:
    cfg = scenario_config(3, "normal")
    df = simulate(cfg, [1], trajectories=True).trajectories[(0, 1)]
    for t, x, y in scenario(3).waypoints:
        row = df.iloc[int(round(t / cfg.cycle_s))]
        if t == 50.5:  # a waypoint between two cycles: linear between 50 s and 50.5 s
            row = df.iloc[101]
        assert (row.target_x, row.target_y) == pytest.approx((x, y), abs=1e-9)
    assert df.iloc[-1][["target_x", "target_y"]].tolist() == [5.0, 35.0]  # stays at the end
    # the robot never leaves the hall (walls and avoidance)
    assert df["robot_x"].between(0, 35).all() and df["robot_y"].between(0, 40).all()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--scenario", "4"], "--scenario"),
        (["--noise", "loud"], "--noise"),
        (["--iterations", "0"], "--iterations"),
        (["--statistics", "-1"], "--statistics"),
        (["--seed", "-3"], "--seed"),
        (["--preset", "nope"], "--preset"),
        (["--out", ""], "--out"),
        (["--out", "{file}"], "--out"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(args, needle, tmp_path: Path, capsys) -> None:
    afile = tmp_path / "afile"
    afile.write_text("x")
    args = [a.replace("{file}", str(afile)) for a in args]
    status = run(["testbed", "--statistics", "0", *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and needle in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]  # nothing written


def test_json_fields_and_files(tmp_path: Path, capsys) -> None:
    out = tmp_path / "tb"
    status = run(
        [
            "testbed",
            "--scenario",
            "2",
            "--noise",
            "elevated",
            "--iterations",
            "3",
            "--statistics",
            "40",
            "--seed",
            "5",
            "--out",
            str(out),
            "--json",
        ]
    )
    assert status == 0
    doc = json.loads(capsys.readouterr().out)
    (r,) = doc["runs"]
    assert (r["scenario"], r["noise"], r["preset"], r["seeds"]) == (
        2,
        "elevated",
        "paper",
        [5, 6, 7],
    )
    assert "outside" in r["note"]  # the decision about scenario 2's end point is stated
    assert r["config"]["robot"]["start"] == [30.0, 5.0]  # the parameters that produced it
    assert r["config"]["radio"]["interference"]["enabled"] is True
    samples = pd.read_csv(out / "samples.csv")
    assert len(samples) == 3 * 120
    for it in r["iterations"]:
        s = samples[samples["iteration"] == it["iteration"]]
        # time to reach: the first cycle within the halt distance, recomputed from the CSV
        within = np.flatnonzero(s["distance_m"].to_numpy() <= r["halt_distance_m"])
        want = within[0] * 0.5 if within.size else None
        assert it["time_to_reach_s"] == want
        assert it["mean_distance_m"] == pytest.approx(s["distance_m"].mean(), rel=1e-12)
        assert it["packets_lost"] == int(s["rssi_dbm"].isna().sum()) == int(s["lost"].sum())
        assert it["packets"] == 120
    st = r["statistics"]
    assert st["iterations"] == 40 and st["seeds"] == [5, 44]
    assert 0.0 <= st["fraction_reached"] <= 1.0
    q = st["time_to_reach_s"]
    if st["fraction_reached"] > 0:
        assert q["q25"] <= q["median"] <= q["q75"] <= 60.0
    for name in ("distance_s2.png", "trajectory_s2.png", "reach_statistics.png", "summary.json"):
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "summary.json").read_text())["runs"] == doc["runs"]


def two_proportion_z(k1: int, k2: int, n: int) -> float:
    p = (k1 + k2) / (2 * n)
    return (k1 - k2) / n / math.sqrt(p * (1 - p) * 2 / n)


def test_scenario1_normal_reaches_more_often_than_a_blind_robot() -> None:
    # Hot-Cold in the hall against the same robot whose readings carry no information
    # (σ = 50 dB: every comparison a coin toss), same seeds: it must reach the static
    # target within 60 s significantly more often (z > 3) and come closer
    n = 300
    hc = run_scenario(1, "normal", iterations=1, statistics_iterations=n).statistics
    blind = run_scenario(1, "normal", iterations=1, statistics_iterations=n, sigma_db=50.0)
    blind = blind.statistics
    k1 = round(hc["fraction_reached"] * n)
    k2 = round(blind["fraction_reached"] * n)
    assert two_proportion_z(k1, k2, n) > 3.0, (hc, blind)
    assert hc["min_distance_m"]["median"] < blind["min_distance_m"]["median"]
    # and it approaches: in most iterations the robot ends closer than it started (39 m)
    assert hc["min_distance_m"]["median"] < 39.05 / 2
