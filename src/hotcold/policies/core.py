"""Dispatch from a policy code to its decision function, for one robot or a batch.

The signal-loss rule is applied here, on top of every policy: after ``PI_LOSS_CYCLES``
consecutive missing readings the signal counts as lost, and the robot either carries on as
the policy says (``LOSS_CONTINUE``), stands until a reading arrives (``LOSS_STOP``), or
turns back by 180° (``LOSS_REVERSE``; again after every further ``PI_LOSS_CYCLES`` missing
readings, so a robot that finds no signal shuttles around the place where it lost it rather
than driving away). The halt state the policy reports is kept, and the rule never makes a
robot move that its policy keeps still (a halted robot, the static control).

``policy_step`` is what the simulator kernel calls for every robot and cycle;
``policy_step_batch`` is the same call looped over a batch, used by the Python-facing
controllers (and so by the robot runtime with a batch of one).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hotcold.layout import (
    LOSS_REVERSE,
    LOSS_STOP,
    PI_LOSS_CYCLES,
    PI_LOSS_MODE,
    PI_POLICY,
    POLICY_HOTCOLD,
    POLICY_STATIC,
    POLICY_TRILATERATION,
    SI_MISSING,
)
from hotcold.policies.hotcold import hotcold_step
from hotcold.policies.static import static_step
from hotcold.policies.trilateration import trilateration_step

__all__ = ["policy_step", "policy_step_batch"]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def policy_step(
    params_f: np.ndarray,
    params_i: np.ndarray,
    state_f: np.ndarray,
    state_i: np.ndarray,
    buf: np.ndarray,
    reading: float,
    valid: bool,
    x: float,
    y: float,
    heading: float,
    truth: float,
) -> tuple[bool, float, bool]:
    """One decision of one robot: ``(move, new_heading, halted)``.

    ``truth`` is the true distance [m] (simulation only, for scoring), else NaN.
    """
    code = params_i[PI_POLICY]
    if code == POLICY_HOTCOLD:
        move, new_heading, halted = hotcold_step(
            params_f, params_i, state_f, state_i, buf, reading, valid, heading, truth
        )
    elif code == POLICY_TRILATERATION:
        move, new_heading, halted = trilateration_step(
            params_f, params_i, state_f, state_i, buf, reading, valid, x, y, heading
        )
    elif code == POLICY_STATIC:
        move, new_heading, halted = static_step(params_f, state_i, reading, valid, heading)
    else:
        move, new_heading, halted = False, heading, False
    # the signal-loss rule (module docstring)
    if valid:
        state_i[SI_MISSING] = 0
        return move, new_heading, halted
    state_i[SI_MISSING] += 1
    limit = params_i[PI_LOSS_CYCLES]
    if state_i[SI_MISSING] < limit or halted:
        return move, new_heading, halted
    mode = params_i[PI_LOSS_MODE]
    if mode == LOSS_STOP:
        return False, heading, halted
    if mode == LOSS_REVERSE and state_i[SI_MISSING] % limit == 0:
        return move, heading + np.pi, halted
    return move, new_heading, halted


@njit(cache=True, nogil=True, error_model="numpy")
def policy_step_batch(
    params_f: np.ndarray,
    params_i: np.ndarray,
    state_f: np.ndarray,
    state_i: np.ndarray,
    buf: np.ndarray,
    readings: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    heading: np.ndarray,
    out_move: np.ndarray,
    out_heading: np.ndarray,
    out_halted: np.ndarray,
) -> None:
    """``policy_step`` for every robot of a batch; NaN readings are missing readings."""
    for r in range(readings.shape[0]):
        z = readings[r]
        move, new_heading, halted = policy_step(
            params_f[r],
            params_i[r],
            state_f[r],
            state_i[r],
            buf[r],
            z,
            not np.isnan(z),
            x[r],
            y[r],
            heading[r],
            np.nan,
        )
        out_move[r] = move
        out_heading[r] = new_heading
        out_halted[r] = halted
