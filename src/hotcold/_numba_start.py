"""Numba's start-up without its BLAS probe.

When numba loads its first compiled function it imports its array-math registry, which probes
for BLAS by importing ``scipy.linalg`` (0.1-0.25 s here, a tenth to a quarter of a short
``hotcold simulate``), only to decide how ``np.correlate`` and ``np.convolve`` compile. No
compiled code of the package uses BLAS or LAPACK. So the registry is imported once with the
probe answered "not yet", and numba's answer is then restored: the flag is set to whether
SciPy is installed, exactly what the probe would have found, and the linear-algebra functions
load SciPy's BLAS themselves when compiled code first needs them.
"""

from __future__ import annotations

import importlib.util
import sys

__all__ = ["defer_blas_probe"]

_PROBED = ("scipy.linalg", "scipy.linalg.cython_blas")


def defer_blas_probe() -> None:
    """Import numba's array-math registry without importing ``scipy.linalg``."""
    if "numba.np.arraymath" in sys.modules or any(m in sys.modules for m in _PROBED):
        return  # already loaded, or SciPy's BLAS is loaded anyway: nothing to save
    for name in _PROBED:
        sys.modules[name] = None  # type: ignore[assignment]  # import raises ImportError
    try:
        import numba.np.arraymath as arraymath
    finally:
        for name in _PROBED:
            del sys.modules[name]
    arraymath._HAVE_BLAS = importlib.util.find_spec("scipy") is not None
