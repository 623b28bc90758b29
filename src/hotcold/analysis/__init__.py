"""The rotation-angle analyses and the convergence proof of section 4 of the paper.

* :mod:`hotcold.analysis.geometric` - section 4.1, the three-step construction;
* :mod:`hotcold.analysis.numerical` - section 4.2, rotations required (eq. 2-9);
* :mod:`hotcold.analysis.exhaustive` - section 4.3, exhaustive fading-free walks;
* :mod:`hotcold.analysis.convergence` - section 4.4, Lemmas 1 and 2 (eq. 10-15).

Submodules are imported on demand (numba and sympy load only when used).
"""

from __future__ import annotations

__all__ = ["convergence", "exhaustive", "geometric", "numerical"]
