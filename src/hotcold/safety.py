"""The safety stage: a compiled state machine between a follower's command and the drive.

The stage takes the follower's command (drive on, or stand) and the two ultrasonic ranges
and yields the drive primitive to execute:

``FORWARD``
    drive on (the follower's command, at the follower's heading);
``STAND``
    stand (the follower's command);
``REVERSE`` by ``value`` [m]
    back up in a straight line (no sensor looks back; the drive ends it early at a wall);
``ROTATE`` by ``value`` [rad]
    rotate in place (counter-clockwise positive: a positive turn is to the left).

The rule (:func:`avoidance`, section 5.2.1 of the paper) acts while the robot follows and
would drive on: an obstacle closer than ``min_range_m`` to a sensor starts a manoeuvre,
``REVERSE`` by ``back_m`` (left out when it is 0), then ``ROTATE`` by the rule's turn. While
a manoeuvre lasts the follower's commands are ignored; the drive reports the end of each of
its primitives with :func:`safety_done`, which yields the next one, or ``RESUME`` once the
manoeuvre is over and the follower's command applies again (:func:`following`). A NaN range
(no echo, or no sensor) sees nothing. The follower's heading is not a primitive of the stage:
the drive turns to it as a direction change of its own (at the drive's turn time), and only
while the stage follows. In the open field nothing can be hit and there is no stage.

The stage's state is a ``SAFETY_STATE_DTYPE`` record per robot (:func:`pack_safety_state`),
its values a ``SAFETY_DTYPE`` record per setting (:func:`pack_safety`, from the rule's
entry in ``hotcold.safety_rules``). Both executors call these same functions: the engine's
drive among walls (``hotcold.sim.motion.drive_world``, which integrates the primitives,
cuts them at walls and turns at the drive's rates) and the robot runtime's loop
(``hotcold.runtime.loop``, through :class:`SafetyStage`, on its ``Drive``'s
``forward``/``stop``/``reverse``/``rotate``). The manoeuvre is sequenced here only.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hotcold.errors import ConfigError
from hotcold.safety_rules import get_safety_rule

__all__ = [
    "FORWARD",
    "PRIMITIVES",
    "RESUME",
    "REVERSE",
    "ROTATE",
    "SAFETY_DTYPE",
    "SAFETY_STATE_DTYPE",
    "STAND",
    "SafetyStage",
    "avoidance",
    "following",
    "pack_safety",
    "pack_safety_state",
    "safety_done",
    "safety_step",
]

#: the drive primitives (and ``RESUME``: a manoeuvre is over, the follower's command applies)
FORWARD, STAND, REVERSE, ROTATE, RESUME = range(5)
PRIMITIVES = ("forward", "stand", "reverse", "rotate", "resume")

SAFETY_DTYPE = np.dtype(
    [
        ("senses", np.int64),  # 1: the rule reads the ultrasonic sensors
        ("min_range_m", np.float64),  # a sensor below this sees an obstacle
        ("back_m", np.float64),  # distance backed up before the turn
        ("turn_both_rad", np.float64),  # turn when both sensors see an obstacle
        ("turn_side_rad", np.float64),  # turn away from an obstacle seen by one sensor
    ]
)
SAFETY_STATE_DTYPE = np.dtype(
    [
        # FORWARD (the follower's commands apply: FORWARD or STAND), or the manoeuvre's
        # primitive in progress: REVERSE or ROTATE
        ("mode", np.int64),
        ("value", np.float64),  # that primitive's distance [m] or angle [rad]
        ("turn_rad", np.float64),  # the manoeuvre's rotation, after its reverse
        ("left_m", np.float64),  # the ranges that started the last manoeuvre [m]
        ("right_m", np.float64),
        ("avoidances", np.int64),  # manoeuvres started so far
    ]
)


def pack_safety(name: str, out: np.ndarray | None = None) -> np.ndarray:
    """A ``SAFETY_DTYPE`` record of the rule registered as ``name``."""
    rule = get_safety_rule(name)
    rec = np.zeros((), dtype=SAFETY_DTYPE) if out is None else out
    rec["senses"] = 1 if rule.senses else 0
    rec["min_range_m"] = rule.min_range_m
    rec["back_m"] = rule.back_m
    rec["turn_both_rad"] = math.radians(rule.turn_both_deg)
    rec["turn_side_rad"] = math.radians(rule.turn_side_deg)
    return rec


def pack_safety_state(n: int | None = None) -> np.ndarray:
    """The stage's state at the start of a run: ``n`` records (None: one 0-d record)."""
    rec = np.zeros(() if n is None else n, dtype=SAFETY_STATE_DTYPE)
    rec["mode"] = FORWARD
    rec["left_m"] = np.nan
    rec["right_m"] = np.nan
    return rec


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def avoidance(params, left_m: float, right_m: float) -> tuple[bool, float, float]:
    """The manoeuvre the ranges of the left and right ultrasonic sensors [m] call for:
    ``(triggered, back_m, turn_rad)``. A NaN range (no echo, or no sensor) sees nothing."""
    if params.senses == 0:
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
def following(state) -> bool:
    """Whether the follower's commands apply (no manoeuvre in progress)."""
    return state.mode == FORWARD


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _start(state, primitive: int, value: float) -> tuple[int, float]:
    state.mode = primitive
    state.value = value
    return primitive, value


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def safety_step(params, state, move: bool, left_m: float, right_m: float) -> tuple[int, float]:
    """The primitive ``(FORWARD | STAND | REVERSE | ROTATE, value)`` for the follower's
    command ``move`` and the ranges [m] read now, while the stage follows
    (:func:`following`); a ``REVERSE`` or ``ROTATE`` starts a manoeuvre."""
    if not move:
        return STAND, 0.0
    triggered, back_m, turn_rad = avoidance(params, left_m, right_m)
    if not triggered:
        return FORWARD, 0.0
    state.avoidances += 1
    state.left_m = left_m
    state.right_m = right_m
    state.turn_rad = turn_rad
    if back_m > 0.0:
        return _start(state, REVERSE, back_m)
    return _start(state, ROTATE, turn_rad)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def safety_done(state) -> tuple[int, float]:
    """The drive has ended the manoeuvre's primitive in progress (a reverse may end early,
    at a wall): the next one, ``(ROTATE, angle)``, or ``(RESUME, 0)`` when the manoeuvre is
    over."""
    if state.mode == REVERSE:
        return _start(state, ROTATE, state.turn_rad)
    state.mode = FORWARD
    state.value = 0.0
    return RESUME, 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def _step_one(params, states, move: bool, left_m: float, right_m: float) -> tuple[int, float]:
    return safety_step(params[0], states[0], move, left_m, right_m)


@njit(cache=True, nogil=True, error_model="numpy")
def _done_one(states) -> tuple[int, float]:
    return safety_done(states[0])


class SafetyStage:
    """The stage for one robot, from Python (the robot runtime): the compiled
    :func:`safety_step` and :func:`safety_done` on a rule's record (``pack_safety(name)``)
    and a state record of its own."""

    def __init__(self, params=None) -> None:
        rec = pack_safety("none") if params is None else params
        if getattr(rec, "dtype", None) != SAFETY_DTYPE or getattr(rec, "shape", ()) != ():
            raise ConfigError(
                f"safety: expected a SAFETY_DTYPE record (hotcold.safety.pack_safety(name)), "
                f"got {rec!r}"
            )
        self.params = np.zeros(1, dtype=SAFETY_DTYPE)
        self.params[0] = rec
        self.state = pack_safety_state(1)

    @property
    def senses(self) -> bool:
        """Whether the rule reads the ultrasonic sensors."""
        return bool(self.params["senses"][0])

    @property
    def following(self) -> bool:
        return int(self.state["mode"][0]) == FORWARD

    @property
    def turn_rad(self) -> float:
        """The rotation of the last manoeuvre started."""
        return float(self.state["turn_rad"][0])

    def step(self, move: bool, left_m: float, right_m: float) -> tuple[int, float]:
        """:func:`safety_step` (while :attr:`following`)."""
        primitive, value = _step_one(self.params, self.state, bool(move), left_m, right_m)
        return int(primitive), float(value)

    def done(self) -> tuple[int, float]:
        """:func:`safety_done`: the drive has ended the manoeuvre's primitive."""
        primitive, value = _done_one(self.state)
        return int(primitive), float(value)
