"""The drive stage: unicycle steps on a heading, with direction changes that take time.

A robot's pose is a ``ROBOT_DTYPE`` record (position [m], heading [rad] with its cached
cosine and sine, so a straight drive costs no trigonometry, and the cycles left of a turn in
progress); its drive is a ``DRIVE_DTYPE`` record. A commanded heading that differs from the
current one by more than ``free_turn_rad`` is a direction change: the robot stands for
``turn_cycles`` cycles (the cycle of the command included) and then drives on the new
heading. Smaller corrections are made while driving, at no time cost.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "ANTENNA_ANGLE",
    "DRIVE_DTYPE",
    "ROBOT_DTYPE",
    "antenna_position",
    "drive",
    "set_heading",
    "wrap_angle",
]

ROBOT_DTYPE = np.dtype(
    [
        ("x", np.float64),  # [m]
        ("y", np.float64),  # [m]
        ("heading", np.float64),  # [rad], in [0, 2π)
        ("cos_h", np.float64),
        ("sin_h", np.float64),
        ("turn_left", np.int64),  # cycles left of a direction change in progress
    ]
)
DRIVE_DTYPE = np.dtype(
    [
        ("step_m", np.float64),  # distance driven in one cycle
        ("turn_cycles", np.int64),  # cycles a direction change takes
        ("free_turn_rad", np.float64),  # heading changes up to this are made while driving
    ]
)

TWO_PI = 2.0 * math.pi
#: a three-antenna robot: antenna 0 at its centre, antennas 1 and 2 at ±30° about the
#: heading, one antenna spacing from the centre (an equilateral triangle pointing ahead)
ANTENNA_ANGLE = math.pi / 6.0


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def antenna_position(robot, side: float, spacing_m: float) -> tuple[float, float]:
    """Where extra antenna ``side`` (+1: left, -1: right) of the ``robot`` record is."""
    a = robot.heading + side * ANTENNA_ANGLE
    return robot.x + spacing_m * math.cos(a), robot.y + spacing_m * math.sin(a)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def wrap_angle(a: float) -> float:
    """Angle in [-π, π)."""
    return (a + math.pi) % TWO_PI - math.pi


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def set_heading(robot, heading: float) -> None:
    """Set the heading [rad] (wrapped to [0, 2π)) and its cached cosine and sine."""
    h = heading % TWO_PI
    robot.heading = h
    robot.cos_h = math.cos(h)
    robot.sin_h = math.sin(h)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def drive(robot, params, move: bool, new_heading: float) -> bool:
    """Execute one cycle's command on the ``robot`` record in place; return whether it
    translated."""
    if new_heading != robot.heading:
        dh = wrap_angle(new_heading - robot.heading)
        if params.turn_cycles > 0 and abs(dh) > params.free_turn_rad:
            robot.turn_left = params.turn_cycles
        set_heading(robot, new_heading)
    if robot.turn_left > 0:
        robot.turn_left -= 1
        return False
    if move:
        robot.x += params.step_m * robot.cos_h
        robot.y += params.step_m * robot.sin_h
        return True
    return False
