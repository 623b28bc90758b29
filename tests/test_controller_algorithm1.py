"""The controller (variant algorithm1) against a literal transcription of Algorithm 1."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hotcold.policies import Controller, PolicyConfig
from hotcold.radio import RadioConfig

LINK = RadioConfig().link_budget()


def algorithm1_literal(
    readings: list[float], sws: int, halt: float
) -> list[tuple[bool, bool, bool]]:
    """Algorithm 1 of the paper, line by line; returns per reading (moved, rotated, is_halt).

    The rotation and the move after a pair of windows are attributed to the pair's last
    reading (they happen right after it, before the next GetRSSI).
    """
    events: list[list[bool]] = []
    stream = iter(readings)
    try:
        while True:  # while Tracking-Following
            samples_average = [0.0, 0.0, 0.0]  # 1-based
            j = 1
            is_halt = False
            while j <= 2:
                rssi = [0.0] * (sws + 1)
                i = 1
                while i <= sws:
                    is_halt = False
                    rssi[i] = next(stream)  # GetRSSI
                    events.append([False, False, False])
                    samples_average[j] += rssi[i]
                    if rssi[i] <= halt:
                        if i < sws:
                            events[-1][0] = True  # Move by robot step size
                    else:
                        is_halt = True
                        events[-1][2] = True
                    i += 1
                samples_average[j] /= sws
                j += 1
            if not is_halt:
                if samples_average[1] > samples_average[2]:
                    events[-1][1] = True  # Rotate
                events[-1][0] = True  # Move by robot step size
    except StopIteration:
        pass
    return [tuple(e) for e in events]


@pytest.mark.parametrize("sws", [1, 2, 3, 4, 7])
@pytest.mark.parametrize("seed", range(6))
def test_matches_literal_algorithm1(sws: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    halt = -60.0
    # a walk of readings around the halt threshold, so halts, hots and colds all occur
    readings = list(-62.0 + np.cumsum(rng.normal(0, 1.5, 400)))
    expected = algorithm1_literal(readings, sws, halt)
    ctl = Controller(PolicyConfig(sws=sws, halt_dbm=halt, phi_deg=137.0), LINK)
    phi = math.radians(137.0)
    for k, z in enumerate(readings):
        before = ctl.heading
        d = ctl.step(z)
        rotated = not math.isclose(d.heading, before, abs_tol=1e-12)
        if rotated:
            assert math.isclose((d.heading - before) % (2 * math.pi), phi, abs_tol=1e-9)
        got = (d.move, rotated, d.halted)
        # cycles whose window is still open may differ only when no pair ended yet: none
        if k < len(expected):
            assert got == expected[k], f"reading {k}"


def test_every_pair_ends_with_a_comparison_and_rotations_only_when_cold() -> None:
    ctl = Controller(PolicyConfig(sws=2, halt_dbm=0.0), LINK)
    # pair 1: means -70, -71 -> cold (rotate); pair 2: -71, -70 -> hot (no rotation)
    seq = [-70, -70, -71, -71, -71, -71, -70, -70]
    rotations = []
    for z in seq:
        before = ctl.heading
        d = ctl.step(z)
        rotations.append(not math.isclose(d.heading, before))
    assert rotations == [False, False, False, True, False, False, False, False]


def test_clockwise_rotation_turns_the_other_way() -> None:
    ctl = Controller(PolicyConfig(sws=1, halt_dbm=0.0, rotation="cw"), LINK)
    ctl.step(-70.0)
    d = ctl.step(-75.0)
    assert math.isclose(d.heading, math.radians(360 - 137), abs_tol=1e-9)
