"""The safety stage: the layer between a policy's decision and the drive.

Every cycle the engine (and the robot runtime) passes the policy's command through
:func:`safety_filter` before the drive executes it; a filter may replace the command (for
example to back away from an obstacle). The filters are named in
``hotcold.registry.SAFETY_FILTERS``; ``none`` passes every command through unchanged, which
is the open-field setting of the paper's simulations (section 5.1), where nothing can be hit.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hotcold.registry import SAFETY_FILTERS

__all__ = ["SAFETY_DTYPE", "safety_filter"]

SAFETY_NONE = SAFETY_FILTERS["none"]

SAFETY_DTYPE = np.dtype([("filter", np.int64)])  # SAFETY_FILTERS code


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def safety_filter(params, move: bool, heading: float) -> tuple[bool, float]:
    """The command ``(move, heading)`` the drive executes."""
    if params.filter == SAFETY_NONE:
        return move, heading
    return False, heading  # an unknown filter stops the robot
