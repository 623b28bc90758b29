"""Batch simulator properties: reproducibility, batch == loop, chunking, trajectories, lost
readings, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hotcold.errors import ConfigError, HotColdError
from hotcold.policies import Controller, ControllerBatch, PolicyConfig, Pose
from hotcold.sim import SimConfig, simulate


@pytest.fixture(scope="module")
def configs() -> list[SimConfig]:
    base = SimConfig.paper(cycles=500, radio={"sigma_db": 2.0})
    return [
        base,
        base.with_(policy={"sws": 1, "estimator": "median"}),
        base.with_(policy={"name": "trilateration"}),
        base.with_(policy={"name": "static"}),
        SimConfig.reference(cycles=500, radio={"sigma_db": 1.0}, policy={"estimator": "kalman"}),
    ]


def test_batch_equals_loop_over_single_runs(configs: list[SimConfig]) -> None:
    seeds = [3, 1, 8, 21]
    batch = simulate(configs, seeds).runs.set_index(["config", "seed"])
    for c, cfg in enumerate(configs):
        for s in seeds:
            single = simulate(cfg, [s]).runs.iloc[0]
            row = batch.loc[(c, s)]
            assert row.avg_distance_m == single.avg_distance_m
            assert row.cycles_in_range == single.cycles_in_range
            assert row.cycles_in_halt == single.cycles_in_halt


def test_same_seed_same_result_and_different_seeds_differ(configs: list[SimConfig]) -> None:
    a = simulate(configs[0], [1, 2, 3]).runs
    b = simulate(configs[0], [1, 2, 3]).runs
    assert a.equals(b)
    assert a.avg_distance_m.nunique() == 3


@pytest.mark.parametrize("chunk", [1, 7, 100, 499, 10_000])
def test_chunking_does_not_change_results(configs: list[SimConfig], chunk: int) -> None:
    ref = simulate(configs, [5, 6]).runs
    got = simulate(configs, [5, 6], chunk_cycles=chunk).runs
    assert np.array_equal(got.avg_distance_m.to_numpy(), ref.avg_distance_m.to_numpy())
    assert np.array_equal(got.cycles_in_halt.to_numpy(), ref.cycles_in_halt.to_numpy())


@pytest.mark.parametrize("block_runs", [1, 3, 7])
def test_blocks_and_segments_do_not_change_results(
    configs: list[SimConfig], block_runs: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    import hotcold.sim.engine as engine

    ref = simulate(configs, [5, 6, 9]).runs
    monkeypatch.setattr(engine, "SEGMENT_WORK", 700)  # a compiled call every few cycles
    got = simulate(configs, [5, 6, 9], block_runs=block_runs, chunk_cycles=33).runs
    for col in ("avg_distance_m", "cycles_in_range", "cycles_in_halt", "correct_decisions"):
        assert np.array_equal(got[col].to_numpy(), ref[col].to_numpy()), col


def test_trajectories_agree_with_kpis(configs: list[SimConfig]) -> None:
    res = simulate(configs, [4], trajectories=[(0, 4), (2, 4)], chunk_cycles=64)
    assert set(res.trajectories) == {(0, 4), (2, 4)}
    for (c, s), tr in res.trajectories.items():
        row = res.runs[(res.runs.config == c) & (res.runs.seed == s)].iloc[0]
        assert len(tr) == configs[c].cycles
        assert tr.distance_m.mean() == pytest.approx(row.avg_distance_m, rel=1e-12)
        assert int(tr.halted.sum()) == row.cycles_in_halt
        dist = np.hypot(tr.robot_x - tr.target_x, tr.robot_y - tr.target_y)
        assert np.allclose(dist, tr.distance_m)
        # a robot moves at most one step per cycle
        steps = np.hypot(np.diff(tr.robot_x), np.diff(tr.robot_y))
        assert steps.max() <= configs[c].robot_step_m + 1e-9
        # it never translates while halted
        assert not (tr.halted & tr.moved).any()


def test_trajectory_records_are_the_tables_by_field_name(configs: list[SimConfig]) -> None:
    from hotcold.sim.kernel import TRAJ_DTYPE, TRAJ_FIELDS

    assert TRAJ_DTYPE.names == TRAJ_FIELDS and len(TRAJ_FIELDS) == 12
    cfg = configs[0].with_(cycles=120)
    tables = simulate(cfg, [4, 9], trajectories=True).trajectories
    records = simulate(cfg, [4, 9], trajectories=True, trajectory_tables=False).trajectories
    for key, table in tables.items():
        rec = records[key]
        assert rec.dtype == TRAJ_DTYPE and rec.shape == (120,)
        assert list(table.columns) == ["cycle", *TRAJ_FIELDS]
        for name in TRAJ_FIELDS:
            want = table[name].to_numpy(dtype=np.float64)
            assert np.array_equal(rec[name], want, equal_nan=True), name
        # the recorded distance is the robot's from the target, field by field
        d = np.hypot(rec["robot_x"] - rec["target_x"], rec["robot_y"] - rec["target_y"])
        np.testing.assert_allclose(rec["distance_m"], d, rtol=0, atol=1e-9)


def test_readings_below_sensitivity_are_lost_and_the_signal_loss_rule_applies() -> None:
    # the robot starts 400 m away: far below the sensitivity, every reading is lost
    cfg = SimConfig.paper(cycles=50, robot={"start": (450.0, 50.0)})
    tr = simulate(cfg, [1], trajectories=True).trajectories[(0, 1)]
    assert tr.rssi_dbm.isna().all()
    assert not tr.moved.any()  # default: a robot without a signal stands
    assert tr.robot_x.nunique() == 1 and tr.robot_y.nunique() == 1
    coast = cfg.with_(policy={"on_signal_loss": "continue"})
    tr = simulate(coast, [1], trajectories=True).trajectories[(0, 1)]
    assert tr.moved.all()  # it keeps driving on its heading (0°, along +x)
    assert np.allclose(np.diff(tr.robot_y), 0.0)
    assert np.allclose(np.diff(tr.robot_x), cfg.robot_step_m)
    back = cfg.with_(policy={"on_signal_loss": "reverse", "signal_loss_cycles": 5})
    tr = simulate(back, [1], trajectories=True).trajectories[(0, 1)]
    # shuttles: never farther than one run of lost cycles from where the signal was lost
    assert tr.robot_x.max() - tr.robot_x.min() <= 5 * cfg.robot_step_m + 1e-9
    assert tr.moved.sum() > 25
    kept = simulate(cfg.with_(radio={"drop_below_sensitivity": False}), [1], trajectories=True)
    assert kept.trajectories[(0, 1)].rssi_dbm.notna().all()


def test_missing_readings_leave_the_controller_state_alone() -> None:
    link = SimConfig.paper().radio.link_budget()
    rng = np.random.default_rng(0)
    readings = list(-70 + np.cumsum(rng.normal(0, 1.0, 200)))
    for variant in ("algorithm1", "reference"):
        plain = Controller(PolicyConfig(sws=3, variant=variant, halt_dbm=-60.0), link)
        gappy = Controller(PolicyConfig(sws=3, variant=variant, halt_dbm=-60.0), link)
        for z in readings:
            want = plain.step(z)
            coast = gappy.step(None)
            assert coast.heading == pytest.approx(gappy.heading)
            got = gappy.step(z)
            assert got.move == want.move
            assert got.halted == want.halted
            assert got.heading == pytest.approx(want.heading)


def test_bad_input_is_rejected_without_losing_state() -> None:
    link = SimConfig.paper().radio.link_budget()
    ctl = ControllerBatch(PolicyConfig(sws=2), link, n=2)
    ctl.step([-70.0, -71.0])
    snapshot = ctl._state.copy(), ctl._buf.copy()
    for bad in ([float("inf"), -70.0], [-70.0], ["x", -70.0], [[1.0], [2.0]]):
        with pytest.raises(HotColdError, match="readings"):
            ctl.step(bad)
    assert np.array_equal(ctl._state, snapshot[0])
    assert np.array_equal(ctl._buf, snapshot[1])
    one = Controller(PolicyConfig(sws=2), link)
    one.step(-70.0)
    kept = one._batch._state.copy()
    for bad_one in (float("inf"), "x", [1.0], True):
        with pytest.raises(HotColdError, match="reading"):
            one.step(bad_one)  # type: ignore[arg-type]
    assert np.array_equal(one._batch._state, kept)


def test_the_single_robot_contract() -> None:
    link = SimConfig.paper().radio.link_budget()
    ctl = Controller(PolicyConfig(sws=1, halt_dbm=-50.0), link)
    first = ctl.step(-60.0)
    assert isinstance(first.move, bool) and isinstance(first.heading, float)
    assert first.indication is None  # the first window of a pair: nothing to compare yet
    cold = ctl.step(-61.0)
    assert cold.indication == "cold" and cold.turn == pytest.approx(math.radians(137.0))
    ctl.step(-61.0)
    hot = ctl.step(-60.5)
    assert hot.indication == "hot" and hot.turn == 0.0
    # reset forgets the readings and takes the heading it is given
    ctl.reset(seed=7, heading=1.0)
    assert ctl.heading == 1.0 and ctl.step(-60.0).indication is None
    # a pose, when given, is the heading the decision starts from
    d = ctl.step(-65.0, Pose(2.0, 3.0, 0.5))
    assert d.indication == "cold" and d.heading == pytest.approx(0.5 + math.radians(137.0))
    with pytest.raises(HotColdError, match="seed"):
        ctl.reset(seed=-1)


def test_a_policy_that_needs_a_pose_says_so() -> None:
    link = SimConfig.paper().radio.link_budget()
    ctl = Controller(PolicyConfig(name="trilateration"), link)
    with pytest.raises(HotColdError, match="trilateration.*needs the robot's position"):
        ctl.step(-60.0)
    d = ctl.step(-60.0, Pose(0.0, 0.0, 0.0))
    assert d.move is True
    batch = ControllerBatch(PolicyConfig(name="trilateration"), link, n=3)
    with pytest.raises(HotColdError, match="needs the robot's position"):
        batch.step([-60.0, -61.0, -62.0])
    with pytest.raises(HotColdError, match="both x and y"):
        batch.step([-60.0, -61.0, -62.0], x=[0.0, 1.0, 2.0])


@pytest.mark.parametrize("seeds", [[], [-1], [1.5], [1, 1], [True]])
def test_bad_seeds(seeds: list[object]) -> None:
    with pytest.raises(ConfigError, match="seeds"):
        simulate(SimConfig.paper(cycles=10), seeds)  # type: ignore[arg-type]


def test_a_repeated_seed_is_named_as_such() -> None:
    with pytest.raises(ConfigError, match="^seeds: seeds must be distinct$"):
        simulate(SimConfig.paper(cycles=10), [3, 1, np.int64(3)])
    assert simulate(SimConfig.paper(cycles=10), [3, 1, 2]).seeds == [3, 1, 2]


def test_turns_take_the_configured_cycles() -> None:
    cfg = SimConfig.paper(
        cycles=400, robot={"turn_cycles": 3}, radio={"sigma_db": 1.0}, policy={"sws": 2}
    )
    tr = simulate(cfg, [2], trajectories=True).trajectories[(0, 2)]
    heading = np.arctan2(np.diff(tr.robot_y), np.diff(tr.robot_x))
    assert len(heading) > 0
    # each Hot-Cold rotation is followed by standing still while turning
    idle = (~tr.moved & ~tr.halted).to_numpy()
    assert idle.sum() >= 3
