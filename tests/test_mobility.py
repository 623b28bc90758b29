"""Target mobility models."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from hotcold.mobility import MobilityConfig, TargetBatch
from hotcold.rng import STREAM_MOBILITY, stream_key, uniform


def batch(cfg: MobilityConfig, seeds=(1,)) -> TargetBatch:
    return TargetBatch(cfg, list(seeds), width=100.0, height=100.0, cycle_s=0.5)


def test_random_waypoint_draws_every_interval_and_walks_straight() -> None:
    pos = batch(MobilityConfig()).advance(350)[0]
    assert pos.shape == (351, 2)  # the start of each cycle, and where the last move ends
    key = np.uint64(stream_key(1, STREAM_MOBILITY))
    # waypoint e is drawn at cycle 100·e from uniforms 2e (x) and 2e + 1 (y)
    wps = [(100 * uniform(key, 2 * e), 100 * uniform(key, 2 * e + 1)) for e in range(4)]
    steps = np.hypot(*np.diff(pos, axis=0).T)
    assert steps.max() <= 0.5 + 1e-12
    assert pos[0].tolist() == [50.0, 50.0]
    for k in range(1, 350):
        wx, wy = wps[(k - 1) // 100]
        before = math.hypot(wx - pos[k - 1, 0], wy - pos[k - 1, 1])
        after = math.hypot(wx - pos[k, 0], wy - pos[k, 1])
        # each cycle it closes in on the current waypoint by one step, or lands on it
        assert after == pytest.approx(max(before - 0.5, 0.0), abs=1e-9)


def test_random_walk_stays_in_the_arena_and_steps_one_step() -> None:
    pos = batch(MobilityConfig(model="random_walk", speed_kmh=36.0), seeds=(1, 2, 3)).advance(3000)
    assert pos.min() >= 0.0 and pos.max() <= 100.0
    steps = np.hypot(*np.diff(pos[0], axis=0).T)
    assert steps.max() <= 5.0 + 1e-9


def test_scripted_targets_interpolate_their_timed_waypoints() -> None:
    # the paper's 2nd testbed scenario: (5, 5) at 0 s to (50, 35) at 28 s
    cfg = MobilityConfig(
        model="scripted", script=[{"t_s": 0, "x": 5, "y": 5}, {"t_s": 28, "x": 50, "y": 35}]
    )
    b = TargetBatch(cfg, [0], width=35.0 * 2, height=40.0, cycle_s=0.5)
    pos = b.advance(80)[0]
    assert pos[0].tolist() == [5.0, 5.0]
    assert pos[28].tolist() == pytest.approx([27.5, 20.0])  # 14 s: half way
    assert pos[79].tolist() == pytest.approx([50.0, 35.0])  # stays at the end


def test_static_target_never_moves() -> None:
    pos = batch(MobilityConfig(model="static", start=(10.0, 20.0))).advance(50)[0]
    assert np.all(pos == [10.0, 20.0])


def test_script_times_must_increase() -> None:
    with pytest.raises(ValidationError, match="strictly increase"):
        MobilityConfig(
            model="scripted", script=[{"t_s": 5, "x": 0, "y": 0}, {"t_s": 5, "x": 1, "y": 1}]
        )


@pytest.mark.parametrize("model", ["random_waypoint", "random_walk"])
def test_paths_do_not_depend_on_chunks_or_the_other_targets(model: str) -> None:
    cfg = MobilityConfig(model=model, waypoint_interval=37)
    whole = batch(cfg, seeds=(4, 9, 2)).advance(500)
    alone = batch(cfg, seeds=(9,))
    parts = [alone.advance(n)[0, :-1] for n in (1, 36, 37, 200, 226)]
    np.testing.assert_array_equal(np.concatenate(parts), whole[1, :500])
    assert not np.array_equal(whole[0], whole[1])  # seeds differ, paths differ
