"""A Gymnasium environment on the engine: ``hotcold/Follow-v0`` (docs/gym.md).

Importing this package registers ``hotcold/Follow-v0`` with Gymnasium: one robot follows one
target by what a robot has (its readings, its odometry, its range sensors), in the engine's
world and through the engine's compiled stages; ``gymnasium.make_vec("hotcold/Follow-v0",
num_envs=N, vectorization_mode="vector_entry_point")`` gives :class:`FollowVectorEnv`, N
robots stepped in one compiled call. Needs the ``gym`` extra (``pip install hotcold[gym]``).
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as exc:  # pragma: no cover - the extra is missing
    raise ImportError("hotcold.gym needs Gymnasium: pip install 'hotcold[gym]'") from exc

from hotcold.gym.env import FollowEnv
from hotcold.gym.vector import FollowVectorEnv
from hotcold.gym.world import env_config

__all__ = ["ENV_ID", "FollowEnv", "FollowVectorEnv", "env_config"]

ENV_ID = "hotcold/Follow-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="hotcold.gym.env:FollowEnv",
        vector_entry_point="hotcold.gym.vector:FollowVectorEnv",
    )
