"""The Wi-Fi interference model's configuration (``hotcold.interference`` says what it
models and computes it). This module imports no numba: the command line reads the fields."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["MAX_INTERFERERS", "InterferenceConfig", "Interferer"]

#: the most interferers a radio record holds
MAX_INTERFERERS = 4


class Interferer(BaseModel):
    """One Wi-Fi transmitter (the paper's Raspberry Pi with its 5 dBi antenna at 13 dBm)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    x: float = Field(ge=-1e6, le=1e6, allow_inf_nan=False, description="position [m]")
    y: float = Field(ge=-1e6, le=1e6, allow_inf_nan=False, description="position [m]")
    tx_power_dbm: float = Field(13.0, ge=-60, le=40, allow_inf_nan=False)
    antenna_gain_dbi: float = Field(5.0, ge=-20, le=30, allow_inf_nan=False)
    airtime_share: float = Field(
        1.0, gt=0, le=1e6, allow_inf_nan=False, description="relative share of the frames sent"
    )


class InterferenceConfig(BaseModel):
    """The Wi-Fi interference model (off by default). Defaults: the paper's elevated-noise
    setting (section 5.2.2) where it gives a value, standards and stated assumptions
    otherwise (see the module's docstring)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    enabled: bool = False
    interferers: tuple[Interferer, ...] = Field(
        (Interferer(x=0.0, y=0.0), Interferer(x=35.0, y=40.0)),
        description="the paper: two devices at (0, 0) and (35, 40), 13 dBm, 5 dBi",
    )
    wifi_center_hz: float = Field(
        2.437e9, gt=0, le=1e12, allow_inf_nan=False, description="802.11 channel 6 (the paper)"
    )
    wifi_occupied_bandwidth_hz: float = Field(
        17.5e6,
        gt=0,
        le=1e9,
        allow_inf_nan=False,
        description="802.11n HT20: 56 subcarriers x 312.5 kHz (IEEE 802.11-2016, 19.3.7); "
        "the nominal channel is 20 MHz",
    )
    channel_bandwidth_hz: float = Field(
        2e6,
        gt=0,
        le=1e9,
        allow_inf_nan=False,
        description="802.15.4 channel width (the paper; IEEE 802.15.4-2015, 12.3.2); the "
        "channel's centre is the link's frequency (radio.frequency_hz)",
    )
    duty_cycle: float = Field(
        0.1,
        ge=0,
        lt=1,
        allow_inf_nan=False,
        description="fraction of the time a Wi-Fi frame is on the air (assumption: the "
        "paper does not give the traffic, and reports every reading relayed, so most "
        "broadcasts got through: 10 % airtime, 28 % of the packets overlapped)",
    )
    frame_s: float = Field(
        1e-3,
        gt=0,
        le=1,
        allow_inf_nan=False,
        description="Wi-Fi frame duration [s] (assumption: an aggregated 802.11n frame; "
        "at most 5.484 ms, aPPDUMaxTime)",
    )
    psdu_bytes: int = Field(
        60,
        ge=1,
        le=127,
        description="802.15.4 payload (PSDU) of one broadcast [bytes] (assumption: an "
        "e-health reading; at most 127, aMaxPhyPacketSize)",
    )
    noise_figure_db: float = Field(
        10.0,
        ge=0,
        le=40,
        allow_inf_nan=False,
        description="receiver noise figure (assumption: a typical 2.4 GHz 802.15.4 radio)",
    )

    @model_validator(mode="after")
    def _interferer_count(self) -> InterferenceConfig:
        if self.enabled and not self.interferers:
            raise ValueError("interferers: an enabled interference model needs an interferer")
        if len(self.interferers) > MAX_INTERFERERS:
            raise ValueError(f"interferers: at most {MAX_INTERFERERS}, got {len(self.interferers)}")
        return self
