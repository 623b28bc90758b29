"""Radio propagation: a registered model's mean RSS with log-normal shadowing.

The mean RSS is that of the named radio model of ``RadioConfig.model``, a registered entry of
``hotcold.radio_models`` (whose docstring gives the contract). A log-distance model
(``paper``: the paper's eq. 2; ``reference``: the published simulator's link budget) is
``RSS(d) = A - 10·n·log10(d)`` [dBm, d in m], read from the record's intercept ``A`` and
slope ``10·n`` (:func:`mean_rss`, inverted by :func:`rss_distance`); a compiled model
(``dual_slope``, or a user's) has a ``mean_rss(params, d)`` of its own over the record's
``model_params``, which ``hotcold.policies.codegen.radio_sample`` binds into a copy of
:func:`sample` (through :func:`model_mean_rss`) for the blocks that use it. :func:`sample`
itself, the stage of every log-distance block, evaluates :func:`log_distance_rss`.

A reading is ``RSS(d) + σ·N(0, 1)``; readings below the receiver sensitivity are lost
(represented as NaN) when ``drop_below_sensitivity`` is set. With ``interference.enabled``,
Wi-Fi transmitters (``hotcold.interference``, their power from this same propagation model)
may overlap a packet: it is then lost with the packet error rate of its SINR, and, when it
is received, reports the energy in the channel (signal plus interference).

Walls (optional, off by default): in a world with walls, ``wall_loss_db`` > 0 subtracts a
fixed loss per wall that the straight line between robot and target crosses, the wall term
of the COST 231 multi-wall model, ``L = L_free(d) + Σ k_w·L_w`` with one wall type
(``through_walls``, applied in ``sample`` before any interference; COST 231 gives about 3.4 dB for
a light wall and 6.9 dB for a heavy one at 1.8 GHz).

Non-stationary fading (off by default): σ may vary along a run, by time (``sigma_schedule``:
σ per segment of cycles) and by place (``shadow_zones``: rectangles of heavy shadowing with
their own σ, looked up at the receiving robot's position; the first zone that contains it
wins, and a zone overrides the schedule). :func:`sigma_at` is the one place where the σ of a
reading is decided; :func:`sample_at` is :func:`sample` with that σ.

The engine's radio stage is :func:`sample` (compiled), on the per-run record
``RADIO_DTYPE`` that :func:`pack_radio` fills; :func:`rss_distance` is the inverse link
budget that range-based policies (trilateration) use (always the log-distance line: under a
compiled model, its log-distance approximation). The model is evaluated at no less than
``MIN_DISTANCE_M`` so that a robot on top of its target gets a finite reading.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hotcold.interference import INTERFERENCE_DTYPE, interfere, pack_interference
from hotcold.radio_config import (
    MAX_SCHEDULE,
    MAX_ZONES,
    MIN_DISTANCE_M,
    LinkBudget,
    RadioConfig,
    ShadowZone,
    SigmaSegment,
)
from hotcold.radio_models import MAX_MODEL_PARAMS, RADIO_MODELS, SPEED_OF_LIGHT
from hotcold.rng import uniform

__all__ = [
    "MIN_DISTANCE_M",
    "RADIO_DTYPE",
    "RADIO_MODELS",
    "SPEED_OF_LIGHT",
    "LinkBudget",
    "MAX_MODEL_PARAMS",
    "RadioConfig",
    "log_distance_rss",
    "mean_rss",
    "model_mean_rss",
    "pack_radio",
    "MAX_SCHEDULE",
    "MAX_ZONES",
    "ShadowZone",
    "SigmaSegment",
    "rss_distance",
    "sample",
    "through_walls",
    "sigma_at",
]


#: per-run parameters of the radio stage
RADIO_DTYPE = np.dtype(
    [
        ("intercept_dbm", np.float64),  # mean RSS at 1 m
        ("slope_db", np.float64),  # dB per decade of distance (10·n)
        ("sigma_db", np.float64),  # log-normal shadowing
        ("sensitivity_dbm", np.float64),
        ("drop_below_sensitivity", np.int64),  # 1: readings below the sensitivity are lost
        ("wall_loss_db", np.float64),  # loss per wall crossed (multi-wall model; 0: none)
        *INTERFERENCE_DTYPE,  # Wi-Fi interference (hotcold.interference)
        # non-stationary fading (sigma_at): 0 = off, sigma_db everywhere
        ("sigma_varies", np.int64),
        ("schedule_n", np.int64),  # segments of the σ schedule (0: none)
        ("schedule_end", np.int64, (MAX_SCHEDULE,)),  # first cycle after each segment
        ("schedule_sigma", np.float64, (MAX_SCHEDULE,)),  # σ of each segment [dB]
        ("zones_n", np.int64),  # shadowing zones (0: none)
        ("zones", np.float64, (MAX_ZONES, 5)),  # x0, y0, x1, y1 [m], σ [dB] of each zone
        # a compiled radio model's parameters (its pack's values, then zeros; all zero for
        # a log-distance model)
        ("model_params", np.float64, (MAX_MODEL_PARAMS,)),
    ]
)


def pack_radio(cfg: RadioConfig, link: LinkBudget | None = None) -> np.ndarray:
    """The ``RADIO_DTYPE`` record (shape ``()``) of this configuration (``link``: its link
    budget, when the caller has it already)."""
    link = cfg.link_budget() if link is None else link
    rec = np.zeros((), dtype=RADIO_DTYPE)
    rec["intercept_dbm"] = link.intercept_dbm
    rec["slope_db"] = link.slope_db
    rec["sigma_db"] = cfg.sigma_db
    rec["sensitivity_dbm"] = link.sensitivity_dbm
    rec["drop_below_sensitivity"] = int(cfg.drop_below_sensitivity)
    rec["wall_loss_db"] = cfg.wall_loss_db
    icfg = cfg.interference
    budgets = [
        LinkBudget.of_transmitter(cfg, it.tx_power_dbm, it.antenna_gain_dbi, icfg.wifi_center_hz)
        for it in icfg.interferers
    ]
    pack_interference(icfg, cfg.frequency_hz, [(b.intercept_dbm, b.slope_db) for b in budgets], rec)
    rec["sigma_varies"] = int(bool(cfg.sigma_schedule or cfg.shadow_zones))
    rec["schedule_n"] = len(cfg.sigma_schedule)
    end = 0
    for i, seg in enumerate(cfg.sigma_schedule):
        end += seg.cycles
        rec["schedule_end"][i] = end
        rec["schedule_sigma"][i] = seg.sigma_db
    rec["zones_n"] = len(cfg.shadow_zones)
    for i, z in enumerate(cfg.shadow_zones):
        rec["zones"][i] = (z.x0, z.y0, z.x1, z.y1, z.sigma_db)
    rec["model_params"] = link.model_params()
    return rec


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def mean_rss(intercept_dbm: float, slope_db: float, distance_m: float) -> float:
    """``RSS(d) = A - 10·n·log10(d)`` [dBm], with d at least ``MIN_DISTANCE_M``."""
    return intercept_dbm - slope_db * math.log10(max(distance_m, MIN_DISTANCE_M))


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def rss_distance(intercept_dbm: float, slope_db: float, rss_dbm: float) -> float:
    """Inverse of :func:`mean_rss`: ``d = 10^((A - RSS) / (10·n))`` [m]."""
    return 10.0 ** ((intercept_dbm - rss_dbm) / slope_db)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def log_distance_rss(radio, distance_m: float) -> float:
    """The mean RSS [dBm] of a log-distance model's record (:func:`mean_rss`)."""
    return mean_rss(radio.intercept_dbm, radio.slope_db, distance_m)


#: the mean RSS :func:`sample` evaluates (``radio_sample`` binds a compiled model's copy)
radio_mean_rss = log_distance_rss
#: a compiled model's ``mean_rss(params, d)``: bound in :func:`model_mean_rss`'s copies only
model_rss = None


def model_mean_rss(radio, distance_m: float) -> float:
    """A compiled model's mean RSS [dBm] of a record: ``model_rss(model_params, d)`` with d
    at least ``MIN_DISTANCE_M`` (a template: ``hotcold.policies.codegen.radio_sample``
    binds ``model_rss`` to the model's function)."""
    return model_rss(radio.model_params, max(distance_m, MIN_DISTANCE_M))


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def through_walls(radio, reading: float, valid: bool, walls: int) -> tuple[float, bool]:
    """A reading after ``walls`` walls: ``reading - walls·wall_loss_db`` [dBm], lost if that
    falls below the sensitivity (when the record drops such readings)."""
    if walls == 0 or radio.wall_loss_db == 0.0:
        return reading, valid
    reading -= walls * radio.wall_loss_db
    valid = valid and not (radio.drop_below_sensitivity == 1 and reading < radio.sensitivity_dbm)
    return reading, valid


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def sample(
    radio,
    distance_m: float,
    z: float,
    walls: int,
    x: float,
    y: float,
    key: np.uint64,
    counter: int,
) -> tuple[float, bool]:
    """One reading at ``distance_m`` with standard-normal fading draw ``z``, through
    ``walls`` walls, received at ``(x, y)``: ``(dBm, valid)``.

    ``radio`` is a ``RADIO_DTYPE`` record; the mean RSS is ``radio_mean_rss``'s (a
    log-distance model's here; a compiled model's in the copies that
    ``hotcold.policies.codegen.radio_sample`` binds). A reading below the sensitivity is not valid
    (lost) when the record says so. The signal loses ``wall_loss_db`` per wall
    (:func:`through_walls`). With its interference model on, draws ``3·counter``,
    ``3·counter + 1`` and ``3·counter + 2`` of the stream ``key`` (the run's
    ``STREAM_INTERFERENCE``) decide whether a Wi-Fi frame overlaps the packet, whose it is,
    and whether the packet is lost; a packet received under interference reports signal
    plus interference (``hotcold.interference``).
    """
    reading = radio_mean_rss(radio, distance_m)
    reading += sigma_at(radio, counter, x, y) * z
    valid = not (radio.drop_below_sensitivity == 1 and reading < radio.sensitivity_dbm)
    reading, valid = through_walls(radio, reading, valid, walls)
    if radio.interference == 1 and valid:
        c = 3 * counter
        reading, lost, _ = interfere(
            radio, reading, x, y, uniform(key, c), uniform(key, c + 1), uniform(key, c + 2)
        )
        valid = not lost
    return reading, valid


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def sigma_at(radio, k: int, x: float, y: float) -> float:
    """The fading σ [dB] of a reading at cycle ``k`` received at ``(x, y)`` [m]: the first
    shadowing zone containing the point, else the schedule's segment of cycle ``k`` (the
    last segment's after the schedule), else ``sigma_db``."""
    if radio.sigma_varies == 0:
        return radio.sigma_db
    for i in range(radio.zones_n):
        zone = radio.zones[i]
        if zone[0] <= x <= zone[2] and zone[1] <= y <= zone[3]:
            return zone[4]
    n = radio.schedule_n
    if n == 0:
        return radio.sigma_db
    for i in range(n):
        if k < radio.schedule_end[i]:
            return radio.schedule_sigma[i]
    return radio.schedule_sigma[n - 1]
