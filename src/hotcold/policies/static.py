"""The static control robot: it never moves. It still applies the halt test to its readings,
so "cycles in halt" counts the cycles in which the target came within the halt distance."""

from __future__ import annotations

from numba import njit

from hotcold.policies.decision import NO_INDICATION, WINDOW_UNUSED

__all__ = ["static_step"]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def static_step(p, s, reading: float, valid: bool, heading: float):
    """The decision tuple (``hotcold.policies.decision``): never move, keep the heading."""
    if valid:
        s.halted = 1 if reading >= p.halt_dbm else 0
    return False, heading, s.halted == 1, WINDOW_UNUSED, NO_INDICATION
