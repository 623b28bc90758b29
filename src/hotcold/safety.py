"""The safety stage: the layer between a policy's decision and the drive.

Every cycle the engine (and the robot runtime) passes the policy's command through
:func:`safety_filter` before the drive executes it; a filter may replace the command (for
example to back away from an obstacle). The filters are named in
``hotcold.registry.SAFETY_FILTERS``; ``none`` passes every command through unchanged, which
is the open-field setting of the paper's simulations (section 5.1), where nothing can be hit.

Obstacle avoidance (section 5.2.1 of the paper) is a rule on the two ultrasonic ranges,
:func:`avoidance`: it returns the manoeuvre (a distance to back up, then an angle to turn)
that replaces the policy's command, or no manoeuvre. Angles are counter-clockwise positive
(a positive turn is to the left), as everywhere in the project.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hotcold.registry import SAFETY_FILTERS

__all__ = ["SAFETY_DTYPE", "avoidance", "pack_safety", "safety_filter"]

SAFETY_NONE = SAFETY_FILTERS["none"]
SAFETY_ULTRASONIC = SAFETY_FILTERS["ultrasonic"]
SAFETY_PROTOTYPE = SAFETY_FILTERS["ultrasonic_prototype"]

SAFETY_DTYPE = np.dtype(
    [
        ("filter", np.int64),  # SAFETY_FILTERS code
        ("min_range_m", np.float64),  # a sensor below this sees an obstacle
        ("back_m", np.float64),  # distance backed up before the turn
        ("turn_both_rad", np.float64),  # turn when both sensors see an obstacle
        ("turn_side_rad", np.float64),  # turn away from an obstacle seen by one sensor
    ]
)

#: the paper's values (section 5.2.1) and the published program's (PROTOTYPE.md)
_DEFAULTS = {
    "none": (0.25, 0.0, 0.0, 0.0),
    "ultrasonic": (0.25, 0.10, math.radians(45.0), math.radians(10.0)),
    "ultrasonic_prototype": (0.25, 0.0, math.radians(180.0), math.radians(10.0)),
}


def pack_safety(name: str, out: np.ndarray | None = None) -> np.ndarray:
    """A ``SAFETY_DTYPE`` record for the filter ``name`` with its documented values."""
    rec = np.zeros((), dtype=SAFETY_DTYPE) if out is None else out
    rec["filter"] = SAFETY_FILTERS[name]
    (rec["min_range_m"], rec["back_m"], rec["turn_both_rad"], rec["turn_side_rad"]) = _DEFAULTS[
        name
    ]
    return rec


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def avoidance(params, left_m: float, right_m: float) -> tuple[bool, float, float]:
    """The manoeuvre the ranges of the left and right ultrasonic sensors [m] call for:
    ``(triggered, back_m, turn_rad)``. A NaN range (no echo, or no sensor) sees nothing."""
    if params.filter == SAFETY_NONE:
        return False, 0.0, 0.0
    near_left = left_m < params.min_range_m
    near_right = right_m < params.min_range_m
    if near_left and near_right:
        return True, params.back_m, params.turn_both_rad
    if near_right:  # obstacle on the right: turn left
        return True, params.back_m, params.turn_side_rad
    if near_left:  # obstacle on the left: turn right
        return True, params.back_m, -params.turn_side_rad
    return False, 0.0, 0.0


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def safety_filter(params, move: bool, heading: float) -> tuple[bool, float]:
    """The command ``(move, heading)`` the drive executes."""
    if params.filter <= SAFETY_PROTOTYPE:  # the avoidance filters act through avoidance()
        return move, heading
    return False, heading  # an unknown filter stops the robot
