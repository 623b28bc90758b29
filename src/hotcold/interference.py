"""Interference from IEEE 802.11 (Wi-Fi) transmitters on the IEEE 802.15.4 link.

The elevated-noise experiments of the paper's testbed (section 5.2.2) ran two Raspberry Pi
devices at (0, 0) and (35, 40) exchanging data over an IEEE 802.11n link on channel 6
(2437 MHz, 20 MHz), 13 dBm with 5 dBi omni-directional antennas, against the 802.15.4 link
on channel 17 (2435 MHz, 2 MHz wide). This module models what that does to each reading.

Per broadcast (one reading), with the robot at ``(x, y)``:

1. **Power of each interferer at the robot** [dBm], over the Wi-Fi bandwidth, from the
   *same propagation model as the link* (``hotcold.radio``: the configured link budget, path
   loss exponent and receive antenna gain, the interferer's power, antenna gain and centre
   frequency)::

       I_i(d_i) = A_i - 10·n·log10(d_i),      d_i = |(x, y) - (x_i, y_i)|

2. **The share that falls in the 802.15.4 channel.** The 802.11n HT20 OFDM signal occupies
   56 subcarriers spaced 312.5 kHz apart, 17.5 MHz around its centre (IEEE 802.11-2016,
   19.3.7), with a flat power spectral density over them; the 802.15.4 receiver takes the
   2 MHz around its channel's centre (IEEE 802.15.4-2015, 12.3.2: channel 11 + k at
   2405 + 5k MHz). The in-band fraction is the overlap of the two bands over the occupied
   width::

       F = max(0, min(f_c + B_c/2, f_w + B_w/2) - max(f_c - B_c/2, f_w - B_w/2)) / B_w

   (channel 17 against channel 6: 2 MHz / 17.5 MHz = 0.114, -9.42 dB). The spectral mask's
   sidebands beyond the occupied width (-20 dBr and lower) are neglected.

3. **When interference overlaps a packet.** Wi-Fi frames of duration ``T_w`` start as a
   Poisson process; the medium is busy a fraction ``δ`` (the duty cycle) of the time, so
   frames start at the rate ``λ = -ln(1 - δ) / T_w`` (an M/D/∞ busy process). A packet of
   duration ``T_p`` (its on-air bytes at 250 kb/s: 32 µs a byte) is free of interference
   only if no frame starts within ``T_w`` before it or during it::

       P_overlap = 1 - exp(-λ (T_w + T_p)) = 1 - (1 - δ)^(1 + T_p / T_w)

   An overlapping frame is sent by one interferer (the two share the one Wi-Fi link, so one
   transmits at a time), chosen by its share of the airtime; the frame is taken to cover the
   whole packet (a conservative simplification: a partial overlap is counted as full).

4. **Packet error rate.** With the packet's signal ``S`` (path loss and shadowing, as
   without interference) and the thermal noise ``N = -174 dBm/Hz + 10·log10(B_c) + NF``,
   ``SINR = S / (N + F·I)`` (linear), and the bit error rate of the 2450 MHz O-QPSK PHY
   (IEEE 802.15.4-2015, Annex E, E.4.1.8)::

       BER = (8/15)·(1/16)·Σ_{k=2..16} (-1)^k · C(16, k) · exp(20 · SINR · (1/k - 1))
       PER = 1 - (1 - BER)^(8 · L)                                  L: bytes on air

   A packet no interference overlaps is lost only by the link's sensitivity rule.

5. **Reported RSSI.** The RSSI a radio reports is the energy in its channel: a packet
   received while interference overlaps it reports ``10·log10(10^(S/10) + 10^(F·I/10))``.

Random draws (``hotcold.rng``, the run's ``STREAM_INTERFERENCE`` stream): the reading of
cycle ``k`` uses uniforms ``3k`` (overlap), ``3k + 1`` (which interferer) and ``3k + 2``
(loss). With the model off no draw is made and results are those of the plain link.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hotcold.interference_config import MAX_INTERFERERS, InterferenceConfig, Interferer

__all__ = [
    "INTERFERENCE_DTYPE",
    "MAX_INTERFERERS",
    "InterferenceConfig",
    "Interferer",
    "ber_oqpsk",
    "in_band_fraction",
    "noise_floor_dbm",
    "overlap_probability",
    "packet_bits",
    "per_oqpsk",
]

#: the 2450 MHz O-QPSK PHY: 250 kb/s, so a byte lasts 32 µs
OQPSK_BYTE_S = 32e-6
#: synchronisation header (4 B preamble + 1 B SFD) and PHY header (1 B), IEEE 802.15.4-2015 12.1
OQPSK_OVERHEAD_BYTES = 6
#: thermal noise density at 290 K [dBm/Hz]
THERMAL_NOISE_DBM_HZ = -174.0

#: the interference fields of a radio record (``hotcold.radio.RADIO_DTYPE``)
INTERFERENCE_DTYPE = [
    ("interference", np.int64),  # 1: the model is on
    ("noise_floor_dbm", np.float64),  # thermal noise in the channel
    ("overlap_probability", np.float64),  # of a packet by a Wi-Fi frame
    ("packet_bits", np.float64),  # bits on air per packet
    ("interferers", np.int64),  # how many of the rows below are used
    ("int_x", np.float64, (MAX_INTERFERERS,)),  # positions [m]
    ("int_y", np.float64, (MAX_INTERFERERS,)),
    # in-channel power at 1 m [dBm]: the interferer's link budget plus 10·log10(F)
    ("int_intercept_dbm", np.float64, (MAX_INTERFERERS,)),
    ("int_slope_db", np.float64, (MAX_INTERFERERS,)),  # 10·n
    ("int_share_cum", np.float64, (MAX_INTERFERERS,)),  # cumulative airtime shares
]


def in_band_fraction(
    channel_hz: float, channel_bw_hz: float, wifi_hz: float, wifi_bw_hz: float
) -> float:
    """The share of a flat Wi-Fi spectrum ``wifi_hz ± wifi_bw_hz/2`` in the channel
    ``channel_hz ± channel_bw_hz/2``."""
    lo = max(channel_hz - channel_bw_hz / 2.0, wifi_hz - wifi_bw_hz / 2.0)
    hi = min(channel_hz + channel_bw_hz / 2.0, wifi_hz + wifi_bw_hz / 2.0)
    return max(0.0, hi - lo) / wifi_bw_hz


def packet_bits(psdu_bytes: int) -> int:
    """Bits on air of a packet with ``psdu_bytes`` of payload (headers included)."""
    return 8 * (OQPSK_OVERHEAD_BYTES + psdu_bytes)


def overlap_probability(duty_cycle: float, frame_s: float, packet_s: float) -> float:
    """``1 - (1 - δ)^(1 + T_p / T_w)``: a packet of ``packet_s`` meets a Wi-Fi frame."""
    return 1.0 - (1.0 - duty_cycle) ** (1.0 + packet_s / frame_s)


def noise_floor_dbm(channel_bw_hz: float, noise_figure_db: float) -> float:
    """Thermal noise in the channel: ``-174 dBm/Hz + 10·log10(B) + NF``."""
    return THERMAL_NOISE_DBM_HZ + 10.0 * math.log10(channel_bw_hz) + noise_figure_db


_BINOM16 = np.array([float(math.comb(16, k)) for k in range(17)])


@njit(cache=True, nogil=True, error_model="numpy")
def ber_oqpsk(sinr: float) -> float:
    """Bit error rate of the 2450 MHz O-QPSK PHY at the linear ``sinr`` (IEEE 802.15.4,
    Annex E): ``(8/15)(1/16) Σ_{k=2}^{16} (-1)^k C(16,k) exp(20·SINR·(1/k - 1))``."""
    total = 0.0
    for k in range(2, 17):
        term = _BINOM16[k] * math.exp(20.0 * sinr * (1.0 / k - 1.0))
        total += term if k % 2 == 0 else -term
    ber = (8.0 / 15.0) * (1.0 / 16.0) * total
    return min(max(ber, 0.0), 0.5)


@njit(cache=True, nogil=True, error_model="numpy")
def per_oqpsk(sinr: float, bits: float) -> float:
    """Packet error rate ``1 - (1 - BER)^bits`` at the linear ``sinr``."""
    ber = ber_oqpsk(sinr)
    if ber <= 0.0:
        return 0.0
    return -math.expm1(bits * math.log1p(-ber))


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def interferer_power_dbm(radio, i: int, x: float, y: float) -> float:
    """In-channel power of interferer ``i`` at ``(x, y)`` [dBm] (the link's path loss)."""
    d = math.hypot(x - radio.int_x[i], y - radio.int_y[i])
    return radio.int_intercept_dbm[i] - radio.int_slope_db[i] * math.log10(max(d, 1e-3))


@njit(cache=True, nogil=True, error_model="numpy")
def interfere(
    radio, signal_dbm: float, x: float, y: float, u_overlap: float, u_which: float, u_loss: float
) -> tuple[float, bool, bool]:
    """The reading of a packet received at ``signal_dbm`` at ``(x, y)`` under the Wi-Fi
    interference of the ``radio`` record: ``(reported RSSI [dBm], lost, overlapped)``,
    with the three uniforms of the module's docstring."""
    if u_overlap >= radio.overlap_probability:
        return signal_dbm, False, False
    i = 0
    while i < radio.interferers - 1 and u_which >= radio.int_share_cum[i]:
        i += 1
    interference_mw = 10.0 ** (interferer_power_dbm(radio, i, x, y) / 10.0)
    signal_mw = 10.0 ** (signal_dbm / 10.0)
    noise_mw = 10.0 ** (radio.noise_floor_dbm / 10.0)
    sinr = signal_mw / (noise_mw + interference_mw)
    lost = u_loss < per_oqpsk(sinr, radio.packet_bits)
    return 10.0 * math.log10(signal_mw + interference_mw), lost, True


def pack_interference(cfg: InterferenceConfig, channel_hz: float, budgets, rec) -> None:
    """Fill the interference fields of radio record ``rec`` (``budgets``: each
    interferer's ``(intercept_dbm, slope_db)`` from the link's propagation model)."""
    rec["interference"] = int(cfg.enabled)
    rec["noise_floor_dbm"] = noise_floor_dbm(cfg.channel_bandwidth_hz, cfg.noise_figure_db)
    bits = packet_bits(cfg.psdu_bytes)
    rec["packet_bits"] = bits
    rec["overlap_probability"] = overlap_probability(
        cfg.duty_cycle, cfg.frame_s, bits / 8 * OQPSK_BYTE_S
    )
    frac = in_band_fraction(
        channel_hz, cfg.channel_bandwidth_hz, cfg.wifi_center_hz, cfg.wifi_occupied_bandwidth_hz
    )
    n = len(cfg.interferers)
    rec["interferers"] = n
    shares = np.array([it.airtime_share for it in cfg.interferers], dtype=float)
    cum = np.cumsum(shares) / shares.sum() if n else np.zeros(0)
    for i, it in enumerate(cfg.interferers):
        intercept, slope = budgets[i]
        rec["int_x"][i] = it.x
        rec["int_y"][i] = it.y
        # no overlap at all: -inf in the channel (an interferer that cannot be heard)
        rec["int_intercept_dbm"][i] = intercept + 10.0 * math.log10(frac) if frac > 0 else -np.inf
        rec["int_slope_db"][i] = slope
        rec["int_share_cum"][i] = cum[i]
