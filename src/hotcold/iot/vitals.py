"""A seeded, physiologically plausible generator of the e-health kit's readings, with scripted
events (a fall, a falling SpO2, lying down, standing up).

Resting adult defaults: heart rate 70 bpm, SpO2 97.5 %, body temperature 36.8 degC,
breathing 14 /min, skin conductance 5 uS. Slow variation is an Ornstein-Uhlenbeck process per
vital (``x += (mu - x)·dt/tau + sigma·sqrt(2·dt/tau)·N(0,1)``); the heart rate carries
respiratory sinus arrhythmia (±2 bpm at the breathing frequency); the airflow sample is the
breathing waveform ``sin(breath phase)``; the ECG is a sum of Gaussian P, Q, R, S and T waves
over the beat phase (after McSharry et al., 2003) with baseline wander at the breathing
frequency; skin conductance has spontaneous responses (1 per 20 s on average).

Events (``NAME@SECONDS`` from the start):

``fall``
    body position upright -> prone; heart rate +35 bpm (rise 5 s, decay 120 s), breathing
    +6 /min, a large skin-conductance response.
``desaturation``
    SpO2 falls linearly by 12.5 points over 60 s (97.5 % -> 85 %) and stays low.
``lie_down`` / ``stand_up``
    body position -> supine / upright, nothing else.

All randomness comes from ``numpy.random.default_rng(seed)``: the same seed and events give the
same readings.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from hotcold.errors import ConfigError
from hotcold.iot.packet import ECG_RATE_HZ, Readings

__all__ = ["EVENTS", "Event", "VitalsGenerator", "parse_events"]

EVENTS = ("fall", "desaturation", "lie_down", "stand_up")
_EVENT_RE = re.compile(r"([a-z_]+)@([0-9]+(?:\.[0-9]*)?)")

# (phase of the wave centre in the beat [0, 1), amplitude [mV], width [phase])
_PQRST = ((0.20, 0.15, 0.025), (0.37, -0.12, 0.010), (0.40, 1.20, 0.010),
          (0.43, -0.25, 0.010), (0.65, 0.30, 0.040))  # fmt: skip


@dataclass(frozen=True, order=True)
class Event:
    at_s: float  # seconds from the start
    name: str


def parse_events(text: str | None) -> list[Event]:
    """Parse ``"fall@30,desaturation@60"``; raises ``ConfigError`` naming the bad item."""
    if text is None or not text.strip():
        return []
    events = []
    for item in text.split(","):
        m = _EVENT_RE.fullmatch(item.strip())
        if m is None or m.group(1) not in EVENTS:
            raise ConfigError(
                f"event {item.strip()!r} is not NAME@SECONDS with NAME one of {', '.join(EVENTS)}"
            )
        events.append(Event(float(m.group(2)), m.group(1)))
    return sorted(events)


class _OU:
    def __init__(self, mu: float, sigma: float, tau_s: float, x0: float | None = None) -> None:
        self.mu, self.sigma, self.tau = mu, sigma, tau_s
        self.x = mu if x0 is None else x0

    def step(self, dt: float, z: float) -> float:
        self.x += (self.mu - self.x) * dt / self.tau + self.sigma * math.sqrt(2 * dt / self.tau) * z
        return self.x


class VitalsGenerator:
    """Readings at successive times; call :meth:`sample` with non-decreasing ``t_s``."""

    def __init__(self, seed: int = 0, events: list[Event] | None = None) -> None:
        self.rng = np.random.default_rng(seed)
        self.events = sorted(events or [])
        for e in self.events:
            if e.name not in EVENTS or not (math.isfinite(e.at_s) and e.at_s >= 0):
                raise ConfigError(f"event {e} is invalid")
        self._hr = _OU(70.0, 3.0, 30.0)
        self._br = _OU(14.0, 1.0, 60.0)
        self._spo2 = _OU(97.5, 0.3, 20.0)
        self._temp = _OU(36.8, 0.05, 600.0)
        self._scl = _OU(5.0, 0.5, 120.0)
        self._t = 0.0
        self._beat = float(self.rng.uniform())  # phase of the heart beat [0, 1)
        self._breath = float(self.rng.uniform(0, 2 * math.pi))  # breathing phase [rad]
        self._scr: list[tuple[float, float]] = []  # (onset time [s], amplitude [uS])
        self._fired = 0
        self._fall_at: float | None = None
        self._desat_at: float | None = None
        self.position = "upright"

    def _fire_events(self, t: float) -> None:
        while self._fired < len(self.events) and self.events[self._fired].at_s <= t:
            e = self.events[self._fired]
            self._fired += 1
            if e.name == "fall":
                self._fall_at = e.at_s
                self.position = "prone"
                self._scr.append((e.at_s, 4.0))
            elif e.name == "desaturation":
                self._desat_at = e.at_s
            elif e.name == "lie_down":
                self.position = "supine"
            else:
                self.position = "upright"

    def _fall_gain(self, t: float) -> float:
        """0 before a fall, rising to 1 over ~5 s, decaying with 120 s afterwards."""
        if self._fall_at is None or t < self._fall_at:
            return 0.0
        u = t - self._fall_at
        return (1.0 - math.exp(-u / 5.0 * 3.0)) * math.exp(-u / 120.0)

    def sample(self, t_s: float) -> Readings:
        """The readings at ``t_s`` seconds from the start, with the ECG of the interval since
        the previous sample (at least one sample, at most 1 s)."""
        if not t_s >= self._t:
            raise ConfigError(f"time {t_s} s is before the previous sample at {self._t} s")
        dt = max(t_s - self._t, 1.0 / ECG_RATE_HZ)
        n_ecg = int(round(min(dt, 1.0) * ECG_RATE_HZ))
        z = [float(x) for x in self.rng.standard_normal(8)]
        self._fire_events(t_s)
        fall = self._fall_gain(t_s)
        hr_rest = self._hr.step(dt, z[0])
        br = min(max(self._br.step(dt, z[1]) + 6.0 * fall, 4.0), 60.0)
        spo2 = self._spo2.step(dt, z[2])
        if self._desat_at is not None and t_s > self._desat_at:
            spo2 -= 12.5 * min((t_s - self._desat_at) / 60.0, 1.0)
        temp = self._temp.step(dt, z[3])
        if self.rng.uniform() < dt / 20.0:
            self._scr.append((t_s, float(self.rng.uniform(0.2, 1.0))))
        self._scr = [(t0, a) for t0, a in self._scr if t_s - t0 < 30.0]
        phasic = sum(
            a * (1 - math.exp(-(t_s - t0) / 1.0)) * math.exp(-(t_s - t0) / 3.0)
            for t0, a in self._scr
            if t_s >= t0
        )
        conductance = min(max(self._scl.step(dt, z[4]) + phasic, 0.5), 60.0)

        # the ECG and the breathing phase, sample by sample over the interval
        ecg = np.empty(n_ecg)
        noise = self.rng.standard_normal(n_ecg) * 0.015
        h = 1.0 / ECG_RATE_HZ
        hr = hr_rest
        for i in range(n_ecg):
            self._breath += 2 * math.pi * br / 60.0 * h
            hr = hr_rest + 35.0 * fall + 2.0 * math.sin(self._breath)
            self._beat = (self._beat + hr / 60.0 * h) % 1.0
            v = 0.05 * math.sin(self._breath)
            for centre, amp, width in _PQRST:
                d = self._beat - centre
                v += amp * math.exp(-0.5 * (d / width) ** 2)
            ecg[i] = v + noise[i]
        self._t = t_s
        airflow = math.sin(self._breath) + 0.03 * z[5]
        return Readings(
            heart_rate_bpm=round(min(max(hr, 30.0), 220.0), 1),
            spo2_pct=round(min(max(spo2, 60.0), 100.0), 1),
            body_temp_c=round(min(max(temp, 34.0), 42.0), 2),
            breathing_rate_bpm=round(br, 1),
            airflow=round(min(max(airflow, -1.0), 1.0), 3),
            skin_conductance_us=round(conductance, 2),
            skin_resistance_kohm=round(1000.0 / conductance, 1),
            ecg_mv=tuple(round(float(x), 3) for x in np.clip(ecg, -9.9, 9.9)),
            body_position=self.position,
        )
