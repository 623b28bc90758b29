"""Hot-Cold's boundary cases, pinned for every variant through the public ``Controller``.

- **A tie is hot.** Two equal window values are "hot": the robot keeps its heading. Only a
  second value strictly lower than the first is "cold" (a turn by φ). The prototype variant
  compares its M window values in sequence: equal neighbours count neither as a rise nor as a
  fall, and the direction is kept when rises >= falls.
- **The halt test.** ``algorithm1`` halts on RSSI > threshold (Algorithm 1, line 11), so a
  reading exactly at the threshold does not halt; ``reference`` halts on RSSI >= threshold
  (the published simulator), so it does; ``prototype`` stops while the newest *window value*
  is > threshold, so a window whose value is exactly the threshold does not stop the robot.

Every reading is an integer or a half (or the threshold plus a power of two), so the window
means are exact in binary floating point and a tie is a tie.
"""

from __future__ import annotations

import math

import pytest

from hotcold.policies import Controller, PolicyConfig
from hotcold.radio import RadioConfig

HALT = -50.0  # the halt threshold [dBm]
BELOW = -60.0  # a reading well below it
EPS = 2.0**-10  # exact: HALT + EPS and HALT - EPS are representable and differ from HALT
VARIANTS = ("algorithm1", "reference", "prototype")
SWS = (1, 2, 3, 4)
PHI = math.radians(137.0)


def controller(variant: str, sws: int, **options) -> Controller:
    ctl = Controller(
        PolicyConfig(sws=sws, halt_dbm=HALT, variant=variant, **options),
        RadioConfig().link_budget(),
    )
    ctl.reset(seed=1)
    return ctl


def window(mean: float, sws: int, k: int) -> list[float]:
    """``sws`` readings whose mean is exactly ``mean``, not all equal when sws > 1, in another
    order for each window index ``k`` (so windows of one mean also have one median)."""
    offsets = [0.0] if sws == 1 else [0.5 * (sws - 1)] + [-0.5] * (sws - 1)
    assert sum(offsets) == 0.0
    k %= sws
    return [mean + o for o in offsets[k:] + offsets[:k]]


def feed(ctl: Controller, readings: list[float]) -> list:
    return [ctl.step(r) for r in readings]


def windows(means: list[float], sws: int) -> list[float]:
    return [r for k, m in enumerate(means) for r in window(m, sws, k)]


# ---------------------------------------------------------------------------- a tie is hot


@pytest.mark.parametrize("sws", SWS)
@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("estimator", ["mean", "median"])
def test_two_equal_window_values_are_hot_and_keep_the_heading(variant, sws, estimator) -> None:
    ctl = controller(variant, sws, estimator=estimator)
    decisions = feed(ctl, windows([BELOW] * 8, sws))
    indications = [d.indication for d in decisions if d.indication is not None]
    assert len(indications) >= 3  # pairs (or, prototype, M values) were compared
    assert indications == ["hot"] * len(indications)
    assert [d.turn for d in decisions] == [0.0] * len(decisions)
    assert ctl.heading == 0.0
    assert not any(d.halted for d in decisions)


@pytest.mark.parametrize("sws", SWS)
@pytest.mark.parametrize("variant", VARIANTS)
def test_a_second_window_value_lower_by_the_least_step_is_cold_and_turns(variant, sws) -> None:
    """The other side of the tie: the comparison sees a fall of 2**-10 dB. (Window values
    fall all along, so every comparison is cold whichever windows the variant pairs.)"""
    ctl = controller(variant, sws)
    decisions = feed(ctl, windows([BELOW - k * EPS for k in range(8)], sws))
    indications = [d.indication for d in decisions if d.indication is not None]
    assert len(indications) >= 3 and indications == ["cold"] * len(indications)
    turns = [d.turn for d in decisions if d.turn != 0.0]
    assert turns and all(t == pytest.approx(PHI) for t in turns)


@pytest.mark.parametrize("sws", [1, 3])
@pytest.mark.parametrize(
    ("values", "indication"),
    [
        ([-60.0, -60.0, -61.0], "cold"),  # 0 rises, 1 fall: an equal pair is not a rise
        ([-61.0, -61.0, -60.0], "hot"),  # 1 rise, 0 falls: an equal pair is not a fall
        ([-60.0, -59.0, -60.0], "hot"),  # 1 rise, 1 fall: rises >= falls keeps the heading
        ([-60.0, -61.0, -60.0], "hot"),
        ([-60.0, -60.0, -60.0], "hot"),  # no rise, no fall
    ],
    ids=["equal-fall", "equal-rise", "rise-fall", "fall-rise", "equal-equal"],
)
def test_the_prototype_counts_rises_and_falls_among_m_values(values, indication, sws) -> None:
    ctl = controller("prototype", sws, memory=3)
    decisions = feed(ctl, windows(values, sws))
    assert [d.indication for d in decisions if d.indication is not None] == [indication]
    assert (decisions[-1].turn != 0.0) == (indication == "cold")


# ------------------------------------------------------------------------ the halt test


@pytest.mark.parametrize("sws", SWS)
def test_algorithm1_a_reading_at_the_threshold_does_not_halt(sws) -> None:
    ctl = controller("algorithm1", sws)
    decisions = feed(ctl, [HALT] * (4 * sws))
    assert not any(d.halted for d in decisions)
    assert any(d.move for d in decisions)


@pytest.mark.parametrize("sws", SWS)
def test_algorithm1_a_reading_above_the_threshold_halts(sws) -> None:
    for k in range(2 * sws):  # at every position of the pair's two windows
        ctl = controller("algorithm1", sws)
        feed(ctl, [BELOW] * k)
        d = ctl.step(HALT + EPS)
        assert d.halted and not d.move and d.indication is None, k
        assert ctl.step(HALT).halted is False


@pytest.mark.parametrize("sws", SWS)
def test_reference_a_reading_at_the_threshold_halts(sws) -> None:
    ctl = controller("reference", sws)
    ctl.step(BELOW)  # the run's first reading only fills the window and never halts
    for k in range(4 * sws):
        d = ctl.step(HALT)
        assert d.halted and not d.move, k
        assert d.indication is None
    below = ctl.step(HALT - EPS)
    assert not below.halted and below.move


@pytest.mark.parametrize("sws", SWS)
def test_prototype_a_window_value_at_the_threshold_does_not_stop(sws) -> None:
    """Readings above the threshold do not stop the robot when their window's value is not
    above it (sws > 1: one reading is above, the mean is exactly the threshold)."""
    ctl = controller("prototype", sws)
    readings = windows([HALT] * 6, sws)
    assert sws == 1 or max(readings) > HALT
    decisions = feed(ctl, readings)
    assert not any(d.halted for d in decisions)
    assert all(d.move for d in decisions)


@pytest.mark.parametrize("sws", SWS)
def test_prototype_a_window_value_above_the_threshold_stops(sws) -> None:
    ctl = controller("prototype", sws)
    decisions = feed(ctl, [HALT + EPS] * sws)
    # the stop starts with the reading that completes the window (its value is above)
    assert [d.halted for d in decisions] == [False] * (sws - 1) + [True]
    assert not decisions[-1].move
    # and holds until the next window value, which is at the threshold: released
    decisions = feed(ctl, [HALT] * sws)
    assert [d.halted for d in decisions] == [True] * (sws - 1) + [False]
    assert decisions[-1].move


@pytest.mark.parametrize("sws", [1, 3])
@pytest.mark.parametrize(
    ("variant", "halts_at_threshold"),
    [("algorithm1", False), ("reference", True), ("prototype", False)],
)
def test_the_variants_differ_exactly_at_the_threshold(variant, halts_at_threshold, sws) -> None:
    """docs/simulator.md: algorithm1 RSSI > threshold, reference RSSI >= threshold; the
    prototype stops on window value > threshold."""
    ctl = controller(variant, sws)
    feed(ctl, [BELOW] * (2 * sws))  # past the reference variant's first reading
    decisions = feed(ctl, [HALT] * sws)
    assert decisions[-1].halted is halts_at_threshold
