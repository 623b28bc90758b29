"""The Wi-Fi interference model against values computed by hand and plain references."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from hotcold.interference import (
    InterferenceConfig,
    ber_oqpsk,
    in_band_fraction,
    interfere,
    noise_floor_dbm,
    overlap_probability,
    packet_bits,
    per_oqpsk,
)
from hotcold.radio import RadioConfig, pack_radio
from hotcold.rng import STREAM_FADING, normal, stream_key
from hotcold.sim import SimConfig, simulate

C = 299_792_458.0


def ber_by_hand(sinr: float) -> float:
    # IEEE 802.15.4 Annex E, 2450 MHz O-QPSK
    s = sum((-1) ** k * math.comb(16, k) * math.exp(20 * sinr * (1 / k - 1)) for k in range(2, 17))
    return 8 / 15 / 16 * s


def test_in_band_fraction_of_channel_17_in_wifi_channel_6() -> None:
    # 2434-2436 MHz lies inside 2437 ± 8.75 MHz: 2 of the 17.5 MHz
    assert in_band_fraction(2.435e9, 2e6, 2.437e9, 17.5e6) == pytest.approx(2 / 17.5)
    # channel 26 (2480 MHz) is clear of channel 6
    assert in_band_fraction(2.480e9, 2e6, 2.437e9, 17.5e6) == 0.0
    # channel 12 (2410 MHz) against channel 1 (2412 MHz, 2403.25-2420.75): full overlap;
    # 2404 MHz straddles the lower edge: 2403.25 - 2405 MHz = 1.75 MHz
    assert in_band_fraction(2.404e9, 2e6, 2.412e9, 17.5e6) == pytest.approx(1.75 / 17.5)


@pytest.mark.parametrize("sinr_db", [-6.0, -3.0, -1.0, 0.0, 1.0, 2.0, 4.0])
def test_ber_and_per_follow_the_standard_formula(sinr_db: float) -> None:
    sinr = 10 ** (sinr_db / 10)
    ber = ber_by_hand(sinr)
    assert ber_oqpsk(sinr) == pytest.approx(ber, rel=1e-9, abs=1e-300)
    bits = 8 * (6 + 60)
    assert packet_bits(60) == bits
    # (1 - BER)^bits loses digits to cancellation for a small BER: 1e-6 relative
    assert per_oqpsk(sinr, bits) == pytest.approx(1 - (1 - ber) ** bits, rel=1e-6, abs=1e-300)


def test_ber_limits() -> None:
    # no signal: the sum of (-1)^k C(16, k) over k = 2..16 is 15, so BER = 1/2
    assert ber_oqpsk(0.0) == pytest.approx(0.5)
    assert per_oqpsk(1e3, 528) == 0.0


def test_per_is_monotone_in_sinr() -> None:
    grid = np.linspace(-15.0, 10.0, 501)
    for bits in (48, 528, 1064):
        per = np.array([per_oqpsk(10 ** (g / 10), bits) for g in grid])
        assert np.all(np.diff(per) <= 1e-15)
        assert per[0] > 0.999 and per[-1] < 1e-9
    # a longer packet is lost more often at the same SINR
    assert per_oqpsk(1.0, 1064) > per_oqpsk(1.0, 528) > per_oqpsk(1.0, 48)


def test_overlap_probability_matches_poisson_frames() -> None:
    duty, frame, packet = 0.1, 1e-3, 66 * 32e-6
    p = overlap_probability(duty, frame, packet)
    assert p == pytest.approx(1 - 0.9 ** (1 + packet / frame))
    # Monte Carlo of the model: frames of fixed length start as a Poisson process whose
    # busy fraction is the duty cycle; a packet at t = 0 is overlapped when a frame starts
    # in [-T_w, T_p]
    rng = np.random.default_rng(7)
    rate = -math.log(1 - duty) / frame
    starts = rng.poisson(rate * (frame + packet), size=200_000)
    assert np.mean(starts > 0) == pytest.approx(p, abs=4 * math.sqrt(p * (1 - p) / 200_000))
    # and the busy fraction of such frames is the duty cycle
    horizon = 2.0
    n = rng.poisson(rate * horizon)
    t = np.sort(rng.uniform(0, horizon, n))
    grid = rng.uniform(0.1, horizon, 100_000)
    idx = np.searchsorted(t, grid) - 1
    busy = (idx >= 0) & (grid - t[np.maximum(idx, 0)] < frame)
    assert np.mean(busy) == pytest.approx(duty, abs=0.01)


def test_noise_floor() -> None:
    assert noise_floor_dbm(2e6, 10.0) == pytest.approx(-174 + 10 * math.log10(2e6) + 10)


def _testbed_radio(**interference) -> RadioConfig:
    return RadioConfig(
        frequency_hz=2.435e9, sigma_db=3.0, interference={"enabled": True, **interference}
    )


@pytest.mark.parametrize(
    ("x", "y", "which", "margin_db"),
    [(10.0, 12.0, 0, -2.0), (10.0, 12.0, 1, 0.0), (30.0, 35.0, 1, 1.0), (4.0, 6.0, 0, 3.0)],
)
def test_sinr_and_loss_at_positions_by_hand(
    x: float, y: float, which: int, margin_db: float
) -> None:
    rec = pack_radio(_testbed_radio())
    # the interferer's in-channel power by hand: eq. 2 with its power and gains at 2437 MHz,
    # the robot's 2 dBi, n = 2.8, and the 2 MHz of 17.5 MHz in the channel
    ix, iy = ((0.0, 0.0), (35.0, 40.0))[which]
    pl1 = 20 * math.log10(2.437e9) + 20 * math.log10(4 * math.pi / C)
    d = math.hypot(x - ix, y - iy)
    i_dbm = 13 + 5 + 2 - pl1 - 28 * math.log10(d) + 10 * math.log10(2 / 17.5)
    signal_dbm = i_dbm + margin_db  # a signal near the interference: PER strictly in (0, 1)
    n_mw = 10 ** ((-174 + 10 * math.log10(2e6) + 10) / 10)
    sinr = 10 ** (signal_dbm / 10) / (n_mw + 10 ** (i_dbm / 10))
    per = 1 - (1 - ber_by_hand(sinr)) ** (8 * 66)
    rssi = 10 * math.log10(10 ** (signal_dbm / 10) + 10 ** (i_dbm / 10))
    u_which = 0.25 if which == 0 else 0.75  # the two share the airtime equally
    assert 0.0 < per < 1.0
    got, lost, overlapped = interfere(rec, signal_dbm, x, y, 0.0, u_which, per / 2)
    assert overlapped
    assert got == pytest.approx(rssi, abs=1e-9)
    assert lost == (per > 0.0)  # a draw below the PER loses the packet
    _, lost, _ = interfere(rec, signal_dbm, x, y, 0.0, u_which, (per + 1.0) / 2)
    assert lost == (per >= 1.0)  # and one above it keeps it
    # no overlap: the reading is the signal, never lost
    got, lost, overlapped = interfere(rec, signal_dbm, x, y, 0.999, u_which, 0.0)
    assert (got, lost, overlapped) == (signal_dbm, False, False)


def test_config_is_validated_naming_the_field() -> None:
    with pytest.raises(ValidationError, match="duty_cycle"):
        InterferenceConfig(duty_cycle=1.0)
    with pytest.raises(ValidationError, match="interferers"):
        InterferenceConfig(interferers=[{"x": i, "y": 0} for i in range(5)])
    with pytest.raises(ValidationError, match="interferers"):
        InterferenceConfig(enabled=True, interferers=())
    with pytest.raises(ValidationError, match="psdu_bytes"):
        InterferenceConfig(psdu_bytes=128)
    with pytest.raises(ValidationError, match="typo"):
        InterferenceConfig(typo=1)
    assert RadioConfig().interference.enabled is False  # off by default


def _static_world(**radio) -> SimConfig:
    """A robot that stays put 20 m from a static target, 2 m from an interferer."""
    return SimConfig.paper(
        cycles=3000,
        arena={"width_m": 35, "height_m": 40},
        radio={"frequency_hz": 2.435e9, "sigma_db": 3.0, **radio},
        mobility={"model": "static", "start": (5.0, 5.0)},
        robot={"start": (25.0, 5.0)},
        policy={"name": "static"},
    )


def test_off_is_the_plain_link_and_zero_duty_is_off() -> None:
    off = _static_world()
    quiet = _static_world(interference={"enabled": True, "duty_cycle": 0.0})
    res = simulate([off, quiet], [3, 4], trajectories=True)
    for s in (3, 4):
        a, b = res.trajectories[(0, s)], res.trajectories[(1, s)]
        assert a.equals(b)
        # the plain link: RSS(d) + σ·z with the fading stream's normals
        link = off.radio.link_budget()
        key = np.uint64(stream_key(s, STREAM_FADING))  # from Python it comes back as int
        z = np.array([normal(key, k) for k in range(off.cycles)])
        expected = link.rss_dbm(a["distance_m"].to_numpy()) + 3.0 * z
        np.testing.assert_allclose(a["rssi_dbm"].to_numpy(), expected, rtol=0, atol=1e-9)
    for col in ("avg_distance_m", "cycles_in_range", "cycles_in_halt"):
        np.testing.assert_array_equal(res.columns[col][:2], res.columns[col][2:])


def test_losses_and_raised_rssi_in_the_engine() -> None:
    # the interferer at (27, 5) is 2 m from the robot: every overlapped packet is lost
    # (SINR < -20 dB), so the lost fraction is the overlap probability
    cfg = _static_world(
        interference={
            "enabled": True,
            "duty_cycle": 0.2,
            "interferers": [{"x": 27.0, "y": 5.0}],
        }
    )
    off = _static_world()
    res = simulate([cfg, off], [11], trajectories=True)
    on, plain = res.trajectories[(0, 11)], res.trajectories[(1, 11)]
    p = overlap_probability(0.2, 1e-3, 66 * 32e-6)
    lost = on["rssi_dbm"].isna().to_numpy()
    n = lost.size
    assert lost.mean() == pytest.approx(p, abs=4 * math.sqrt(p * (1 - p) / n))
    # the packets that got through carry the plain reading (no interference overlapped them)
    kept = ~lost
    np.testing.assert_array_equal(on["rssi_dbm"][kept], plain["rssi_dbm"][kept])

    # far from the interferers and next to the target, overlapped packets get through and
    # report signal plus interference: the reading rises by 10·log10(1 + I/S)
    near = _static_world(
        interference={"enabled": True, "duty_cycle": 0.5, "interferers": [{"x": 35, "y": 40}]}
    ).with_(robot={"start": (6.0, 5.0)})
    base = near.with_(radio={"interference": {"enabled": False}})
    res = simulate([near, base], [5], trajectories=True)
    a, b = res.trajectories[(0, 5)]["rssi_dbm"], res.trajectories[(1, 5)]["rssi_dbm"]
    raised = (a > b + 1e-12).to_numpy()
    p = overlap_probability(0.5, 1e-3, 66 * 32e-6)
    assert raised.mean() == pytest.approx(p, abs=4 * math.sqrt(p * (1 - p) / raised.size))
    assert not (a < b - 1e-12).any()
    pl1 = 20 * math.log10(2.437e9) + 20 * math.log10(4 * math.pi / C)
    i_dbm = 13 + 5 + 2 - pl1 - 28 * math.log10(math.hypot(29.0, 35.0)) + 10 * math.log10(2 / 17.5)
    expected = 10 * np.log10(10 ** (b[raised] / 10) + 10 ** (i_dbm / 10))
    np.testing.assert_allclose(a[raised], expected, rtol=0, atol=1e-9)
