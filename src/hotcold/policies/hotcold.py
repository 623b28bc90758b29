"""The Hot-Cold decision core (Algorithm 1 of the paper), one robot per call.

Readings are grouped into windows of SWS samples; each window is reduced to one value by
the estimator (the window mean in the paper); the values are compared in non-overlapping
pairs. If the second value of a pair is lower than the first ("cold"), the robot turns by
φ; otherwise ("hot") it keeps its heading. A reading at (reference) or above (Algorithm 1)
the halt threshold halts the robot. Two cycle-level variants exist:

``algorithm1``
    A literal transcription of Algorithm 1: the robot moves after every sample of a window
    except the last; after the pair's last sample it turns if cold and moves, unless that
    last sample was a halt (``IsHalt``). A sample halts when RSSI > threshold.

``reference``
    The published simulator (``REFERENCE-SIM.md``): the robot moves on every non-halted
    cycle; a sample halts when RSSI ≥ threshold; while halted the window bookkeeping goes on
    (a full window fills the current slot and the slot advances) but no comparison is made;
    a robot that was halted on the previous cycle does not turn; on the first reading of a
    run only the window is filled (a window filled then lands in slot 0 without advancing).

Scoring (simulation only): when the true distance of each reading is passed as ``truth``,
the mean true distance of every window is kept beside its value, and each comparison
counts as *correct* when its indication (cold = the second value is lower) agrees with the
sign of the change of the mean true distance over the same pair (cold = it grew). Decisions
never use it; the robot runtime passes NaN.

Missing reading (``valid`` false): the window, slots and filter are untouched and no
comparison is made; the robot keeps its last halt state (a halted robot stays halted, a
moving robot moves one step on its current heading).

The function does no I/O and keeps all state in the caller's arrays, so the simulator
(batches of thousands of robots) and the robot runtime (a batch of one) share it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hotcold.estimators import estimator_add, estimator_value
from hotcold.layout import (
    PF_HALT_DBM,
    PF_PHI,
    PI_ESTIMATOR,
    PI_SWS,
    PI_VARIANT,
    SF_SLOT0,
    SF_SLOT1,
    SF_TRUE0,
    SF_TRUE1,
    SF_TRUE_SUM,
    SI_CORRECT,
    SI_COUNT,
    SI_DECISIONS,
    SI_HALTED,
    SI_PAIR,
    SI_SLOT,
    SI_STARTED,
    VARIANT_ALGORITHM1,
)

__all__ = ["hotcold_step"]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _close_truth(state_f, count, slot):
    mean = state_f[SF_TRUE_SUM] / count
    state_f[SF_TRUE_SUM] = 0.0
    if slot == 0:
        state_f[SF_TRUE0] = mean
    else:
        state_f[SF_TRUE1] = mean


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _score(state_f, state_i, cold):
    t0 = state_f[SF_TRUE0]
    t1 = state_f[SF_TRUE1]
    if not (np.isnan(t0) or np.isnan(t1)):
        state_i[SI_DECISIONS] += 1
        if cold == (t1 > t0):
            state_i[SI_CORRECT] += 1


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _algorithm1(params_f, params_i, state_f, state_i, window, reading, heading, truth):
    sws = params_i[PI_SWS]
    code = params_i[PI_ESTIMATOR]
    count = state_i[SI_COUNT]
    estimator_add(code, params_f, state_f, state_i, window, count, reading)
    state_f[SF_TRUE_SUM] += truth
    count += 1  # i: index of this sample in the window, 1-based
    is_halt = reading > params_f[PF_HALT_DBM]
    move = (not is_halt) and count < sws
    new_heading = heading
    if count == sws:
        value = estimator_value(code, state_f, window, count)
        _close_truth(state_f, count, state_i[SI_PAIR])
        count = 0
        if state_i[SI_PAIR] == 0:
            state_f[SF_SLOT0] = value
            state_i[SI_PAIR] = 1
        else:
            state_f[SF_SLOT1] = value
            state_i[SI_PAIR] = 0
            if not is_halt:
                cold = state_f[SF_SLOT0] > state_f[SF_SLOT1]
                _score(state_f, state_i, cold)
                if cold:
                    new_heading = heading + params_f[PF_PHI]
                move = True
    state_i[SI_COUNT] = count
    return move, new_heading, is_halt


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _reference(params_f, params_i, state_f, state_i, window, reading, heading, truth):
    sws = params_i[PI_SWS]
    code = params_i[PI_ESTIMATOR]
    count = state_i[SI_COUNT]
    new_heading = heading
    if state_i[SI_STARTED] == 0:
        # first reading of the run: only fill the window
        state_i[SI_STARTED] = 1
        estimator_add(code, params_f, state_f, state_i, window, count, reading)
        state_f[SF_TRUE_SUM] += truth
        count += 1
        if count == sws:
            state_f[SF_SLOT0] = estimator_value(code, state_f, window, count)
            _close_truth(state_f, count, 0)
            count = 0
        state_i[SI_COUNT] = count
        return True, new_heading, False
    halted = reading >= params_f[PF_HALT_DBM]
    estimator_add(code, params_f, state_f, state_i, window, count, reading)
    state_f[SF_TRUE_SUM] += truth
    count += 1
    if count == sws:
        value = estimator_value(code, state_f, window, count)
        slot = state_i[SI_SLOT]
        _close_truth(state_f, count, slot)
        count = 0
        if slot == 0:
            state_f[SF_SLOT0] = value
        else:
            state_f[SF_SLOT1] = value
        if halted:
            state_i[SI_SLOT] = 1 - slot
        elif slot == 1:
            cold = state_f[SF_SLOT1] < state_f[SF_SLOT0]
            _score(state_f, state_i, cold)
            if cold and state_i[SI_HALTED] == 0:
                new_heading = heading + params_f[PF_PHI]
            state_i[SI_SLOT] = 0
        else:
            state_i[SI_SLOT] = 1
    state_i[SI_COUNT] = count
    return not halted, new_heading, halted


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def hotcold_step(
    params_f: np.ndarray,
    params_i: np.ndarray,
    state_f: np.ndarray,
    state_i: np.ndarray,
    window: np.ndarray,
    reading: float,
    valid: bool,
    heading: float,
    truth: float,
) -> tuple[bool, float, bool]:
    """Feed one reading [dBm] to one robot; return ``(move, new_heading, halted)``.

    ``heading`` is the robot's current heading [rad]; ``new_heading`` is the commanded one;
    ``truth`` is the true distance [m] for scoring, NaN when unknown.
    """
    if not valid:
        halted = state_i[SI_HALTED] == 1
        return not halted, heading, halted
    if params_i[PI_VARIANT] == VARIANT_ALGORITHM1:
        move, new_heading, halted = _algorithm1(
            params_f, params_i, state_f, state_i, window, reading, heading, truth
        )
    else:
        move, new_heading, halted = _reference(
            params_f, params_i, state_f, state_i, window, reading, heading, truth
        )
    state_i[SI_STARTED] = 1
    state_i[SI_HALTED] = 1 if halted else 0
    return move, new_heading, halted
