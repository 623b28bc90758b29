"""What every follower's decision goes through: the signal-loss rule, and the template of
the controller's batch step.

A follower's records and its compiled step are its own (``hotcold.policies.follower``); the
engine's loop (``hotcold.sim.kernel.run_cycles``) and the controller's batch step
(:func:`decide_batch`) call it as ``follower_step``, a name that
``hotcold.policies.codegen`` binds to one follower's step when it generates their entry
points, and apply :func:`signal_loss_rule` on top. A follower sees only its readings and the
robot's own pose, never the truth.

The signal-loss rule: after ``loss_cycles`` consecutive missing readings the signal counts
as lost, and the robot either carries on as the follower says (``continue``), stands until a
reading arrives (``stop``), or turns back by 180° (``reverse``; again after every further
``loss_cycles`` missing readings, so a robot that finds no signal shuttles around the place
where it lost it rather than driving away). The halt state the follower reports is kept,
and the rule never makes a robot move that its follower keeps still (a halted robot, the
static control).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hotcold.registry import SIGNAL_LOSS_RULES

__all__ = ["decide_batch", "signal_loss_rule"]

LOSS_STOP = SIGNAL_LOSS_RULES["stop"]
LOSS_REVERSE = SIGNAL_LOSS_RULES["reverse"]


def follower_step(p, s, buf, reading, valid, x, y, h, aux, turning):  # pragma: no cover
    """Placeholder: ``hotcold.policies.codegen.bind`` replaces it by a follower's step."""
    raise NotImplementedError("decide_batch runs only as bound by hotcold.policies.codegen")


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def signal_loss_rule(p, s, valid: bool, h: float, move, heading, halted, win, ind):
    """The signal-loss rule (module docstring) on top of a policy's decision ``move``,
    ``heading``, ``halted``, ``win``, ``ind`` for a reading that is ``valid`` or missing;
    ``h``: the robot's heading."""
    if valid:
        s.missing = 0
        return move, heading, halted, win, ind
    s.missing += 1
    limit = p.loss_cycles
    if s.missing < limit or halted:
        return move, heading, halted, win, ind
    rule = p.loss_rule
    if rule == LOSS_STOP:
        return False, h, halted, win, ind
    if rule == LOSS_REVERSE and s.missing % limit == 0:
        return move, h + np.pi, halted, win, ind
    return move, heading, halted, win, ind


def decide_batch(
    params: np.ndarray,
    state: np.ndarray,
    buf: np.ndarray,
    readings: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    heading: np.ndarray,
    out_move: np.ndarray,
    out_heading: np.ndarray,
    out_halted: np.ndarray,
    out_indication: np.ndarray,
    aux: np.ndarray,
    turning: np.ndarray,
    out_window: np.ndarray,
) -> None:
    """One decision of every robot of a batch (a template: compiled per follower by
    ``hotcold.policies.codegen.batch_module``). NaN readings are missing readings;
    ``aux[r]``: robot ``r``'s extra antennas, ``turning[r]``: whether it is turning;
    ``out_window[r]``: what its reading did to its window (``WINDOW_*``)."""
    for r in range(readings.shape[0]):
        z = readings[r]
        valid = not np.isnan(z)
        p = params[r]
        s = state[r]
        h = heading[r]
        move, new_heading, halted, win, ind = follower_step(
            p, s, buf[r], z, valid, x[r], y[r], h, aux[r], turning[r]
        )
        move, new_heading, halted, win, ind = signal_loss_rule(
            p, s, valid, h, move, new_heading, halted, win, ind
        )
        out_window[r] = win
        out_move[r] = move
        out_heading[r] = new_heading
        out_halted[r] = halted
        out_indication[r] = ind
