"""``hotcold/Follow-v0``: one robot follows one target by its readings alone.

The world is the engine's (``hotcold.gym.kernel``): an episode with engine seed ``s`` sees
exactly the target path and the fading draws of the engine's run of seed ``s``, and a robot
driven by a follower's decisions reproduces that run's KPIs. Spaces, reward and seeding are
in docs/gym.md and on :class:`FollowEnv`.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

from hotcold.errors import ConfigError
from hotcold.gym.world import EnvWorld, env_config, next_episode_seed, validate_seed
from hotcold.sim.config import SimConfig

__all__ = ["FollowEnv"]


class FollowEnv(gymnasium.Env):
    """One robot and one target in the engine's world.

    ``config``: the engine's ``SimConfig`` (or a mapping of it; default: the ``paper``
    preset), with the shortcuts of :func:`hotcold.gym.world.env_config` (``world="hall"``,
    ``radio_model``, ``sigma_db``, ``sigma_schedule``, ``robot_speed_kmh``,
    ``target_speed_kmh``, ``cycles``). ``window``: readings in the observation.
    ``halt_bonus``: added to the reward of a cycle the robot stands within the halt distance
    (the configuration's ``policy.halt_distance_m``).

    Observation (a ``Dict``): ``rssi_dbm`` (the last ``window`` readings, oldest first; a
    lost one shows the radio's sensitivity), ``lost`` (1 where the packet was lost or below
    the sensitivity), ``pose`` (odometry ``x``, ``y`` [m], heading [rad] in [0, 2π)),
    ``turning`` (1 while a turn or an avoidance manoeuvre is in progress), and in a world with
    walls ``ranges_m`` (the left and right ultrasonic ranges; no echo shows the sensors'
    range). Never the target's position.

    Action ``(move, turn)``: drive one cycle when ``move > 0``, else stand
    (``cycles_in_halt`` counts every cycle the robot stood by command: a follower's halt and
    its standing for any other reason, such as a lost signal, are one action here); turn the
    heading by ``turn`` [rad]. The drive applies the turn time
    (a turn beyond ``robot.free_turn_deg`` stands the robot for ``robot.turn_cycles``), the
    safety rule and, among walls, the avoidance manoeuvre, exactly as for a follower.

    Reward of a step: minus the robot–target distance [m] at the start of the next cycle,
    plus ``halt_bonus`` when the robot stood and that distance is within the halt
    distance. The episode is truncated after ``config.cycles`` steps (it never terminates).
    ``info``: the paper's KPIs so far (``avg_distance_m``, ``cycles_in_range``,
    ``cycles_in_halt``; at the end exactly the engine's), ``distance_m``, ``target_xy``
    (the truth, for analysis only), ``cycle``, ``avoidances``, ``moved``.

    ``reset(seed=s)`` runs the engine's seed ``s`` (an integer in [0, 2**63)); ``reset()``
    draws the next episode's engine seed from the environment's ``np_random``.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        config: SimConfig | dict | None = None,
        *,
        window: int = 16,
        halt_bonus: float = 1.0,
        render_mode: str | None = None,
        **shortcuts: Any,
    ) -> None:
        if render_mode is not None:
            raise ConfigError(f"render_mode: this environment does not render, got {render_mode!r}")
        self.config = env_config(config, **shortcuts)
        self.world = EnvWorld(self.config, 1, window=window, halt_bonus=halt_bonus)
        self.observation_space = self.world.observation_space()
        self.action_space = self.world.action_space()
        self.episode_seed: int | None = None
        self._over = True

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        if options:
            raise ConfigError(f"options: this environment takes none, got {options!r}")
        if seed is not None:
            seed = validate_seed(seed)
        super().reset(seed=seed)
        self.episode_seed = seed if seed is not None else next_episode_seed(self.np_random)
        self.world.reset(np.zeros(1, dtype=np.int64), np.array([self.episode_seed]))
        self._over = False
        return self.world.observation(0), self._info(False, 0)

    def step(self, action: Any):
        if self._over:
            raise ConfigError("step: the episode is over (or not started): call reset()")
        w = self.world
        w.step(w.actions(action, (2,)))
        truncated = bool(w.truncated[0])
        self._over = truncated
        info = self._info(bool(w.moved[0]), int(w.avoidances[0]))
        return w.observation(0), float(w.rewards[0]), False, truncated, info

    def _info(self, moved: bool, avoidances: int) -> dict[str, Any]:
        out = self.world.info(0)
        out["moved"] = moved
        out["avoidances_this_cycle"] = avoidances
        out["episode_seed"] = self.episode_seed
        return out
