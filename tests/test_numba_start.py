"""Numba's start-up without its BLAS probe (``hotcold._numba_start``): the simulator runs
without importing ``scipy.linalg``, and compiled linear algebra still works afterwards."""

import subprocess
import sys

SCRIPT = """
import sys
import numpy as np
from hotcold.sim.config import SimConfig
from hotcold.sim.engine import simulate

simulate([SimConfig(cycles=20)], [1])
print("after simulate:", "scipy.linalg" in sys.modules)

import numba
import numba.np.arraymath as arraymath

@numba.njit
def products(a, b):
    return np.dot(a, b), np.correlate(a, b)[0]

print("blas flag:", arraymath._HAVE_BLAS)
print("products:", products(np.arange(3.0), np.ones(3)))
print("after dot:", "scipy.linalg" in sys.modules)
"""


def test_simulator_runs_without_scipy_linalg_and_blas_still_works():
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, check=True, timeout=300
    ).stdout
    assert "after simulate: False" in out
    assert "blas flag: True" in out  # numba's own answer, restored
    assert "products: (3.0, 3.0)" in out
    assert "after dot: True" in out  # BLAS loaded when compiled code first needed it
