"""The window median (``hotcold.estimators.window_median``) is numpy's median, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hotcold.estimators import window_median

# readings as a radio reports them: dBm on a coarse grid (so ties are common) or any float
READINGS = st.one_of(
    st.integers(-95, -30).map(float),
    st.floats(-120.0, 0.0, allow_nan=False, allow_subnormal=False),
)


@settings(max_examples=400, deadline=None)
@given(st.lists(READINGS, min_size=1, max_size=40), st.integers(0, 5))
def test_the_median_of_a_window_is_numpys(values: list[float], spare: int) -> None:
    # a window is the first n values of a longer buffer: what lies beyond n is never read
    buf = np.array([*values, *([1e9] * spare)])
    got = window_median(buf, len(values))
    assert got == np.median(np.array(values)), (values, got)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 999, 1000])
def test_long_windows_and_all_equal_values(n: int) -> None:
    rng = np.random.default_rng(n)
    values = np.round(rng.normal(-60.0, 4.0, n), 1)
    assert window_median(values, n) == np.median(values)
    same = np.full(n, -61.5)
    assert window_median(same, n) == -61.5
