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

from hotcold.layout import (
    ESTIMATOR_KALMAN,
    ESTIMATOR_MEAN,
    ESTIMATOR_MEDIAN,
    PF_KF_Q,
    PF_KF_R,
    SF_KF_P,
    SF_KF_X,
    SI_KF_INIT,
)

__all__ = ["ESTIMATORS", "estimator_add", "estimator_value", "kalman_update"]

#: estimator name -> code used by the compiled core
ESTIMATORS = {"mean": ESTIMATOR_MEAN, "median": ESTIMATOR_MEDIAN, "kalman": ESTIMATOR_KALMAN}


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
def estimator_add(
    code: int,
    params_f: np.ndarray,
    state_f: np.ndarray,
    state_i: np.ndarray,
    window: np.ndarray,
    count: int,
    reading: float,
) -> None:
    """Store ``reading`` as sample ``count`` of the window and update recursive estimators."""
    window[count] = reading
    if code == ESTIMATOR_KALMAN:
        if state_i[SI_KF_INIT] == 0:
            # initialise on the first reading: x0 = z0, P0 = R
            state_f[SF_KF_X] = reading
            state_f[SF_KF_P] = params_f[PF_KF_R]
            state_i[SI_KF_INIT] = 1
        else:
            x, p = kalman_update(
                state_f[SF_KF_X], state_f[SF_KF_P], reading, params_f[PF_KF_Q], params_f[PF_KF_R]
            )
            state_f[SF_KF_X] = x
            state_f[SF_KF_P] = p


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def estimator_value(code: int, state_f: np.ndarray, window: np.ndarray, count: int) -> float:
    """The value of a full window of ``count`` samples."""
    if code == ESTIMATOR_MEDIAN:
        return np.median(window[:count])
    if code == ESTIMATOR_KALMAN:
        return state_f[SF_KF_X]
    if code == ESTIMATOR_MEAN:
        total = 0.0
        for k in range(count):
            total += window[k]
        return total / count
    return np.nan
