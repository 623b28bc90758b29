"""N robots of ``hotcold/Follow-v0`` stepped in one compiled call (Gymnasium's VectorEnv).

Robot ``i`` of :class:`FollowVectorEnv` is, step for step, the single environment
(:class:`hotcold.gym.env.FollowEnv`) with the same seed, the same actions and Gymnasium's
``NEXT_STEP`` autoreset (as ``gymnasium.vector.SyncVectorEnv`` over single environments
does it): the step after an episode's truncation resets that robot (its action is ignored,
its reward 0) with the next engine seed drawn from the robot's own ``np_random``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from hotcold.errors import ConfigError
from hotcold.gym.world import EnvWorld, env_config, next_episode_seed, validate_seed
from hotcold.sim.config import SimConfig

__all__ = ["FollowVectorEnv"]


class FollowVectorEnv(VectorEnv):
    """``num_envs`` robots in one configuration (the options of ``FollowEnv``)."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int,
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
        self.world = EnvWorld(self.config, num_envs, window=window, halt_bonus=halt_bonus)
        self.num_envs = self.world.n
        self.single_observation_space = self.world.observation_space()
        self.single_action_space = self.world.action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator] = [
            seeding.np_random(None)[0] for _ in range(self.num_envs)
        ]
        self.episode_seeds = np.zeros(self.num_envs, dtype=np.int64)
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._started = False
        self._all = np.arange(self.num_envs, dtype=np.int64)

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Reset every robot: ``seed`` an integer gives robot ``i`` the seed ``seed + i``
        (as ``SyncVectorEnv`` does), a list gives each its own (``None``: unseeded)."""
        if options:
            raise ConfigError(f"options: this environment takes none, got {options!r}")
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [validate_seed(int(seed) + i, "seed") for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ConfigError(f"seed: expected {n} seeds (one per robot), got {len(seeds)}")
        for i, s in enumerate(seeds):
            if s is not None:
                s = validate_seed(s, f"seed[{i}]")
            self._rngs[i], _ = seeding.np_random(s)
            self.episode_seeds[i] = s if s is not None else next_episode_seed(self._rngs[i])
        self.world.reset(self._all, self.episode_seeds)
        self._autoreset[:] = False
        self._started = True
        return self.world.observation(slice(None)), self._info()

    def step(self, actions: Any):
        if not self._started:
            raise ConfigError("step: call reset() first")
        w = self.world
        a = w.actions(actions, (self.num_envs, 2))
        again = self._autoreset
        if again.any():  # NEXT_STEP: these robots start their next episode instead
            rows = np.flatnonzero(again)
            for i in rows:
                self.episode_seeds[i] = next_episode_seed(self._rngs[i])
            w.reset(rows, self.episode_seeds[rows])
            w.step(a, ~again)
            w.rewards[rows] = 0.0
            w.truncated[rows] = False
            w.moved[rows] = False
            w.avoidances[rows] = 0
        else:
            w.step(a)
        truncated = w.truncated.copy()
        self._autoreset = truncated.copy()
        terminated = np.zeros(self.num_envs, dtype=np.bool_)
        return w.observation(slice(None)), w.rewards.copy(), terminated, truncated, self._info()

    def _info(self) -> dict[str, Any]:
        w = self.world
        info = w.info(slice(None))
        info["moved"] = w.moved.copy()
        info["avoidances_this_cycle"] = w.avoidances.copy()
        info["episode_seed"] = self.episode_seeds.copy()
        return info
