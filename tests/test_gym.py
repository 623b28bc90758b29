"""hotcold/Follow-v0 and its vector environment: Gymnasium's contract, exact seeding, the
engine's world (a robot driven by Hot-Cold's decisions lives the engine's run), and N robots
in one call equal to N single environments."""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import SyncVectorEnv

import hotcold.gym
from hotcold.errors import ConfigError
from hotcold.gym import FollowEnv, FollowVectorEnv
from hotcold.policies import Controller, Pose
from hotcold.sim import SimConfig, simulate

HALL = {"world": "hall"}


def _turn(command: float, heading: float) -> float:
    """The relative turn that takes ``heading`` to the commanded heading."""
    return (command - heading + math.pi) % (2 * math.pi) - math.pi


def _follow_with_hotcold(env: FollowEnv, seed: int):
    """Drive ``env`` with Hot-Cold's Controller fed only the observation; yield the
    per-cycle observations and infos."""
    cfg = env.config
    ctl = Controller(cfg.policy, cfg.radio.link_budget())
    obs, info = env.reset(seed=seed)
    ctl.reset(seed=seed, heading=float(obs["pose"][2]))
    rows = [(obs, info)]
    while True:
        x, y, h = obs["pose"]
        z = None if obs["lost"][-1] else float(obs["rssi_dbm"][-1])
        d = ctl.step(z, Pose(float(x), float(y), float(h)), turning=bool(obs["turning"][0]))
        action = np.array([1.0 if d.move else -1.0, _turn(d.heading, float(h))])
        obs, _, terminated, truncated, info = env.step(action)
        assert not terminated
        rows.append((obs, info))
        if truncated:
            return rows


def test_the_environment_is_registered_and_passes_gymnasiums_checker() -> None:
    assert hotcold.gym.ENV_ID in gymnasium.registry
    env = gymnasium.make(hotcold.gym.ENV_ID, cycles=40, sigma_db=2.0)
    assert isinstance(env.unwrapped, FollowEnv)
    check_env(env.unwrapped, skip_render_check=True)
    hall = FollowEnv(cycles=40, **HALL)
    check_env(hall, skip_render_check=True)
    assert set(hall.observation_space.spaces) == {"rssi_dbm", "lost", "pose", "turning", "ranges_m"}


def test_the_observation_holds_only_what_a_robot_has() -> None:
    env = FollowEnv(cycles=20, window=5)
    obs, info = env.reset(seed=4)
    assert set(obs) == {"rssi_dbm", "lost", "pose", "turning"}  # no world: no ranges
    assert obs["rssi_dbm"].shape == (5,) and obs["lost"].tolist() == [1, 1, 1, 1, 0]
    target = info["target_xy"]  # the truth is in info, for analysis
    # no fading (the paper preset's σ = 0): the reading is the mean RSS at the distance
    link = env.config.radio.link_budget()
    x, y, _ = obs["pose"]
    d = math.hypot(x - target[0], y - target[1])
    assert d == pytest.approx(info["distance_m"])
    mean = link.intercept_dbm - link.slope_db * math.log10(d)
    assert env.config.radio.sigma_db == 0.0
    assert obs["rssi_dbm"][-1] == pytest.approx(mean, abs=1e-9)


def test_reset_with_a_seed_reproduces_an_episode_exactly() -> None:
    env = FollowEnv(cycles=60, sigma_db=4.0, **HALL)

    def episode(seed):
        rng = np.random.default_rng(11)
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(60):
            obs, r, _, trunc, info = env.step(rng.uniform(-1, 1, 2))
            out.append((obs, r, trunc, info["avg_distance_m"]))
        return out

    a, b, c = episode(8), episode(8), episode(9)
    assert repr(a) == repr(b)
    assert repr(a) != repr(c)
    # unseeded resets after a seeded one draw their engine seeds from np_random: reproducible
    env.reset(seed=5)
    first = [env.reset()[1]["episode_seed"] for _ in range(3)]
    env.reset(seed=5)
    assert [env.reset()[1]["episode_seed"] for _ in range(3)] == first


@pytest.mark.parametrize("world", ["open", "hall", "schedule"])
def test_hotcold_driving_the_environment_lives_the_engines_run(world: str) -> None:
    """Hot-Cold's decisions, taken from the observation only, drive the robot through the
    engine's run of the same seed: the same target path (exactly), the same readings and
    poses (to rounding: the action is a relative turn) and the same KPIs."""
    # lost readings leave Hot-Cold driving on ("continue"): it stands only when it halts,
    # and a robot that stands is what the environment's KPI counts as halted
    over = {
        "radio": {"sigma_db": 3.0, "drop_below_sensitivity": True},
        "policy": {"on_signal_loss": "continue", "halt_distance_m": 10.0},
        "cycles": 300,
    }
    if world == "schedule":  # σ by time, and the Wi-Fi interference's own stream
        over["radio"]["sigma_schedule"] = [
            {"sigma_db": 1.0, "cycles": 100},
            {"sigma_db": 5.0, "cycles": 200},
        ]
        over["radio"]["interference"] = {"enabled": True}
    cfg = SimConfig.reference(**over)
    env = FollowEnv(cfg, world="hall" if world == "hall" else "open")
    for seed in (2, 7):
        run = simulate(env.config, [seed], trajectories=True)
        traj = run.trajectories[(0, seed)]
        rows = _follow_with_hotcold(env, seed)
        steps = rows[: env.config.cycles]
        target = np.array([info["target_xy"] for _, info in steps])
        np.testing.assert_array_equal(target, traj[["target_x", "target_y"]].to_numpy())
        pose = np.array([obs["pose"] for obs, _ in steps])
        np.testing.assert_allclose(
            pose[:, :2], traj[["robot_x", "robot_y"]].to_numpy(), rtol=0, atol=1e-9
        )
        z = np.array([np.nan if o["lost"][-1] else o["rssi_dbm"][-1] for o, _ in steps])
        np.testing.assert_allclose(z, traj["rssi_dbm"].to_numpy(), rtol=0, atol=1e-9)
        assert np.isnan(z).any()  # lost readings were met
        end = rows[-1][1]
        col = run.columns
        assert end["avg_distance_m"] == pytest.approx(col["avg_distance_m"][0], rel=1e-12)
        assert end["cycles_in_range"] == col["cycles_in_range"][0]
        assert end["cycles_in_halt"] == col["cycles_in_halt"][0] > 0
        if world == "hall":
            assert end["avoidances"] == traj["avoidances"].sum()


def test_bad_input_is_refused_with_a_clear_error() -> None:
    env = FollowEnv(cycles=5)
    with pytest.raises(ConfigError, match="call reset"):
        env.step([1.0, 0.0])
    env.reset(seed=1)
    with pytest.raises(ConfigError, match=r"action: expected shape \(2,\)"):
        env.step([1.0])
    with pytest.raises(ConfigError, match="finite"):
        env.step([1.0, float("nan")])
    with pytest.raises(ConfigError, match="seed"):
        env.reset(seed=-1)
    with pytest.raises(ConfigError, match="world"):
        FollowEnv(world="moon")
    with pytest.raises(ConfigError, match="window"):
        FollowEnv(window=0)
    with pytest.raises(ConfigError, match=r"radio\.sigma_db"):
        FollowEnv(sigma_db=-1.0)
    with pytest.raises(ConfigError, match="config: .*cycles"):
        FollowEnv({"cycles": 0})
    for _ in range(5):
        env.step([1.0, 0.0])
    with pytest.raises(ConfigError, match="episode is over"):
        env.step([1.0, 0.0])


@pytest.mark.parametrize("world", ["open", "hall"])
def test_the_vector_environment_equals_single_environments_step_for_step(world: str) -> None:
    n, cycles = 5, 23
    kw = {"cycles": cycles, "sigma_db": 3.0, "world": world, "window": 4}
    vec = FollowVectorEnv(n, **kw)
    sync = SyncVectorEnv([lambda: FollowEnv(**kw) for _ in range(n)])
    assert vec.observation_space == sync.observation_space
    rng = np.random.default_rng(3)
    for seed in (10, [4, 9, 1, 2, 8]):  # an int: robot i gets seed + i
        a, ia = vec.reset(seed=seed)
        b, ib = sync.reset(seed=seed)
        for key in b:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        ended = 0
        for t in range(3 * cycles + 2):  # three episodes, two autoresets between
            act = rng.uniform([-1, -math.pi], [1, math.pi], (n, 2))
            a, ra, ta, tra, ia = vec.step(act)
            b, rb, tb, trb, ib = sync.step(act)
            for key in b:
                np.testing.assert_array_equal(a[key], b[key], err_msg=f"{key} step {t}")
            np.testing.assert_array_equal(ra, rb)
            np.testing.assert_array_equal(ta, tb)
            np.testing.assert_array_equal(tra, trb)
            for key in ("avg_distance_m", "cycles_in_range", "cycles_in_halt", "episode_seed"):
                np.testing.assert_array_equal(ia[key], ib[key], err_msg=f"{key} step {t}")
            ended += int(tra.sum())
        assert ended == 3 * n


def test_make_vec_builds_the_vector_environment() -> None:
    vec = gymnasium.make_vec(
        hotcold.gym.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", cycles=10
    )
    assert isinstance(vec.unwrapped, FollowVectorEnv) and vec.num_envs == 3
    obs, _ = vec.reset(seed=0)
    assert obs["rssi_dbm"].shape == (3, 16)
    with pytest.raises(ConfigError, match="expected 3 seeds"):
        vec.reset(seed=[1, 2])
