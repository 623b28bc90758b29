"""Robot motion: unicycle steps on a heading, with direction changes that take time.

Robot state row: ``[x, y, heading, turn_left]`` (m, m, rad, cycles). A commanded heading
that differs from the current one by more than ``free_turn`` [rad] is a direction change:
the robot stands for ``turn_cycles`` cycles (the cycle of the command included) and then
drives on the new heading. Smaller corrections are made while driving.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["ROBOT_SIZE", "drive", "wrap_angle"]

RB_X = 0
RB_Y = 1
RB_HEADING = 2
RB_TURN_LEFT = 3
ROBOT_SIZE = 4

TWO_PI = 2.0 * math.pi


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def wrap_angle(a: float) -> float:
    """Angle in [-π, π)."""
    return (a + math.pi) % TWO_PI - math.pi


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def drive(
    robot: np.ndarray,
    move: bool,
    new_heading: float,
    step_m: float,
    turn_cycles: int,
    free_turn: float,
) -> bool:
    """Execute one cycle's command on ``robot`` in place; return whether it translated."""
    if new_heading != robot[RB_HEADING]:
        dh = wrap_angle(new_heading - robot[RB_HEADING])
        if turn_cycles > 0 and abs(dh) > free_turn:
            robot[RB_TURN_LEFT] = turn_cycles
        robot[RB_HEADING] = new_heading % TWO_PI
    if robot[RB_TURN_LEFT] > 0:
        robot[RB_TURN_LEFT] -= 1
        return False
    if move:
        robot[RB_X] += step_m * math.cos(robot[RB_HEADING])
        robot[RB_Y] += step_m * math.sin(robot[RB_HEADING])
        return True
    return False
