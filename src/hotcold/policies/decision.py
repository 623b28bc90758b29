"""What a policy's compiled ``step`` returns besides its command, named.

Every compiled policy step returns ``(move, heading, halted, window, indication)``:

``move``        drive one step this cycle (bool)
``heading``     the commanded heading [rad], in the robot's own frame
``halted``      the robot is too close to the target and stays (bool)
``window``      what the reading did to the samples window (``WINDOW_*``)
``indication``  the Hot/Cold indication of a comparison made this cycle (``HOT``/``COLD``),
                or ``NO_INDICATION``

``window`` and ``indication`` let the metrics score each indication against the true
distance (which a policy never sees): the metrics keep the mean true distance of every
window beside the policy's value of it.
"""

from __future__ import annotations

__all__ = [
    "COLD",
    "HOT",
    "NO_INDICATION",
    "WINDOW_CLEARED",
    "WINDOW_CLOSED_FIRST",
    "WINDOW_CLOSED_SECOND",
    "WINDOW_OPEN",
    "WINDOW_UNUSED",
]

NO_INDICATION = 0
HOT = 1  # the second window value of the pair is not lower: keep the heading
COLD = -1  # the second value is lower: the signal weakens, rotate by φ

WINDOW_UNUSED = -1  # the reading did not enter a window (missing, or a policy without one)
WINDOW_CLEARED = -2  # it emptied the current window (a reading taken while turning)
WINDOW_OPEN = 0  # it entered the current window, which is not full yet
WINDOW_CLOSED_FIRST = 1  # it completed a window whose value is the first of a pair
WINDOW_CLOSED_SECOND = 2  # it completed a window whose value is the second of a pair (or,
#                            with a window memory M > 2, a later one of the M)
