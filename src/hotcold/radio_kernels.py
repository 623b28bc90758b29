"""Compiled mean RSS and inverse of the built-in radio models that are not log-distance
(``hotcold.radio_models`` registers them by ``"module:attribute"`` and gives the contract:
``mean_rss(params, d) -> dBm`` and ``distance(params, rss) -> m`` over the float64 vector
``params`` that the model's ``pack`` fills; ``d`` is at least ``MIN_DISTANCE_M``)."""

from __future__ import annotations

import math

from numba import njit

__all__ = ["dual_slope_distance", "dual_slope_rss"]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def dual_slope_rss(params, distance_m: float) -> float:
    """``hotcold.radio_models.dual_slope_model``'s mean RSS [dBm]; ``params`` are
    ``(A, s1, d_b, s2)``: RSS at 1 m, the slopes [dB/decade] below and above the
    breakpoint ``d_b`` [m]."""
    a = params[0]
    near = params[1]
    d_b = params[2]
    if distance_m <= d_b:
        return a - near * math.log10(distance_m)
    return a - near * math.log10(d_b) - params[3] * math.log10(distance_m / d_b)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def dual_slope_distance(params, rss_dbm: float) -> float:
    """Inverse of :func:`dual_slope_rss`: the distance [m] where the mean RSS is ``rss_dbm``."""
    a = params[0]
    near = params[1]
    d_b = params[2]
    at_b = a - near * math.log10(d_b)
    if rss_dbm >= at_b:
        return 10.0 ** ((a - rss_dbm) / near)
    return d_b * 10.0 ** ((at_b - rss_dbm) / params[3])
