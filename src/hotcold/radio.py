"""Radio propagation: log-distance path loss with log-normal shadowing.

Two named link budgets, both of the form ``RSS(d) = A - 10·n·log10(d)`` [dBm, d in m]:

``paper``
    The paper's equation (eq. 2, Friis reference at 1 m)::

        PL(d) = 10·n·log10(d) + 20·log10(f) + 20·log10(4π/c)          [dB]
        RSS(d) = P_tx + G_tx + G_rx - PL(d)                           [dBm]

``reference``
    The link budget of the authors' published simulator (``REFERENCE-SIM.md``), where the
    frequency term is weighted by n/2 as well::

        RSS(d) = P_tx - (n/2)·20·log10(d) - (n/2)·20·log10(f) + (n/2)·147.55 + G_tx + G_rx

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
budget that range-based policies (trilateration) use. The model is evaluated at no less than
``MIN_DISTANCE_M`` so that a robot on top of its target gets a finite reading.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field, model_validator

from hotcold.interference import (
    INTERFERENCE_DTYPE,
    InterferenceConfig,
    interfere,
    pack_interference,
)
from hotcold.registry import RADIO_MODELS
from hotcold.rng import uniform

RadioModelName = Literal[RADIO_MODELS]  # type: ignore[valid-type]

__all__ = [
    "MIN_DISTANCE_M",
    "RADIO_DTYPE",
    "RADIO_MODELS",
    "SPEED_OF_LIGHT",
    "LinkBudget",
    "RadioConfig",
    "mean_rss",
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

SPEED_OF_LIGHT = 299_792_458.0  # [m/s]
MIN_DISTANCE_M = 1e-3  # below this the log-distance model is evaluated at 1 mm

#: most segments of a σ schedule and most shadowing zones
MAX_SCHEDULE = 32
MAX_ZONES = 16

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
    ]
)


class SigmaSegment(BaseModel):
    """A segment of the σ schedule: ``sigma_db`` for the next ``cycles`` cycles."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    cycles: int = Field(ge=1, le=100_000_000)
    sigma_db: float = Field(ge=0, le=50, allow_inf_nan=False)


class ShadowZone(BaseModel):
    """A rectangle ``[x0, x1] × [y0, y1]`` [m] of heavy shadowing with its own σ."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    x0: float = Field(allow_inf_nan=False)
    y0: float = Field(allow_inf_nan=False)
    x1: float = Field(allow_inf_nan=False)
    y1: float = Field(allow_inf_nan=False)
    sigma_db: float = Field(ge=0, le=50, allow_inf_nan=False)

    @model_validator(mode="after")
    def _ordered(self) -> ShadowZone:
        if not (self.x0 < self.x1 and self.y0 < self.y1):
            raise ValueError(
                f"a zone needs x0 < x1 and y0 < y1, got x {self.x0}..{self.x1}, "
                f"y {self.y0}..{self.y1}"
            )
        return self


class RadioConfig(BaseModel):
    """Parameters of the radio link (the paper's simulation-parameter table as defaults)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    model: RadioModelName = "paper"
    tx_power_dbm: float = Field(0.0, ge=-60, le=40, allow_inf_nan=False)
    tx_gain_dbi: float = Field(0.0, ge=-20, le=30, allow_inf_nan=False)
    rx_gain_dbi: float = Field(2.0, ge=-20, le=30, allow_inf_nan=False)
    frequency_hz: float = Field(2.4e9, gt=0, le=1e12, allow_inf_nan=False)
    path_loss_exponent: float = Field(2.8, gt=0, le=10, allow_inf_nan=False)
    sensitivity_dbm: float = Field(-94.0, ge=-200, le=0, allow_inf_nan=False)
    sigma_db: float = Field(0.0, ge=0, le=50, allow_inf_nan=False)
    drop_below_sensitivity: bool = True
    wall_loss_db: float = Field(
        0.0,
        ge=0,
        le=100,
        allow_inf_nan=False,
        description="loss per wall between robot and target in a world (COST 231 multi-wall)",
    )
    interference: InterferenceConfig = InterferenceConfig()
    sigma_schedule: tuple[SigmaSegment, ...] = Field(
        (),
        max_length=MAX_SCHEDULE,
        description="non-stationary fading: sigma per segment of cycles, in order; after "
        "the last segment its sigma holds; empty = sigma_db throughout",
    )
    shadow_zones: tuple[ShadowZone, ...] = Field(
        (),
        max_length=MAX_ZONES,
        description="non-stationary fading: rectangles with their own sigma, looked up at "
        "the robot's position (the first containing zone wins; overrides the schedule)",
    )

    def link_budget(self) -> LinkBudget:
        """The noise-free link budget of this configuration."""
        return LinkBudget.from_config(self)


class LinkBudget:
    """Noise-free ``RSS(d) = intercept - slope·log10(d)`` with helpers for range and inverse."""

    __slots__ = ("intercept_dbm", "slope_db", "sensitivity_dbm")

    def __init__(self, intercept_dbm: float, slope_db: float, sensitivity_dbm: float) -> None:
        self.intercept_dbm = float(intercept_dbm)  # RSS at 1 m [dBm]
        self.slope_db = float(slope_db)  # dB per decade of distance (10·n)
        self.sensitivity_dbm = float(sensitivity_dbm)

    @classmethod
    def from_config(cls, cfg: RadioConfig) -> LinkBudget:
        return cls.of_transmitter(cfg, cfg.tx_power_dbm, cfg.tx_gain_dbi, cfg.frequency_hz)

    @classmethod
    def of_transmitter(
        cls, cfg: RadioConfig, tx_power_dbm: float, tx_gain_dbi: float, frequency_hz: float
    ) -> LinkBudget:
        """The link budget of ``cfg``'s propagation model and receiver for a transmitter of
        this power, antenna gain and frequency (the link's own, or an interferer's)."""
        n = cfg.path_loss_exponent
        gains = tx_power_dbm + tx_gain_dbi + cfg.rx_gain_dbi
        log_f = math.log10(frequency_hz)
        if cfg.model == "paper":
            # eq. 2 at d = 1 m: PL(1) = 20·log10(f) + 20·log10(4π/c)
            pl_1m = 20.0 * log_f + 20.0 * math.log10(4.0 * math.pi / SPEED_OF_LIGHT)
            intercept = gains - pl_1m
        else:
            intercept = gains - (n / 2.0) * 20.0 * log_f + (n / 2.0) * 147.55
        return cls(intercept, 10.0 * n, cfg.sensitivity_dbm)

    def rss_dbm(self, distance_m: float | np.ndarray) -> float | np.ndarray:
        """Mean received power at ``distance_m`` [dBm] (no fading)."""
        return self.intercept_dbm - self.slope_db * np.log10(distance_m)

    def distance_m(self, rss_dbm: float | np.ndarray) -> float | np.ndarray:
        """Inverse of :meth:`rss_dbm`: the distance at which the mean RSS equals ``rss_dbm``."""
        return 10.0 ** ((self.intercept_dbm - np.asarray(rss_dbm, dtype=float)) / self.slope_db)

    @property
    def range_m(self) -> float:
        """Communication range: the distance where the mean RSS equals the sensitivity."""
        return float(self.distance_m(self.sensitivity_dbm))

    def halt_threshold_dbm(self, halt_distance_m: float) -> float:
        """RSS at the halt distance: readings at or above it mean "too close"."""
        return float(self.rss_dbm(halt_distance_m))

    def __repr__(self) -> str:
        return (
            f"LinkBudget(intercept_dbm={self.intercept_dbm:.3f}, slope_db={self.slope_db:.3f}, "
            f"range_m={self.range_m:.2f})"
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

    ``radio`` is a ``RADIO_DTYPE`` record; a reading below the sensitivity is not valid
    (lost) when the record says so. The signal loses ``wall_loss_db`` per wall
    (:func:`through_walls`). With its interference model on, draws ``3·counter``,
    ``3·counter + 1`` and ``3·counter + 2`` of the stream ``key`` (the run's
    ``STREAM_INTERFERENCE``) decide whether a Wi-Fi frame overlaps the packet, whose it is,
    and whether the packet is lost; a packet received under interference reports signal
    plus interference (``hotcold.interference``).
    """
    reading = mean_rss(radio.intercept_dbm, radio.slope_db, distance_m)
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
