"""The drive stage: unicycle motion on a heading, with direction changes that take time.

A robot's pose is a ``ROBOT_DTYPE`` record (position [m], heading [rad] with its cached
cosine and sine, so a straight drive costs no trigonometry, and the cycles left of a turn in
progress); its drive is a ``DRIVE_DTYPE`` record. A commanded heading that differs from the
current one by more than ``free_turn_rad`` is a direction change; smaller corrections are
made while driving, at no time cost. Two drives:

:func:`drive` (the open field)
    one step of ``step_m`` per cycle; a direction change sets the heading at once and the
    robot stands for ``turn_cycles`` cycles (the cycle of the command included).

:func:`drive_world` (a world with walls)
    continuous motion integrated in ``substeps`` steps per cycle. A direction change is a
    rotation in place at a uniform rate taking ``turn_cycles`` cycles (the same time as in
    the open field; the paper's prototype takes 2.5 s per stop–rotate–start). Before every
    forward step the two ultrasonic sensors are read (``hotcold.world.ultrasonic_ranges``)
    and the safety stage (``hotcold.safety``) turns the command and the ranges into the
    drive primitive to execute: forward, stand, or a manoeuvre's reverse (at the drive's
    speed) and rotation (at ``rotation_rad_s``); the drive reports the end of each of the
    manoeuvre's primitives to the stage, which yields the next, and the policy's commands
    are ignored until the manoeuvre ends. Every translation is cut at the first contact of
    the robot's disc with a wall (``hotcold.world.free_distance``), so the robot never
    passes through or overlaps a wall; a reverse (no sensor looks back) that meets a wall
    ends there. Sensors guard forward motion only: turning in place never sweeps new ground
    with a disc-shaped body.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from hotcold.safety import FORWARD, REVERSE, STAND, following, safety_done, safety_step
from hotcold.world.geometry import clearance, free_distance, ultrasonic_ranges

__all__ = [
    "ANTENNA_ANGLE",
    "DRIVE_DTYPE",
    "ROBOT_DTYPE",
    "antenna_position",
    "drive",
    "drive_world",
    "pack_drive",
    "pack_robots",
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
        ("turn_left", np.int64),  # cycles left of a direction change in progress (in a
        # world: 1 while a direction change or a safety manoeuvre is in progress)
        # drive_world's state: the primitive being executed
        ("phase", np.int64),  # PHASE_DRIVE, PHASE_ROTATE or PHASE_REVERSE
        ("rot_left", np.float64),  # [rad] signed rotation left of the current rotation
        ("rot_rate", np.float64),  # [rad/s] its rate
        ("back_left", np.float64),  # [m] left of the current reverse
    ]
)
DRIVE_DTYPE = np.dtype(
    [
        ("step_m", np.float64),  # distance driven in one cycle
        ("turn_cycles", np.int64),  # cycles a direction change takes
        ("free_turn_rad", np.float64),  # heading changes up to this are made while driving
        # drive_world only
        ("cycle_s", np.float64),  # [s]
        ("substeps", np.int64),  # integration steps per cycle
        ("speed_m_s", np.float64),  # forward and backing speed
        ("rotation_rad_s", np.float64),  # rate of an avoidance turn (0: instant)
        ("radius_m", np.float64),  # the body's disc
        ("sensor_forward_m", np.float64),  # the sensors: ahead of the centre,
        ("sensor_lateral_m", np.float64),  # to the left and right of it,
        ("sensor_half_angle_rad", np.float64),  # the half-angle of their wedge,
        ("sensor_range_m", np.float64),  # their maximum range
    ]
)


def pack_drive(cfg: Any) -> np.ndarray:
    """The ``DRIVE_DTYPE`` record of a configuration (a ``hotcold.sim.SimConfig``: its
    robot's speed, turns and geometry, the cycle length, and a world's sub-step)."""
    rec = np.zeros((), dtype=DRIVE_DTYPE)
    robot = cfg.robot
    g = robot.geometry
    rec["step_m"] = cfg.robot_step_m
    rec["turn_cycles"] = robot.turn_cycles
    rec["free_turn_rad"] = math.radians(robot.free_turn_deg)
    rec["cycle_s"] = cfg.cycle_s
    substep_s = cfg.world.substep_s if cfg.world is not None else cfg.cycle_s
    rec["substeps"] = max(1, math.ceil(cfg.cycle_s / substep_s - 1e-9))
    rec["speed_m_s"] = robot.speed_kmh / 3.6
    rec["rotation_rad_s"] = math.radians(robot.rotation_deg_s)
    rec["radius_m"] = g.radius_m
    rec["sensor_forward_m"] = g.sensor_forward_m
    rec["sensor_lateral_m"] = g.sensor_lateral_m
    rec["sensor_half_angle_rad"] = math.radians(g.sensor_half_angle_deg)
    rec["sensor_range_m"] = g.sensor_range_m
    return rec


def pack_robots(x, y, heading) -> np.ndarray:
    """``ROBOT_DTYPE`` records of robots standing at ``(x, y)`` [m] facing ``heading``
    [rad, in [0, 2π)] (arrays of one length), no turn or manoeuvre in progress."""
    heading = np.asarray(heading, dtype=np.float64)
    robot = np.zeros(heading.shape[0], dtype=ROBOT_DTYPE)
    robot["x"] = x
    robot["y"] = y
    robot["heading"] = heading
    robot["cos_h"] = np.cos(heading)
    robot["sin_h"] = np.sin(heading)
    return robot


#: a bound on the motion pieces of one step (each manoeuvre takes time, so it is never met)
MAX_PIECES = 64

PHASE_DRIVE = 0  # the safety stage's FORWARD or STAND
PHASE_ROTATE = 1  # a rotation: the policy's direction change, or the stage's ROTATE
PHASE_REVERSE = 2  # the stage's REVERSE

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
    # heading % 2π, without the division where one turn's correction gives the same value:
    # on [2π, 4π) the subtraction is exact (Sterbenz), on [-2π, 0) it is the modulo's own
    # final step (and -0.0 becomes +0.0, as in the modulo)
    if 0.0 <= heading < TWO_PI:
        h = heading + 0.0
    elif TWO_PI <= heading < 2.0 * TWO_PI:
        h = heading - TWO_PI
    elif -TWO_PI <= heading < 0.0:
        h = heading + TWO_PI
    else:
        h = heading % TWO_PI
    robot.heading = h
    robot.cos_h = math.cos(h)
    robot.sin_h = math.sin(h)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def drive(robot, params, move: bool, new_heading: float) -> bool:
    """Execute one cycle's command on the ``robot`` record in place; return whether it
    translated."""
    if new_heading != robot.heading:
        if params.turn_cycles > 0 and abs(wrap_angle(new_heading - robot.heading)) > (
            params.free_turn_rad
        ):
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


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _translate(robot, params, segments, sign: float, dist: float, free: bool, trace, n: int):
    # move by up to ``dist`` along sign·heading, stopping at the first contact with a wall
    # (``free``: the caller knows no wall is that close); returns the distance moved and
    # the trace count
    dx = sign * robot.cos_h
    dy = sign * robot.sin_h
    moved = dist
    if not free:
        moved = free_distance(segments, robot.x, robot.y, dx, dy, params.radius_m, dist)
        if moved < dist:  # touching: stay a hair off the wall
            moved = max(0.0, moved - 1e-9)
    robot.x += moved * dx
    robot.y += moved * dy
    if n < trace.shape[0]:
        trace[n, 0] = robot.x
        trace[n, 1] = robot.y
        n += 1
    return moved, n


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _start_manoeuvre(robot, params, primitive: int, value: float) -> None:
    # begin executing the safety stage's REVERSE or ROTATE
    if primitive == REVERSE:
        robot.phase = PHASE_REVERSE
        robot.back_left = value
    else:
        robot.phase = PHASE_ROTATE
        robot.rot_left = value
        robot.rot_rate = params.rotation_rad_s


@njit(cache=True, nogil=True, error_model="numpy")
def drive_world(
    robot,
    params,
    safety,
    stage,
    segments: np.ndarray,
    move: bool,
    new_heading: float,
    seen: float,
    trace: np.ndarray,
) -> tuple[bool, int, int]:
    """Execute one cycle of the command ``(move, new_heading)`` in a world of wall
    ``segments`` (the module docstring); ``seen`` is the heading the policy was given (a
    command equal to it changes nothing, so a turn in progress goes on). ``safety`` is the
    ``SAFETY_DTYPE`` record of the safety rule and ``stage`` the robot's
    ``SAFETY_STATE_DTYPE`` record (``hotcold.safety``). The position after every
    translation is written to ``trace[i]`` while it has rows. Returns
    ``(moved, manoeuvres, traced)``: whether the robot translated, the safety manoeuvres
    started and the rows of ``trace`` written.

    Far from walls nothing is computed per wall: with ``c`` the distance from the centre to
    the nearest wall, no sensor (at most ``reach`` from the centre) can read less than
    ``c - reach``, and the body can move ``c - radius`` freely; so while the robot has moved
    less than ``slack = c - max(radius, reach + min_range)`` since ``c`` was measured, no
    sensor can see an obstacle (the stage is given NaN ranges: nothing near) and no move can
    touch a wall, and the result is the same as reading the sensors and testing every wall
    at every step.
    """
    if following(stage) and new_heading != seen:
        dh = wrap_angle(new_heading - robot.heading)
        turn_s = params.turn_cycles * params.cycle_s
        if turn_s > 0.0 and abs(dh) > params.free_turn_rad:
            robot.phase = PHASE_ROTATE
            robot.rot_left = dh
            robot.rot_rate = abs(dh) / turn_s
        else:
            set_heading(robot, new_heading)
            robot.phase = PHASE_DRIVE
    dt = params.cycle_s / params.substeps
    v = params.speed_m_s
    sensing = safety.senses != 0
    guard = params.radius_m
    if sensing:
        reach = math.sqrt(params.sensor_forward_m**2 + params.sensor_lateral_m**2)
        guard = max(guard, reach + safety.min_range_m)
    slack = -1.0  # distance the robot can still move with nothing to test (unknown yet)
    moved = False
    events = 0
    n = 0
    for _ in range(params.substeps):
        t = dt  # time left of this step [s]
        pieces = 0
        while t > 1e-12 and pieces < MAX_PIECES:
            pieces += 1
            phase = robot.phase
            if phase == PHASE_ROTATE:
                need = abs(robot.rot_left) / robot.rot_rate if robot.rot_rate > 0.0 else 0.0
                if need <= t + 1e-12:
                    set_heading(robot, robot.heading + robot.rot_left)
                    robot.rot_left = 0.0
                    robot.phase = PHASE_DRIVE
                    t -= need
                    if not following(stage):  # the stage's rotation: its manoeuvre ends
                        safety_done(stage)
                else:
                    a = math.copysign(robot.rot_rate * t, robot.rot_left)
                    set_heading(robot, robot.heading + a)
                    robot.rot_left -= a
                    t = 0.0
            elif phase == PHASE_REVERSE:
                dist = min(robot.back_left, v * t)
                if slack < dist:
                    slack = clearance(segments, robot.x, robot.y) - guard
                done, n = _translate(robot, params, segments, -1.0, dist, slack >= dist, trace, n)
                slack -= done
                moved = moved or done > 0.0
                t -= dist / v
                robot.back_left -= dist
                if done < dist or robot.back_left <= 1e-12:  # backed up, or met a wall
                    robot.back_left = 0.0
                    primitive, value = safety_done(stage)
                    _start_manoeuvre(robot, params, primitive, value)
            else:
                dist = v * t
                left = np.nan
                right = np.nan
                if move:
                    if slack < dist:
                        slack = clearance(segments, robot.x, robot.y) - guard
                    if sensing and slack < dist:
                        left, right = ultrasonic_ranges(
                            segments,
                            robot.x,
                            robot.y,
                            robot.heading,
                            params.sensor_forward_m,
                            params.sensor_lateral_m,
                            params.sensor_half_angle_rad,
                            params.sensor_range_m,
                        )
                primitive, value = safety_step(safety, stage, move, left, right)
                if primitive == STAND:
                    break
                if primitive != FORWARD:  # a manoeuvre starts
                    events += 1
                    if primitive == REVERSE and not v > 0.0:  # no speed: nothing to reverse
                        primitive, value = safety_done(stage)
                    _start_manoeuvre(robot, params, primitive, value)
                    continue
                done, n = _translate(robot, params, segments, 1.0, dist, slack >= dist, trace, n)
                slack -= done
                moved = moved or done > 0.0
                t = 0.0
    robot.turn_left = 0 if robot.phase == PHASE_DRIVE else 1
    return moved, events, n
