"""Typed, validated policy parameters and their packing into the compiled core's rows."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from hotcold.policies.adaptive_table import AdaptiveEntry, check_table, default_table, pack_table
from hotcold.radio import LinkBudget
from hotcold.registry import (
    ESTIMATORS,
    HOTCOLD_VARIANTS,
    POLICIES,
    SIGNAL_LOSS_RULES,
    TRILATERATION_DESIGNS,
)

__all__ = ["POLICIES_NEEDING_POSE", "PolicyConfig", "pack_policy"]

#: policies whose decision uses the robot's own position (odometry)
POLICIES_NEEDING_POSE = frozenset({"trilateration", "adaptive", "particle_filter", "gradient"})

PolicyName = Literal[tuple(POLICIES)]  # type: ignore[valid-type]
VariantName = Literal[tuple(HOTCOLD_VARIANTS)]  # type: ignore[valid-type]
EstimatorName = Literal[tuple(ESTIMATORS)]  # type: ignore[valid-type]
SignalLossName = Literal[tuple(SIGNAL_LOSS_RULES)]  # type: ignore[valid-type]
TrilaterationName = Literal[tuple(TRILATERATION_DESIGNS)]  # type: ignore[valid-type]


class PolicyConfig(BaseModel):
    """Parameters of a tracker policy (Hot-Cold values from the paper as defaults)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: PolicyName = "hotcold"
    sws: int = Field(4, ge=1, le=1000, description="samples window size")
    phi_deg: float = Field(137.0, gt=0, lt=360, allow_inf_nan=False, description="rotation φ")
    rotation: Literal["ccw", "cw"] = "ccw"
    variant: VariantName = "algorithm1"
    estimator: EstimatorName = "mean"
    memory: int = Field(
        2,
        ge=2,
        le=100,
        description="prototype variant: window values M analysed together (hot >= cold)",
    )
    sliding: bool = Field(
        False,
        description="prototype variant: a full window drops only its oldest reading "
        "(sliding) instead of all of them",
    )
    kalman_q: float = Field(1.0, gt=0, le=1e6, allow_inf_nan=False)
    kalman_r: float = Field(1.0, gt=0, le=1e6, allow_inf_nan=False)
    halt_distance_m: float = Field(3.0, gt=0, le=1e4, allow_inf_nan=False)
    halt_dbm: float | None = Field(
        None,
        ge=-200,
        le=50,
        allow_inf_nan=False,
        description="halt threshold given directly; overrides halt_distance_m",
    )
    trilateration: TrilaterationName = Field(
        "moving_lsq",
        description="trilateration design: one antenna fitting the target's position and "
        "velocity (moving_lsq), one antenna with eq. 1 over the last anchors (static_lls), "
        "or three antennas, three readings per broadcast (three_probe)",
    )
    anchors: int = Field(3, ge=3, le=256, description="static_lls: anchors per fix")
    window: int = Field(24, ge=3, le=256, description="moving_lsq: readings per fit")
    fit_sigma_db: float = Field(
        2.0, gt=0, le=50, allow_inf_nan=False, description="moving_lsq: fading σ assumed [dB]"
    )
    prior_m: float = Field(
        100.0,
        gt=0,
        le=1e4,
        allow_inf_nan=False,
        description="moving_lsq: predicted position std [m]",
    )
    prior_v: float = Field(
        10.0,
        gt=0,
        le=100,
        allow_inf_nan=False,
        description="moving_lsq: predicted velocity std [m/cycle]",
    )
    gate_db: float = Field(
        0.0,
        ge=0,
        le=100,
        allow_inf_nan=False,
        description="moving_lsq: reject readings this far from the prediction [dB]; 0 = off",
    )
    probe_std_m: float = Field(
        1.0,
        ge=0,
        le=1e4,
        allow_inf_nan=False,
        description="moving_lsq: zig-zag while the lateral position std exceeds this [m]",
    )
    max_speed: float = Field(
        0.75,
        gt=0,
        le=1000,
        allow_inf_nan=False,
        description="moving_lsq: largest target speed the fit accepts [m/cycle]",
    )
    lead_cycles: float = Field(
        1.0, ge=0, le=1000, allow_inf_nan=False, description="moving_lsq: aim this far ahead"
    )
    antenna_spacing_m: float = Field(
        1.0,
        gt=0,
        le=100,
        allow_inf_nan=False,
        description="three_probe: distance between the three antennas [m]",
    )
    probe_leg: int | None = Field(
        None,
        ge=1,
        le=1000,
        description="trilateration and particle_filter: cycles per zig-zag leg; None = the "
        "design's own (moving_lsq and particle_filter 6, static_lls 2)",
    )
    probe_deg: float | None = Field(
        None,
        ge=0,
        le=45,
        allow_inf_nan=False,
        description="trilateration and particle_filter: zig-zag offset ψ from the "
        "estimate's bearing [°]; the flip (2ψ) stays within the 90° the default robot steers "
        "while driving; None = the design's own (moving_lsq and particle_filter 30°, "
        "static_lls 40°)",
    )
    on_signal_loss: SignalLossName = Field(
        "stop",
        description="after signal_loss_cycles missing readings in a row: carry on, stand "
        "until a reading arrives, or turn back 180° (again after every further run)",
    )
    signal_loss_cycles: int = Field(
        1, ge=1, le=100_000, description="consecutive missing readings that make a lost signal"
    )
    range_constrained: bool = Field(
        True,
        description="static_lls and three_probe: place the fix on the newest measured "
        "range, along the least-squares bearing",
    )
    # the particle filter (hotcold.policies.particle)
    pf_particles: int = Field(1000, ge=10, le=100_000, description="particle_filter: N")
    pf_accel: float = Field(
        0.1,
        ge=0,
        le=100,
        allow_inf_nan=False,
        description="particle_filter: velocity noise per cycle q_v [m/cycle²]",
    )
    pf_jitter: float = Field(
        0.05,
        ge=0,
        le=100,
        allow_inf_nan=False,
        description="particle_filter: position noise per cycle q_p [m]",
    )
    pf_sigma_db: float = Field(
        4.0,
        gt=0,
        le=50,
        allow_inf_nan=False,
        description="particle_filter: shadowing σ the likelihood assumes [dB]",
    )
    pf_max_speed: float = Field(
        0.75,
        gt=0,
        le=1000,
        allow_inf_nan=False,
        description="particle_filter: largest target speed [m/cycle]",
    )
    pf_resample: float = Field(
        0.5,
        gt=0,
        le=1,
        allow_inf_nan=False,
        description="particle_filter: resample when N_eff < this fraction of N",
    )
    pf_roughen: float = Field(
        0.2,
        ge=0,
        le=10,
        allow_inf_nan=False,
        description="particle_filter: roughening constant K (0: none)",
    )
    pf_collapse: float = Field(
        4.0,
        gt=0,
        le=100,
        allow_inf_nan=False,
        description="particle_filter: a reading further than this many σ from every "
        "particle is a collapse (two in a row re-initialise)",
    )
    pf_probe_std_m: float = Field(
        2.0,
        ge=0,
        le=1e4,
        allow_inf_nan=False,
        description="particle_filter: zig-zag while the posterior's std across the bearing "
        "exceeds this [m]",
    )
    # the RSS-gradient follower (hotcold.policies.gradient)
    gr_window: int = Field(16, ge=3, le=4096, description="gradient: readings per plane fit")
    gr_probe_deg: float = Field(
        30.0,
        gt=0,
        le=90,
        allow_inf_nan=False,
        description="gradient: dither ψ about the gradient's bearing [°]",
    )
    gr_leg: int = Field(4, ge=1, le=1000, description="gradient: cycles per dither leg")
    gr_min_spread_m: float = Field(
        0.3,
        gt=0,
        le=1e4,
        allow_inf_nan=False,
        description="gradient: smallest accepted std of the positions across the track [m]",
    )

    @model_validator(mode="after")
    def _gradient_window_spans_a_period(self) -> PolicyConfig:
        if self.gr_window < 2 * self.gr_leg:
            raise ValueError(
                f"gr_window ({self.gr_window}) must be at least 2·gr_leg ({2 * self.gr_leg}): "
                "a fit window must span a whole dither period"
            )
        return self

    adaptive_table: tuple[AdaptiveEntry, ...] | None = Field(
        None,
        description="adaptive: the (robot step, sigma) -> (SWS, phi) table; None = the "
        "package's (hotcold.policies.adaptive_table.default_table); load a hotcold tune file "
        "with hotcold.policies.adaptive_table.load_table",
    )
    adaptive_hysteresis_db: float = Field(
        0.3,
        ge=0,
        le=50,
        allow_inf_nan=False,
        description="adaptive: the sigma estimate must pass a midpoint between two table "
        "columns by this much before the column changes [dB]",
    )
    adaptive_tau: float = Field(
        50.0,
        ge=1,
        le=1e6,
        allow_inf_nan=False,
        description="adaptive: blocks of 6 readings the sigma estimate averages over",
    )
    adaptive_min_blocks: int = Field(
        10, ge=0, le=1_000_000, description="adaptive: blocks before the first change"
    )
    adaptive_initial_sigma_db: float = Field(
        2.0,
        ge=0,
        le=50,
        allow_inf_nan=False,
        description="adaptive: the table column used until the estimate is ready [dB]",
    )
    adaptive_target_step_m: float = Field(
        0.0,
        ge=0,
        le=1000,
        allow_inf_nan=False,
        description="adaptive: the target's step assumed by the sigma estimator [m/cycle]",
    )
    adaptive_max_ratio: float = Field(
        0.4,
        gt=0,
        le=100,
        allow_inf_nan=False,
        description="adaptive: blocks where (robot step + target step) / distance exceeds "
        "this are not used by the sigma estimator",
    )

    adaptive_margin: float = Field(
        2.0,
        ge=0,
        le=100,
        allow_inf_nan=False,
        description="adaptive: blocks whose mean RSS is within this many sigma of the "
        "receiver sensitivity are not used by the sigma estimator",
    )

    @field_validator("adaptive_table")
    @classmethod
    def _table_ok(cls, v: tuple[AdaptiveEntry, ...] | None) -> tuple[AdaptiveEntry, ...] | None:
        return None if v is None else check_table(v)

    def table(self) -> tuple[AdaptiveEntry, ...]:
        """Adaptive Hot-Cold's table: ``adaptive_table`` or the package's."""
        return default_table() if self.adaptive_table is None else self.adaptive_table

    def halt_threshold_dbm(self, link: LinkBudget) -> float:
        """The halt threshold in dBm: given directly, or the RSS at the halt distance."""
        if self.halt_dbm is not None:
            return float(self.halt_dbm)
        return link.halt_threshold_dbm(self.halt_distance_m)

    def halt_distance(self, link: LinkBudget) -> float:
        """The halt distance in metres: ``halt_distance_m``, or where the mean RSS equals
        ``halt_dbm`` when that is given."""
        if self.halt_dbm is not None:
            return float(link.distance_m(self.halt_dbm))
        return float(self.halt_distance_m)

    def buffer_size(self) -> int:
        """Scratch buffer length needed per robot (floats)."""
        if self.name == "particle_filter":
            return 10 * self.pf_particles  # hotcold.policies.particle.buffer_floats
        if self.name == "gradient":
            return 3 * self.gr_window
        # Hot-Cold's window (the prototype variant also keeps its last window values)
        memory = self.memory if self.variant == "prototype" else 0
        if self.name == "hotcold":
            return self.sws + memory
        if self.name == "adaptive":
            return max(self.sws, max(e.sws for e in self.table())) + memory
        if self.name == "trilateration":
            return {"static_lls": 3 * self.anchors, "moving_lsq": 4 * self.window}.get(
                self.trilateration, 1
            )
        return 1

    @property
    def probe_leg_cycles(self) -> int:
        """Cycles per zig-zag leg: ``probe_leg``, or the design's default."""
        if self.probe_leg is not None:
            return self.probe_leg
        return 2 if self.trilateration == "static_lls" else 6

    @property
    def probe_angle_deg(self) -> float:
        """Zig-zag offset ψ [°]: ``probe_deg``, or the design's default."""
        if self.probe_deg is not None:
            return self.probe_deg
        return 40.0 if self.trilateration == "static_lls" else 30.0

    @property
    def antennas(self) -> int:
        """Readings the radio delivers per broadcast: 3 for ``three_probe``, else 1."""
        return 3 if self.name == "trilateration" and self.trilateration == "three_probe" else 1

    @property
    def needs_pose(self) -> bool:
        """Whether the policy's decisions use the robot's own position."""
        return self.name in POLICIES_NEEDING_POSE


def pack_policy(cfg: PolicyConfig, link: LinkBudget) -> np.ndarray:
    """The policy parameter record (``PARAMS_DTYPE``, shape ``()``) of ``cfg``."""
    from hotcold.policies.core import PARAMS_DTYPE  # compiled core: imported when used

    p = np.zeros((), dtype=PARAMS_DTYPE)
    sign = 1.0 if cfg.rotation == "ccw" else -1.0
    p["policy"] = POLICIES[cfg.name]
    p["halt_dbm"] = cfg.halt_threshold_dbm(link)
    p["loss_rule"] = SIGNAL_LOSS_RULES[cfg.on_signal_loss]
    p["loss_cycles"] = cfg.signal_loss_cycles
    p["estimator"] = ESTIMATORS[cfg.estimator]
    p["kalman_q"] = cfg.kalman_q
    p["kalman_r"] = cfg.kalman_r
    p["variant"] = HOTCOLD_VARIANTS[cfg.variant]
    p["sws"] = cfg.sws
    p["phi"] = sign * math.radians(cfg.phi_deg)
    p["memory"] = cfg.memory
    p["sliding"] = 1 if cfg.sliding else 0
    p["intercept_dbm"] = link.intercept_dbm
    p["slope_db"] = link.slope_db
    p["design"] = TRILATERATION_DESIGNS[cfg.trilateration]
    p["probe"] = math.radians(cfg.probe_angle_deg)
    p["leg"] = cfg.probe_leg_cycles
    p["anchors"] = cfg.anchors
    p["range_clamp"] = 1 if cfg.range_constrained else 0
    p["window"] = cfg.window
    p["fit_sigma_db"] = cfg.fit_sigma_db
    p["prior_m"] = cfg.prior_m
    p["prior_v"] = cfg.prior_v
    p["gate_db"] = cfg.gate_db
    p["probe_std_m"] = cfg.probe_std_m
    p["lead_cycles"] = cfg.lead_cycles
    p["max_speed"] = cfg.max_speed
    p["pf_particles"] = cfg.pf_particles
    p["pf_accel"] = cfg.pf_accel
    p["pf_jitter"] = cfg.pf_jitter
    p["pf_sigma_db"] = cfg.pf_sigma_db
    p["pf_max_speed"] = cfg.pf_max_speed
    p["pf_resample"] = cfg.pf_resample
    p["pf_roughen"] = cfg.pf_roughen
    p["pf_collapse"] = cfg.pf_collapse
    p["pf_halt_m"] = cfg.halt_distance(link)
    p["pf_probe_std_m"] = cfg.pf_probe_std_m
    p["pf_intercept_dbm"] = link.intercept_dbm
    p["pf_slope_db"] = link.slope_db
    p["pf_probe"] = math.radians(30.0 if cfg.probe_deg is None else cfg.probe_deg)
    p["pf_leg"] = 6 if cfg.probe_leg is None else cfg.probe_leg
    p["gr_window"] = cfg.gr_window
    p["gr_probe"] = math.radians(cfg.gr_probe_deg)
    p["gr_leg"] = cfg.gr_leg
    p["gr_min_spread_m"] = cfg.gr_min_spread_m
    if cfg.name == "adaptive":
        pack_table(cfg.table(), p, sign, cfg.adaptive_initial_sigma_db)
    p["ad_hyst_db"] = cfg.adaptive_hysteresis_db
    p["ad_tau"] = cfg.adaptive_tau
    p["ad_min_blocks"] = cfg.adaptive_min_blocks
    p["ad_target_step_m"] = cfg.adaptive_target_step_m
    p["ad_max_ratio"] = cfg.adaptive_max_ratio
    p["ad_floor_dbm"] = link.sensitivity_dbm
    p["ad_margin"] = cfg.adaptive_margin
    return p
