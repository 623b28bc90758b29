"""The static control robot: it never moves. It still applies the halt test to its readings,
so "cycles in halt" counts the cycles in which the target came within the halt distance."""

from __future__ import annotations

from typing import Literal

from numba import njit

from hotcold.policies.decision import NO_INDICATION, WINDOW_UNUSED
from hotcold.policies.follower import Follower, PolicyConfig, register_follower

__all__ = ["FOLLOWER", "StaticConfig", "static_step", "step"]

#: a follower's module: compiled into the entry points generated for it
__hotcold_plugin__ = True


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def static_step(p, s, reading: float, valid: bool, heading: float):
    """The decision tuple (``hotcold.policies.decision``): never move, keep the heading."""
    if valid:
        s.halted = 1 if reading >= p.halt_dbm else 0
    return False, heading, s.halted == 1, WINDOW_UNUSED, NO_INDICATION


class StaticConfig(PolicyConfig):
    """The static control robot has no options of its own."""

    name: Literal["static"] = "static"


@njit(nogil=True, error_model="numpy", inline="always")
def step(p, s, buf, reading, valid, x, y, h, aux, turning):
    """The follower's step (``hotcold.policies.follower``): :func:`static_step`."""
    return static_step(p, s, reading, valid, h)


FOLLOWER = register_follower(
    Follower(
        name="static",
        options=StaticConfig,
        step=step,
        summary="the static control robot of the paper: never moves",
    )
)
