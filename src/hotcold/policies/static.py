"""The static control robot: it never moves. It still applies the halt test to its readings,
so "cycles in halt" counts the cycles in which the target came within the halt distance."""

from __future__ import annotations

import numpy as np
from numba import njit

from hotcold.layout import PF_HALT_DBM, SI_HALTED

__all__ = ["static_step"]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def static_step(
    params_f: np.ndarray, state_i: np.ndarray, reading: float, valid: bool, heading: float
) -> tuple[bool, float, bool]:
    """Return ``(move, new_heading, halted)``: never move, keep the heading."""
    if valid:
        state_i[SI_HALTED] = 1 if reading >= params_f[PF_HALT_DBM] else 0
    return False, heading, state_i[SI_HALTED] == 1
