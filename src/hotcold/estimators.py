"""RSSI estimators: turn the readings of one samples window into one value.

The paper averages the window (``mean``); ``median`` is robust to outliers; ``kalman`` is
the scalar (extended) Kalman filter of section 5.1: the state is the true RSSI, the
observation model is h(x) = x (so the EKF Jacobian is 1 and the EKF equals the linear KF),
the process noise covariance is Q (1 in the paper) and the observation noise covariance is R.
The Kalman filter runs across windows; its value for a window is its estimate after the
window's last reading.

All functions are compiled with numba and work on one robot's row; a missing reading is
never passed in (policies skip it, so it is a legal step that changes nothing).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hotcold.registry import ESTIMATORS

__all__ = [
    "ESTIMATORS",
    "PARAM_FIELDS",
    "STATE_FIELDS",
    "estimator_add",
    "estimator_value",
    "kalman_update",
]

ESTIMATOR_MEAN = ESTIMATORS["mean"]
ESTIMATOR_MEDIAN = ESTIMATORS["median"]
ESTIMATOR_KALMAN = ESTIMATORS["kalman"]

#: fields of the policy parameter record owned by the estimators
PARAM_FIELDS = [
    ("estimator", np.int64),  # ESTIMATORS code
    ("kalman_q", np.float64),  # process-noise covariance Q [dB²]
    ("kalman_r", np.float64),  # observation-noise covariance R [dB²]
]
#: fields of the policy state record owned by the estimators
STATE_FIELDS = [
    ("kf_x", np.float64),  # Kalman estimate of the true RSSI [dBm]
    ("kf_p", np.float64),  # its variance [dB²]
    ("kf_init", np.int64),  # 1 once the filter has been initialised
]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def kalman_update(x: float, p: float, z: float, q: float, r: float) -> tuple[float, float]:
    """One predict + update step of the scalar Kalman filter with F = H = 1.

    predict:  x⁻ = x,  P⁻ = P + Q
    update:   K = P⁻ / (P⁻ + R),  x = x⁻ + K·(z - x⁻),  P = (1 - K)·P⁻
    """
    p_prior = p + q
    gain = p_prior / (p_prior + r)
    return x + gain * (z - x), (1.0 - gain) * p_prior


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def estimator_add(params, state, window: np.ndarray, count: int, reading: float) -> None:
    """Store ``reading`` as sample ``count`` of the window and update recursive estimators.

    ``params`` and ``state`` are the robot's policy parameter and state records.
    """
    window[count] = reading
    if params.estimator == ESTIMATOR_KALMAN:
        if state.kf_init == 0:
            # initialise on the first reading: x0 = z0, P0 = R
            state.kf_x = reading
            state.kf_p = params.kalman_r
            state.kf_init = 1
        else:
            x, p = kalman_update(state.kf_x, state.kf_p, reading, params.kalman_q, params.kalman_r)
            state.kf_x = x
            state.kf_p = p


@njit(cache=True, nogil=True, error_model="numpy")
def _order_statistic(values: np.ndarray, n: int, k: int) -> float:
    """The ``k``-th smallest (from 0) of ``values[:n]``, read in place: the value with fewer
    than ``k + 1`` values below it and at least ``k + 1`` at or below it."""
    for i in range(n):
        v = values[i]
        below = 0
        equal = 0
        for j in range(n):
            if values[j] < v:
                below += 1
            elif values[j] == v:
                equal += 1
        if below <= k < below + equal:
            return v
    return np.nan  # only when a NaN is among the values (never a reading)


@njit(cache=True, nogil=True, error_model="numpy")
def window_median(values: np.ndarray, n: int) -> float:
    """``np.median(values[:n])`` for finite values, bit for bit: the middle value, or the
    half-sum of the two middle ones (numba's ``np.median`` compiles its quickselect into
    every loop that names it, 1.8 s of Hot-Cold's 12 s cold compile, and makes every cached
    load import its array-math module; a window is short, so counting ranks is as quick)."""
    half = n >> 1
    if n & 1:
        return _order_statistic(values, n, half)
    return (_order_statistic(values, n, half - 1) + _order_statistic(values, n, half)) / 2


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def estimator_value(params, state, window: np.ndarray, count: int) -> float:
    """The value of a full window of ``count`` samples."""
    code = params.estimator
    if code == ESTIMATOR_MEDIAN:
        return window_median(window, count)
    if code == ESTIMATOR_KALMAN:
        return state.kf_x
    if code == ESTIMATOR_MEAN:
        total = 0.0
        for k in range(count):
            total += window[k]
        return total / count
    return np.nan
