"""The contract every follower keeps, checked for every registered follower (the built-in
ones and the example's, examples/05_your_follower.py, registered from outside the package).
"""

from __future__ import annotations

import math
from pathlib import Path

import numba
import numpy as np
import pytest

from hotcold.errors import ConfigError
from hotcold.policies import Controller, PolicyConfig, Pose, get_follower, load_policy_module
from hotcold.policies.follower import follower_names
from hotcold.sim import SimConfig, simulate

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "05_your_follower.py"
load_policy_module(EXAMPLE, export=False)
FOLLOWERS = follower_names()
#: options that keep the slow followers quick here
QUICK = {"particle_filter": {"particles": 100}}
SEEDS = range(3, 9)


def _config(name: str, **over) -> SimConfig:
    radio = {"sigma_db": 3.0, **over.pop("radio", {})}
    return SimConfig.reference(
        cycles=240, radio=radio, policy={"name": name, **QUICK.get(name, {})}, **over
    )


def test_the_example_and_every_built_in_follower_are_registered() -> None:
    assert {"hotcold", "trilateration", "static", "particle_filter", "gradient", "adaptive"} <= (
        set(FOLLOWERS)
    )
    assert "side_rise" in FOLLOWERS
    assert not get_follower("side_rise").options.__module__.startswith("hotcold.")  # outside


@pytest.mark.parametrize("name", FOLLOWERS)
def test_batch_equals_loop_and_blocks_and_chunks_change_nothing(name: str) -> None:
    cfgs = [_config(name), _config(name).with_(radio={"sigma_db": 0.0})]
    batch = simulate(cfgs, SEEDS)
    for c, cfg in enumerate(cfgs):
        for s in SEEDS:
            one = simulate(cfg, [s]).columns
            row = (batch.columns["config"] == c) & (batch.columns["seed"] == s)
            for col in ("avg_distance_m", "cycles_in_range", "cycles_in_halt", "decisions"):
                assert batch.columns[col][row][0] == one[col][0], (name, c, s, col)
    other = simulate(cfgs, SEEDS, chunk_cycles=7, block_runs=3)
    for col, values in batch.columns.items():
        np.testing.assert_array_equal(values, other.columns[col], err_msg=f"{name} {col}")


@pytest.mark.parametrize("name", FOLLOWERS)
def test_the_result_does_not_depend_on_the_number_of_threads(name: str) -> None:
    cfg = _config(name)
    seeds = range(1, 41)  # enough work for the parallel path
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = simulate(cfg, seeds).columns
        numba.set_num_threads(threads)
        many = simulate(cfg, seeds).columns
    finally:
        numba.set_num_threads(threads)
    for col in one:
        np.testing.assert_array_equal(one[col], many[col], err_msg=f"{name} {col}")


@pytest.mark.parametrize("name", FOLLOWERS)
def test_the_controller_on_the_engines_readings_makes_the_engines_decisions(name: str) -> None:
    """The robot runtime's Controller, fed only what the engine's robot read and where it
    stood, decides exactly what the engine's compiled loop decided: one implementation,
    and the step sees nothing else (no truth)."""
    cfg = _config(name, radio={"sigma_db": 3.0, "drop_below_sensitivity": True})
    for seed in (2, 5):
        traj = simulate(cfg, [seed], trajectories=True).trajectories[(0, seed)]
        ctl = Controller(cfg.policy, cfg.radio.link_budget())
        ctl.reset(seed=seed, heading=float(traj["robot_heading"].iloc[0]))
        rows = traj.to_dict("records")
        for k, (row, nxt) in enumerate(zip(rows, rows[1:], strict=False)):
            z = row["rssi_dbm"]
            pose = Pose(row["robot_x"], row["robot_y"], row["robot_heading"])
            d = ctl.step(None if math.isnan(z) else z, pose)
            assert d.halted == row["halted"], (name, seed, k)
            assert d.move == row["moved"], (name, seed, k)
            if d.move:  # an instant turn (reference preset): the next heading is the command
                gap = (nxt["robot_heading"] - d.heading + math.pi) % (2 * math.pi) - math.pi
                assert abs(gap) < 1e-9, (name, seed, k)


@pytest.mark.parametrize("name", FOLLOWERS)
def test_a_missing_reading_is_legal_and_the_signal_loss_rule_applies(name: str) -> None:
    link = _config(name).radio.link_budget()
    for rule in ("stop", "reverse", "continue"):
        policy = PolicyConfig.parse(
            {
                "name": name,
                **QUICK.get(name, {}),
                "on_signal_loss": rule,
                "signal_loss_cycles": 3,
                "halt_dbm": -10.0,
            }
        )
        ctl = Controller(policy, link)
        ctl.reset(seed=1, heading=0.5)
        x = y = 0.0
        for k in range(12):  # a few real readings first
            d = ctl.step(-70.0 - 0.1 * k, Pose(x, y, ctl.heading))
        lost = [ctl.step(None, Pose(x, y, ctl.heading)) for _ in range(9)]
        for i, d in enumerate(lost, start=1):
            assert not d.halted
            if rule == "stop" and i >= 3:
                assert not d.move, (name, rule, i)
            if rule == "reverse" and i % 3 == 0:
                before = lost[i - 2].heading if i >= 2 else None
                if before is not None:
                    turn = (d.heading - before) % (2 * math.pi)
                    assert turn == pytest.approx(math.pi, abs=1e-9), (name, i)


@pytest.mark.parametrize("name", FOLLOWERS)
def test_bad_options_are_refused_with_the_options_name(name: str) -> None:
    with pytest.raises(ConfigError, match=r"policy\.no_such_option: not an option of"):
        PolicyConfig.parse({"name": name, "no_such_option": 1})
    options = get_follower(name).options
    bounded = [
        (key, m)
        for key, info in options.model_fields.items()
        for m in info.metadata
        if type(m).__name__ in ("Le", "Lt") and info.annotation in (int, float)
    ]
    assert bounded, name  # every follower has the shared, bounded options
    for key, m in bounded:
        limit = getattr(m, type(m).__name__.lower())
        with pytest.raises(ConfigError, match=rf"policy\.{key}: "):
            PolicyConfig.parse({"name": name, key: limit * 2 + 1})
    with pytest.raises(ConfigError, match="unknown follower"):
        PolicyConfig.parse({"name": name + "x"})


def test_switching_follower_keeps_only_the_options_the_new_one_has() -> None:
    cfg = SimConfig.reference(policy={"sws": 6, "halt_distance_m": 4.0})
    tri = cfg.with_(policy={"name": "trilateration"})
    assert tri.policy.name == "trilateration" and tri.policy.halt_distance_m == 4.0
    assert not hasattr(tri.policy, "sws")
    adaptive = cfg.with_(policy={"name": "adaptive"})  # Hot-Cold's options carry over
    assert adaptive.policy.variant == "reference" and adaptive.policy.sws == 6
