"""Mechanics that several followers share, written once.

* :func:`next_leg`: the probing zig-zag. A follower that must see the signal from both
  sides of its track drives legs of ``L`` cycles at ``bearing ± ψ``, switching sides after
  every leg (trilateration, the particle filter and the gradient follower do).
* The inverse link budget (the distance at which the mean RSS equals a reading) is
  ``hotcold.radio.rss_distance``; the signal-loss rule is ``hotcold.policies.core``'s,
  applied to every follower's decision.
"""

from __future__ import annotations

from numba import njit

__all__ = ["next_leg"]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def next_leg(count: int, side: int, leg: int) -> tuple[int, int]:
    """One cycle more of the zig-zag: the cycles into the leg and the leg's side (+1/-1)
    after it; a leg of ``leg`` cycles ends by switching sides."""
    count += 1
    if count >= leg:
        return 0, -side
    return count, side
