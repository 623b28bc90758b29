"""Robot motion: unicycle steps on a heading, with direction changes that take time.

Robot state row: ``[x, y, heading, turn_left, cos(heading), sin(heading)]`` (m, m, rad,
cycles); the cosine and sine are cached so a straight drive costs no trigonometry. A
commanded heading that differs from the current one by more than ``free_turn`` [rad] is a
direction change: the robot stands for ``turn_cycles`` cycles (the cycle of the command
included) and then drives on the new heading. Smaller corrections are made while driving.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["ROBOT_SIZE", "drive", "set_heading", "wrap_angle"]

RB_X = 0
RB_Y = 1
RB_HEADING = 2
RB_TURN_LEFT = 3
RB_COS = 4
RB_SIN = 5
ROBOT_SIZE = 6

TWO_PI = 2.0 * math.pi


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def wrap_angle(a: float) -> float:
    """Angle in [-π, π)."""
    return (a + math.pi) % TWO_PI - math.pi


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def set_heading(robot: np.ndarray, heading: float) -> None:
    """Set the heading [rad] (wrapped to [0, 2π)) and its cached cosine and sine."""
    h = heading % TWO_PI
    robot[RB_HEADING] = h
    robot[RB_COS] = math.cos(h)
    robot[RB_SIN] = math.sin(h)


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
        set_heading(robot, new_heading)
    if robot[RB_TURN_LEFT] > 0:
        robot[RB_TURN_LEFT] -= 1
        return False
    if move:
        robot[RB_X] += step_m * robot[RB_COS]
        robot[RB_Y] += step_m * robot[RB_SIN]
        return True
    return False
