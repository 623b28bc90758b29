"""One compiled entry point for every policy, the records it works on, and the signal-loss
rule that applies on top of every policy.

Records: a robot's policy parameters and state are one record each (``PARAMS_DTYPE``,
``STATE_DTYPE``), the union of the fields that each part declares (``PARAM_FIELDS`` and
``STATE_FIELDS`` of this module, the estimators and each policy), so every value is named by
field and owned by the module that uses it. A scratch row ``buf`` holds what varies in
length (the samples window of Hot-Cold, the anchors of trilateration, the particles of the
particle filter, the readings of the gradient fit). A policy that draws random numbers
(the particle filter) takes them from the stream whose key is the state's ``rng_key``.

The signal-loss rule: after ``loss_cycles`` consecutive missing readings the signal counts
as lost, and the robot either carries on as the policy says (``continue``), stands until a
reading arrives (``stop``), or turns back by 180° (``reverse``; again after every further
``loss_cycles`` missing readings, so a robot that finds no signal shuttles around the place
where it lost it rather than driving away). The halt state the policy reports is kept, and
the rule never makes a robot move that its policy keeps still (a halted robot, the static
control).

``policy_step`` is the decision of every robot and cycle: the engine's kernel calls it as
``policy_step_as`` with the run's policy code, or, in its loop for Hot-Cold in the open
field, as ``hotcold_policy_step`` (the same code, inlined); ``policy_step_batch`` is the same
call looped over a batch, used by the Python-facing controllers (and so by the robot runtime
with a batch of one). A policy sees only its
readings and the robot's own pose, never the truth.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hotcold import estimators
from hotcold.policies import adaptive as _adaptive
from hotcold.policies import gradient as _gradient
from hotcold.policies import hotcold as _hotcold
from hotcold.policies import particle as _particle
from hotcold.policies import trilateration as _trilateration
from hotcold.policies.adaptive import adaptive_step
from hotcold.policies.decision import NO_INDICATION, WINDOW_UNUSED
from hotcold.policies.gradient import gradient_step
from hotcold.policies.hotcold import hotcold_step
from hotcold.policies.particle import particle_step
from hotcold.policies.static import static_step
from hotcold.policies.trilateration import trilateration_step
from hotcold.registry import POLICIES, SIGNAL_LOSS_RULES

__all__ = [
    "PARAMS_DTYPE",
    "STATE_DTYPE",
    "hotcold_policy_step",
    "policy_step",
    "policy_step_as",
    "policy_step_batch",
    "signal_loss_rule",
]

POLICY_HOTCOLD = POLICIES["hotcold"]
POLICY_TRILATERATION = POLICIES["trilateration"]
POLICY_STATIC = POLICIES["static"]
POLICY_PARTICLE = POLICIES["particle_filter"]
POLICY_GRADIENT = POLICIES["gradient"]
POLICY_ADAPTIVE = POLICIES["adaptive"]
LOSS_STOP = SIGNAL_LOSS_RULES["stop"]
LOSS_REVERSE = SIGNAL_LOSS_RULES["reverse"]

#: fields common to every policy
PARAM_FIELDS = [
    ("policy", np.int64),  # POLICIES code
    ("halt_dbm", np.float64),  # halt threshold [dBm]
    ("loss_rule", np.int64),  # SIGNAL_LOSS_RULES code
    ("loss_cycles", np.int64),  # consecutive missing readings that make a lost signal
]
STATE_FIELDS = [
    ("started", np.int64),  # 1 once a reading has been seen
    ("halted", np.int64),  # halted at the last reading
    ("missing", np.int64),  # consecutive missing readings up to now
    # the policy's own random stream (hotcold.rng.STREAM_POLICY of the run's seed; set by
    # the engine and by Controller.reset) and the draws taken from it so far
    ("rng_key", np.uint64),
    ("rng_counter", np.int64),
]

PARAMS_DTYPE = np.dtype(
    PARAM_FIELDS
    + estimators.PARAM_FIELDS
    + _hotcold.PARAM_FIELDS
    + _trilateration.PARAM_FIELDS
    + _particle.PARAM_FIELDS
    + _gradient.PARAM_FIELDS
    + _adaptive.PARAM_FIELDS
)
STATE_DTYPE = np.dtype(
    STATE_FIELDS
    + estimators.STATE_FIELDS
    + _hotcold.STATE_FIELDS
    + _trilateration.STATE_FIELDS
    + _particle.STATE_FIELDS
    + _gradient.STATE_FIELDS
    + _adaptive.STATE_FIELDS
)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def policy_step(
    p,
    s,
    buf: np.ndarray,
    reading: float,
    valid: bool,
    x: float,
    y: float,
    h: float,
    aux,
    turning: bool,
):
    """One decision of one robot: the tuple of ``hotcold.policies.decision``.

    ``p``/``s``: its ``PARAMS_DTYPE``/``STATE_DTYPE`` records; ``buf``: its scratch row;
    ``reading`` [dBm] and whether it is ``valid`` (not lost); ``x``, ``y`` [m] and ``h``
    [rad]: its pose as it knows it; ``aux``: the extra antennas of a three-antenna robot,
    ``[x1, y1, z1, x2, y2, z2]`` (NaN readings are missing; only trilateration's
    ``three_probe`` design reads it); ``turning``: a rotation or an obstacle-avoidance
    manoeuvre is in progress as the reading arrives (only Hot-Cold's ``prototype`` variant
    reads it: such a reading clears its window).
    """
    return policy_step_as(p.policy, p, s, buf, reading, valid, x, y, h, aux, turning)


@njit(cache=True, nogil=True, error_model="numpy")
def policy_step_as(
    code: int,
    p,
    s,
    buf: np.ndarray,
    reading: float,
    valid: bool,
    x: float,
    y: float,
    h: float,
    aux,
    turning: bool,
):
    """:func:`policy_step` for a robot whose policy is ``code`` (``p.policy``).

    Compiled once, as a call of its own: every policy's code, inlined into each loop that
    calls it, made the engine's first compilation almost twice as long. The engine's loop
    for Hot-Cold in the open field calls :func:`hotcold_policy_step`, the same code as the
    branch below, inlined."""
    if code == POLICY_HOTCOLD:
        return hotcold_policy_step(p, s, buf, reading, valid, h, turning)
    if code == POLICY_TRILATERATION:
        move, heading, halted, win, ind = trilateration_step(
            p, s, buf, reading, valid, x, y, h, aux
        )
    elif code == POLICY_ADAPTIVE:
        move, heading, halted, win, ind = adaptive_step(p, s, buf, reading, valid, x, y, h, turning)
    elif code == POLICY_STATIC:
        move, heading, halted, win, ind = static_step(p, s, reading, valid, h)
    elif code == POLICY_PARTICLE:
        move, heading, halted, win, ind = particle_step(p, s, buf, reading, valid, x, y, h)
    elif code == POLICY_GRADIENT:
        move, heading, halted, win, ind = gradient_step(p, s, buf, reading, valid, x, y, h)
    else:
        move, heading, halted, win, ind = False, h, False, WINDOW_UNUSED, NO_INDICATION
    return signal_loss_rule(p, s, valid, h, move, heading, halted, win, ind)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def hotcold_policy_step(p, s, buf: np.ndarray, reading: float, valid: bool, h: float, turning):
    """:func:`policy_step_as` for a Hot-Cold robot (``POLICY_HOTCOLD``), compiled into the
    caller's loop."""
    move, heading, halted, win, ind = hotcold_step(p, s, buf, reading, valid, h, turning)
    return signal_loss_rule(p, s, valid, h, move, heading, halted, win, ind)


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


@njit(cache=True, nogil=True, error_model="numpy")
def policy_step_batch(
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
    """``policy_step`` for every robot of a batch; NaN readings are missing readings;
    ``aux[r]``: robot ``r``'s extra antennas, ``turning[r]``: whether it is turning (see
    ``policy_step``); ``out_window[r]``: what its reading did to its window (``WINDOW_*``)."""
    for r in range(readings.shape[0]):
        z = readings[r]
        move, new_heading, halted, win, ind = policy_step(
            params[r],
            state[r],
            buf[r],
            z,
            not np.isnan(z),
            x[r],
            y[r],
            heading[r],
            aux[r],
            turning[r],
        )
        out_window[r] = win
        out_move[r] = move
        out_heading[r] = new_heading
        out_halted[r] = halted
        out_indication[r] = ind
