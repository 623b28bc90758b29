"""Followers: Hot-Cold, trilateration, the static control, the particle filter, the
RSS-gradient follower, adaptive Hot-Cold and the optimised follower, each a plug-in
(``hotcold.policies.follower``), and the controller that runs any of them for one robot or a batch.

The registry is imported eagerly (it needs no numba: the command line lists the followers
from it); the controller when it is first asked for.
"""

from hotcold.policies import follower as _follower
from hotcold.policies.follower import (
    Follower,
    PolicyConfig,
    follower_names,
    get_follower,
    load_policy_module,
    pack_policy,
    register_follower,
)

__all__ = [
    "BatchDecision",
    "Controller",
    "ControllerBatch",
    "Decision",
    "Follower",
    "PolicyConfig",
    "Pose",
    "follower_names",
    "get_follower",
    "load_policy_module",
    "pack_policy",
    "register_follower",
]

_CONTROLLER = ("BatchDecision", "Controller", "ControllerBatch", "Decision", "Pose")


def __getattr__(name: str):
    if name in _CONTROLLER:
        from hotcold.policies import controller

        return getattr(controller, name)
    raise AttributeError(f"module 'hotcold.policies' has no attribute {name!r}")


# the followers named in $HOTCOLD_POLICY_MODULES (a parent process's --policy-module): loaded
# now, so that a worker process can unpickle their options
_follower._load_environment_modules()
