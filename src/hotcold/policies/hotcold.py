"""The Hot-Cold decision core (Algorithm 1 of the paper), one robot per call.

Readings are grouped into windows of SWS samples; each window is reduced to one value by
the estimator (the window mean in the paper); the values are compared in non-overlapping
pairs. If the second value of a pair is lower than the first ("cold"), the robot turns by
φ; otherwise ("hot") it keeps its heading. A reading at (reference) or above (Algorithm 1)
the halt threshold halts the robot. Two cycle-level variants exist:

``algorithm1``
    A literal transcription of Algorithm 1: the robot moves after every sample of a window
    except the last; after the pair's last sample it turns if cold and moves, unless that
    last sample was a halt (``IsHalt``). A sample halts when RSSI > threshold.

``reference``
    The published simulator (``REFERENCE-SIM.md``): the robot moves on every non-halted
    cycle; a sample halts when RSSI ≥ threshold; while halted the window bookkeeping goes on
    (a full window fills the current slot and the slot advances) but no comparison is made;
    a robot that was halted on the previous cycle does not turn; on the first reading of a
    run only the window is filled (a window filled then lands in slot 0 without advancing).

``prototype``
    The authors' published robot program (``PROTOTYPE.md``): each full window of SWS
    readings becomes one value (the preset uses the window median); the window is then
    emptied, or with ``sliding`` only its oldest reading is dropped. The last M window values
    (``memory``) are kept; once there are M, the consecutive increases ("hot") and decreases
    ("cold") among them are counted, the direction is OK when hot >= cold, otherwise a
    rotation by φ is asked for, and the M values are forgotten. The robot stands while the
    newest window value is above the stopping threshold (``halt_dbm``), and a rotation asked
    for meanwhile is made once it is released. A reading that arrives while the robot turns
    (a rotation or an obstacle-avoidance manoeuvre in progress: the ``turning`` flag) clears
    the window instead of entering it: readings taken while turning describe no direction.

The step reports what each reading did to the window and the Hot/Cold indication of each
comparison (``hotcold.policies.decision``), so that the simulator's metrics can score the
indications against the true distance, which the policy never sees.

Missing reading (``valid`` false): the window, slots and filter are untouched and no
comparison is made; the robot keeps its last halt state (a halted robot stays halted, a
moving robot moves one step on its current heading).

The function does no I/O and keeps all state in the caller's arrays, so the simulator
(batches of thousands of robots) and the robot runtime (a batch of one) share it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hotcold import estimators
from hotcold.estimators import ESTIMATORS, estimator_add, estimator_value
from hotcold.policies.decision import (
    COLD,
    HOT,
    NO_INDICATION,
    WINDOW_CLEARED,
    WINDOW_CLOSED_FIRST,
    WINDOW_CLOSED_SECOND,
    WINDOW_OPEN,
    WINDOW_UNUSED,
)
from hotcold.policies.follower import Follower, register_follower
from hotcold.policies.hotcold_options import HotColdConfig
from hotcold.registry import HOTCOLD_VARIANTS

__all__ = [
    "FOLLOWER",
    "HotColdConfig",
    "PARAM_FIELDS",
    "STATE_FIELDS",
    "hotcold_step",
    "hotcold_window_step",
    "step",
]

#: a follower's module: compiled into the entry points generated for it
__hotcold_plugin__ = True

VARIANT_ALGORITHM1 = HOTCOLD_VARIANTS["algorithm1"]
VARIANT_REFERENCE = HOTCOLD_VARIANTS["reference"]

#: fields of the policy parameter record owned by Hot-Cold
PARAM_FIELDS = [
    ("variant", np.int64),  # HOTCOLD_VARIANTS code
    ("sws", np.int64),  # samples window size
    ("phi", np.float64),  # rotation angle φ [rad], signed: + is counter-clockwise
    ("memory", np.int64),  # prototype: window values M analysed together
    ("sliding", np.int64),  # prototype: 1 = a full window drops only its oldest reading
]
#: fields of the policy state record owned by Hot-Cold
STATE_FIELDS = [
    ("count", np.int64),  # samples in the current window
    ("slot", np.int64),  # reference variant: slot the next window value goes to (0/1)
    ("pair", np.int64),  # Algorithm 1: index j of the window in the pair (0/1)
    ("slot0", np.float64),  # first window value of the pair
    ("slot1", np.float64),  # second window value of the pair
    ("stored", np.int64),  # prototype: window values held (of M), in window[sws:sws+M]
    ("pending", np.int64),  # prototype: a rotation asked for while halted, not yet made
]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _algorithm1(p, s, window, reading, heading, sws, phi):
    count = s.count
    estimator_add(p, s, window, count, reading)
    count += 1  # i: index of this sample in the window, 1-based
    is_halt = reading > p.halt_dbm
    move = (not is_halt) and count < sws
    new_heading = heading
    win = WINDOW_OPEN
    indication = NO_INDICATION
    if count == sws:
        value = estimator_value(p, s, window, count)
        count = 0
        win = WINDOW_CLOSED_FIRST + s.pair
        if s.pair == 0:
            s.slot0 = value
            s.pair = 1
        else:
            s.slot1 = value
            s.pair = 0
            if not is_halt:
                cold = s.slot0 > s.slot1
                indication = COLD if cold else HOT
                if cold:
                    new_heading = heading + phi
                move = True
    s.count = count
    return move, new_heading, is_halt, win, indication


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _reference(p, s, window, reading, heading, sws, phi):
    count = s.count
    new_heading = heading
    win = WINDOW_OPEN
    indication = NO_INDICATION
    if s.started == 0:
        # first reading of the run: only fill the window
        estimator_add(p, s, window, count, reading)
        count += 1
        if count == sws:
            s.slot0 = estimator_value(p, s, window, count)
            win = WINDOW_CLOSED_FIRST
            count = 0
        s.count = count
        return True, new_heading, False, win, indication
    halted = reading >= p.halt_dbm
    estimator_add(p, s, window, count, reading)
    count += 1
    if count == sws:
        value = estimator_value(p, s, window, count)
        slot = s.slot
        win = WINDOW_CLOSED_FIRST + slot
        count = 0
        if slot == 0:
            s.slot0 = value
        else:
            s.slot1 = value
        if halted:
            s.slot = 1 - slot
        elif slot == 1:
            cold = s.slot1 < s.slot0
            indication = COLD if cold else HOT
            if cold and s.halted == 0:
                new_heading = heading + phi
            s.slot = 0
        else:
            s.slot = 1
    s.count = count
    return not halted, new_heading, halted, win, indication


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _prototype(p, s, window, reading, heading, turning, sws, phi):
    if turning:  # a reading taken while turning describes no direction: clear the window
        s.count = 0
        halted = s.halted == 1
        return not halted, heading, halted, WINDOW_CLEARED, NO_INDICATION
    count = s.count
    estimator_add(p, s, window, count, reading)
    count += 1
    halted = s.halted == 1  # the stop holds until the next window value
    new_heading = heading
    win = WINDOW_OPEN
    indication = NO_INDICATION
    if count == sws:
        value = estimator_value(p, s, window, count)
        if p.sliding == 1:  # drop the oldest reading only
            for k in range(1, sws):
                window[k - 1] = window[k]
            count = sws - 1
        else:
            count = 0
        m = p.memory
        window[sws + s.stored] = value
        s.stored += 1
        win = WINDOW_CLOSED_FIRST if s.stored == 1 else WINDOW_CLOSED_SECOND
        halted = value > p.halt_dbm
        if s.stored == m:
            hot = 0
            cold = 0
            for k in range(1, m):
                if window[sws + k] > window[sws + k - 1]:
                    hot += 1
                elif window[sws + k] < window[sws + k - 1]:
                    cold += 1
            indication = HOT if hot >= cold else COLD
            if hot < cold:
                s.pending = 1
            s.stored = 0
    if s.pending == 1 and not halted:
        new_heading = heading + phi
        s.pending = 0
    s.count = count
    return not halted, new_heading, halted, win, indication


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def hotcold_step(
    p, s, window: np.ndarray, reading: float, valid: bool, heading: float, turning: bool
):
    """Feed one reading [dBm] to one robot; return the decision tuple of
    ``hotcold.policies.decision``: ``(move, heading, halted, window, indication)``.

    ``p``/``s`` are the robot's policy parameter/state records; ``heading`` is its current
    heading [rad] and the returned heading is the commanded one; ``turning``: the robot is
    turning as the reading arrives (only the ``prototype`` variant reads it).
    """
    return hotcold_window_step(p, s, window, reading, valid, heading, turning, p.sws, p.phi)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def hotcold_window_step(
    p,
    s,
    window: np.ndarray,
    reading: float,
    valid: bool,
    heading: float,
    turning: bool,
    sws: int,
    phi: float,
):
    """:func:`hotcold_step` with the window size ``sws`` and rotation ``phi`` [rad] given by
    the caller instead of the parameter record (adaptive Hot-Cold chooses them as it runs;
    a change is safe only between window pairs: ``s.count == 0`` and no half-filled pair)."""
    if not valid:
        halted = s.halted == 1
        return not halted, heading, halted, WINDOW_UNUSED, NO_INDICATION
    if p.variant == VARIANT_ALGORITHM1:
        move, new_heading, halted, win, indication = _algorithm1(
            p, s, window, reading, heading, sws, phi
        )
    elif p.variant == VARIANT_REFERENCE:
        move, new_heading, halted, win, indication = _reference(
            p, s, window, reading, heading, sws, phi
        )
    else:
        move, new_heading, halted, win, indication = _prototype(
            p, s, window, reading, heading, turning, sws, phi
        )
    s.started = 1
    s.halted = 1 if halted else 0
    return move, new_heading, halted, win, indication


# --- the follower: its options, its step, its declaration -----------------------------------


def pack_hotcold(cfg: HotColdConfig, link, p: np.ndarray) -> None:
    """Fill Hot-Cold's fields (and the estimators') of a parameter record."""
    sign = 1.0 if cfg.rotation == "ccw" else -1.0
    p["estimator"] = ESTIMATORS[cfg.estimator]
    p["kalman_q"] = cfg.kalman_q
    p["kalman_r"] = cfg.kalman_r
    p["variant"] = HOTCOLD_VARIANTS[cfg.variant]
    p["sws"] = cfg.sws
    p["phi"] = sign * math.radians(cfg.phi_deg)
    p["memory"] = cfg.memory
    p["sliding"] = 1 if cfg.sliding else 0


def window_memory(cfg: HotColdConfig) -> int:
    """Buffer floats the prototype variant keeps after the samples (its M window values)."""
    return cfg.memory if cfg.variant == "prototype" else 0


def window_value(cfg: HotColdConfig, s, buf: np.ndarray, window: int) -> float:
    """The value of the window a reading completed (``window`` is ``WINDOW_CLOSED_*``)."""
    if cfg.variant == "prototype":  # the M window values are kept after the samples
        k = int(s["stored"]) - 1 if s["stored"] > 0 else cfg.memory - 1
        return float(buf[cfg.sws + k])
    if cfg.variant == "algorithm1":  # the pair index has already moved on
        return float(s["slot0"] if s["pair"] == 1 else s["slot1"])
    return float(s["slot0"] if window == WINDOW_CLOSED_FIRST else s["slot1"])


@njit(nogil=True, error_model="numpy", inline="always")
def step(p, s, buf, reading, valid, x, y, h, aux, turning):
    """The follower's step (``hotcold.policies.follower``): :func:`hotcold_step`."""
    return hotcold_step(p, s, buf, reading, valid, h, turning)


FOLLOWER = register_follower(
    Follower(
        name="hotcold",
        options=HotColdConfig,
        step=step,
        param_fields=estimators.PARAM_FIELDS + PARAM_FIELDS,
        state_fields=estimators.STATE_FIELDS + STATE_FIELDS,
        pack=pack_hotcold,
        buffer_size=lambda cfg: cfg.sws + window_memory(cfg),
        cost=lambda cfg: 1,
        needs_pose=False,
        window_value=window_value,
        summary="Hot-Cold (Algorithm 1 of the paper): compare window means, rotate by φ on cold",
    )
)
