"""The metrics stage: the KPIs of a run and the scoring of its Hot/Cold indications.

Only this stage sees the truth (the true robot–target distance). Per cycle ``k``:

``book_cycle``   from the distance at the start of the cycle, before anything moves:
                 its sum (for the average distance) and whether the robot is in range.
``after_step``   from the distance at which the reading was taken and the policy's
                 decision: cycles in halt, and the scoring of indications. The true
                 distances of each window's readings are averaged beside the policy's
                 window value; a comparison is *correct* when its indication (cold: the
                 second value is lower) agrees with the sign of the change of the mean true
                 distance over the same pair (cold: it grew).

Two bookkeeping options copy the published simulator (``REFERENCE-SIM.md``):
``skip_first_distance`` leaves cycle 0's distance out of the sum (the average still divides
by all cycles), and ``in_range_lag`` tests "in range" on the distance at which the reading
of cycle ``k - lag`` was taken instead of the start-of-cycle distance (for the first ``lag``
cycles, where there is no such reading, the robot counts as in range: the published
simulator's stored distance starts inside the range).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from hotcold.policies.decision import (
    COLD,
    NO_INDICATION,
    WINDOW_CLEARED,
    WINDOW_CLOSED_FIRST,
    WINDOW_CLOSED_SECOND,
    WINDOW_UNUSED,
)

__all__ = [
    "METRICS_DTYPE",
    "METRICS_PARAMS_DTYPE",
    "after_step",
    "book_cycle",
    "pack_metrics",
]

METRICS_PARAMS_DTYPE = np.dtype(
    [
        ("range_m", np.float64),  # communication range R
        ("skip_first_distance", np.int64),
        ("in_range_lag", np.int64),  # 0, 1 or 2
    ]
)


def pack_metrics(metrics: Any, range_m: float) -> np.ndarray:
    """The ``METRICS_PARAMS_DTYPE`` record of a configuration's bookkeeping
    (``SimConfig.metrics``) at a communication range of ``range_m``."""
    rec = np.zeros((), dtype=METRICS_PARAMS_DTYPE)
    rec["range_m"] = range_m
    rec["skip_first_distance"] = int(metrics.skip_first_distance)
    rec["in_range_lag"] = metrics.in_range_lag
    return rec


METRICS_DTYPE = np.dtype(
    [
        ("sum_distance_m", np.float64),
        ("cycles_in_range", np.int64),
        ("cycles_in_halt", np.int64),
        ("decisions", np.int64),  # comparisons scored
        ("correct_decisions", np.int64),  # of those, indications that matched the truth
        ("window_true_sum", np.float64),  # true distances of the current window's readings
        ("window_true_n", np.int64),
        ("true_first", np.float64),  # mean true distance of the pair's first window
        ("true_second", np.float64),  # and of its second window
        ("read_lag1", np.float64),  # distance of the previous cycle's reading
        ("read_lag2", np.float64),  # and of the one before
    ]
)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def book_cycle(m, p, k: int, distance_m: float) -> None:
    """KPIs of cycle ``k`` from the start-of-cycle distance."""
    if not (k == 0 and p.skip_first_distance == 1):
        m.sum_distance_m += distance_m
    lag = p.in_range_lag
    if lag == 0:
        tested = distance_m
    elif k < lag:
        tested = 0.0
    elif lag == 1:
        tested = m.read_lag1
    else:
        tested = m.read_lag2
    if tested < p.range_m:
        m.cycles_in_range += 1


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def after_step(m, read_distance_m: float, halted: bool, window: int, indication: int) -> None:
    """Book the decision of a cycle whose reading was taken at ``read_distance_m``."""
    m.read_lag2 = m.read_lag1
    m.read_lag1 = read_distance_m
    if halted:
        m.cycles_in_halt += 1
    if window == WINDOW_UNUSED:
        return
    if window == WINDOW_CLEARED:  # the policy emptied its window: so does the scoring
        m.window_true_sum = 0.0
        m.window_true_n = 0
        return
    m.window_true_sum += read_distance_m
    m.window_true_n += 1
    if window >= WINDOW_CLOSED_FIRST:
        mean = m.window_true_sum / m.window_true_n
        m.window_true_sum = 0.0
        m.window_true_n = 0
        if window == WINDOW_CLOSED_SECOND:
            m.true_second = mean
        else:
            m.true_first = mean
    if indication != NO_INDICATION:
        m.decisions += 1
        if (indication == COLD) == (m.true_second > m.true_first):
            m.correct_decisions += 1
