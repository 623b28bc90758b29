"""The vitals generator: seeded, plausible, and its scripted events do what they say."""

from __future__ import annotations

import numpy as np
import pytest

from hotcold.errors import ConfigError
from hotcold.iot import packet as pk
from hotcold.iot.vitals import Event, VitalsGenerator, parse_events


def run(seed: int, events: str | None, seconds: float) -> list[pk.Readings]:
    g = VitalsGenerator(seed, parse_events(events))
    return [g.sample(0.5 * (k + 1)) for k in range(int(seconds / 0.5))]


def test_same_seed_same_readings_other_seed_other_readings() -> None:
    assert run(4, "fall@5", 20) == run(4, "fall@5", 20)
    assert run(4, None, 20) != run(5, None, 20)


def test_resting_values_are_plausible_and_every_packet_encodes() -> None:
    rs = run(1, None, 300)
    hr = np.array([r.heart_rate_bpm for r in rs])
    assert 55 < hr.mean() < 85 and hr.std() < 8
    assert all(95 <= r.spo2_pct <= 100 for r in rs)
    assert all(36.0 < r.body_temp_c < 37.6 for r in rs)
    assert all(8 <= r.breathing_rate_bpm <= 20 for r in rs)
    assert all(r.skin_resistance_kohm == pytest.approx(1000 / r.skin_conductance_us, rel=1e-2)
               for r in rs)  # fmt: skip
    assert {r.body_position for r in rs} == {"upright"}
    assert all(len(r.ecg_mv) == 50 for r in rs)
    for i, r in enumerate(rs):
        pk.decode(pk.encode(pk.Packet("P1", i, 1e9 + i / 2, r), b"k" * 32), {"P1": b"k" * 32})


def test_ecg_beats_at_the_heart_rate() -> None:
    rs = run(2, None, 60)
    ecg = np.concatenate([r.ecg_mv for r in rs])
    # R peaks: local maxima above 0.6 mV (R is 1.2 mV, every other wave below 0.35 mV)
    peaks = np.flatnonzero((ecg[1:-1] > 0.6) & (ecg[1:-1] >= ecg[:-2]) & (ecg[1:-1] > ecg[2:]))
    beats_per_min = len(peaks)  # 60 s of samples
    mean_hr = np.mean([r.heart_rate_bpm for r in rs])
    assert beats_per_min == pytest.approx(mean_hr, rel=0.08)


def test_a_fall_turns_the_body_and_raises_the_heart_rate() -> None:
    quiet = run(3, None, 60)
    fall = run(3, "fall@20", 60)
    assert quiet[:39] == fall[:39]  # identical until the event (same draws)
    assert {r.body_position for r in fall[:39]} == {"upright"}
    assert {r.body_position for r in fall[40:]} == {"prone"}
    before = np.mean([r.heart_rate_bpm for r in fall[30:40]])
    after = np.mean([r.heart_rate_bpm for r in fall[60:80]])  # 10-20 s after the fall
    assert after - before > 20
    br_before = np.mean([r.breathing_rate_bpm for r in fall[30:40]])
    br_after = np.mean([r.breathing_rate_bpm for r in fall[60:80]])
    assert br_after - br_before > 3  # +6 /min at full effect


def test_desaturation_falls_over_a_minute_and_stays_low() -> None:
    rs = run(6, "desaturation@10", 120)
    spo2 = np.array([r.spo2_pct for r in rs])
    assert spo2[:19].min() > 95
    assert 88 < spo2[79] < 95  # half-way (t = 40 s): 97.5 - 6.25
    assert spo2[150:].max() < 87.5


def test_bad_events_are_refused() -> None:
    with pytest.raises(ConfigError, match="jump@3"):
        parse_events("fall@1,jump@3")
    with pytest.raises(ConfigError, match="NAME@SECONDS"):
        parse_events("fall")
    with pytest.raises(ConfigError):
        VitalsGenerator(0, [Event(-1.0, "fall")])
    g = VitalsGenerator(0)
    g.sample(5.0)
    with pytest.raises(ConfigError, match="before"):
        g.sample(4.0)
