"""The named parts that are not plug-ins: Hot-Cold's variants, trilateration's designs,
estimators, mobility models, signal-loss rules and configuration presets.

Each name maps to the integer code that the compiled stages dispatch on. The typed
configurations (their ``Literal`` choices), the command line's choices and the sweep grid
all read these tables, so a part is named here once. This module imports nothing heavy:
the command line reads it to build its help without loading numba.

Followers, safety rules and radio models are plug-ins with registries of their own
(``hotcold.policies.follower``, ``hotcold.safety_rules``, ``hotcold.radio_models``): a new
one registers itself, and nothing here changes.
"""

from __future__ import annotations

from types import MappingProxyType

__all__ = [
    "CYCLE_ORDERS",
    "ESTIMATORS",
    "HOTCOLD_VARIANTS",
    "MOBILITY_MODELS",
    "PRESETS",
    "SIGNAL_LOSS_RULES",
    "TRILATERATION_DESIGNS",
]

#: trilateration designs (``hotcold.policies.trilateration``): one antenna fitting the
#: target's position and velocity, one antenna with eq. 1 over the last anchors, or three
#: antennas giving three readings per broadcast
TRILATERATION_DESIGNS = MappingProxyType({"moving_lsq": 0, "static_lls": 1, "three_probe": 2})
#: Hot-Cold cycle logic: the paper's Algorithm 1, the published simulator's per-cycle logic,
#: or the published robot program's (PROTOTYPE.md: window memory M, windows cleared by
#: readings taken while turning, the stop judged on window values)
HOTCOLD_VARIANTS = MappingProxyType({"algorithm1": 0, "reference": 1, "prototype": 2})
#: how a window of readings becomes one value
ESTIMATORS = MappingProxyType({"mean": 0, "median": 1, "kalman": 2})
#: what a robot does once the signal is lost
SIGNAL_LOSS_RULES = MappingProxyType({"continue": 0, "stop": 1, "reverse": 2})
#: how the monitored target moves
MOBILITY_MODELS = MappingProxyType(
    {"random_waypoint": 0, "random_walk": 1, "static": 2, "scripted": 3}
)
#: when, inside a cycle, the robot takes its reading
CYCLE_ORDERS = MappingProxyType(
    {
        # the reading is taken where robot and target stand at the start of the cycle
        "reading_first": 0,
        # the target moves first, then the reading is taken (the published simulator)
        "target_moves_first": 1,
    }
)
#: configuration presets: name -> what it is (``SimConfig.preset(name)`` builds it)
PRESETS = MappingProxyType(
    {
        "reference": "the published simulator: its link budget, per-cycle logic and cycle "
        "order, instant turns",
        "paper": "the paper's equation, Algorithm 1, turns taking two cycles, lost readings "
        "below the sensitivity",
        "prototype": "the authors' robot program (PROTOTYPE.md) on the testbed's robot: window "
        "medians, window memory M = 2, readings while turning clear the window, a stop at "
        "-50 dBm, 10 km/h, 2.5 s per direction change, its obstacle avoidance",
    }
)
