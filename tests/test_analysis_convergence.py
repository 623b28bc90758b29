"""Convergence analysis (section 4.4): SymPy thresholds vs. direct numeric inequalities."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hotcold.analysis.convergence import check_lemmas, printed_phi, thresholds_at
from hotcold.errors import ConfigError


def distances(phi: float, s: float, t: float, r: float) -> tuple[float, float, float]:
    """|CP|, |DP|, |EP| in the frame of Lemma 2: C at the origin, P = (-t, r)."""
    p = math.radians(phi)
    dx, dy = s * math.cos(p), s * math.sin(p)
    ex, ey = dx + s * math.cos(2 * p), dy + s * math.sin(2 * p)
    return (
        math.hypot(-t, r),
        math.hypot(-t - dx, r - dy),
        math.hypot(-t - ex, r - ey),
    )


def test_thresholds_separate_the_inequalities_on_random_points() -> None:
    rng = np.random.default_rng(1)
    for _ in range(40):
        phi = float(rng.uniform(91, 179))
        thr = thresholds_at(phi)
        for _ in range(10):
            s = float(rng.uniform(0.2, 4))
            t = float(rng.uniform(-5, 5))
            for name, (lhs, rhs) in {"r1": (0, 1), "r2": (1, 2), "r3": (0, 2)}.items():
                a, b = thr.coef[name]
                edge = a * s + b * t
                for delta in (1e-3, 0.5, 3.0):
                    for r in (edge + delta, edge - delta):
                        dist = distances(phi, s, t, r)
                        closer = dist[rhs] < dist[lhs]  # eq. 13-15: the later point is closer
                        above = r > edge
                        want = above if thr.relation[name] == ">" else not above
                        assert closer == want, (name, phi, s, t, r)


def test_paper_closed_forms() -> None:
    rng = np.random.default_rng(2)
    for phi in rng.uniform(121, 179, 20):
        p = math.radians(phi)
        thr = thresholds_at(float(phi))
        s, t = 1.7, 2.3
        r1 = 0.5 * s / math.sin(p) + t / math.tan(p)
        r2 = (4 * s * math.cos(p / 2) ** 2 + 2 * t * math.cos(2 * p) - s) / (2 * math.sin(2 * p))
        r3 = (2 * s * math.cos(p / 2) ** 2 + t * (math.cos(p) + math.cos(2 * p))) / (
            math.sin(p) + math.sin(2 * p)
        )
        for name, want in (("r1", r1), ("r2", r2), ("r3", r3)):
            a, b = thr.coef[name]
            assert a * s + b * t == pytest.approx(want, rel=1e-9, abs=1e-12)


def test_values_at_137_and_printed_discrepancy() -> None:
    thr = thresholds_at(137.0)
    assert thr.coef["r1"] == pytest.approx((0.7331, -1.0724), abs=1e-4)
    assert thr.coef["r2"] == pytest.approx((0.2319, -0.0699), abs=1e-4)
    assert thr.coef["r3"] == pytest.approx((-0.8513, 2.0965), abs=1e-4)
    assert thr.relation == {"r1": ">", "r2": "<", "r3": "<"}
    assert thr.r1_below_r2 and thr.r1_below_r3 and thr.lemma2_holds
    # r2 - r1 = (s - 2t) / (2 sin 2phi): zero exactly at t = s/2
    a, b = thr.r2_minus_r1
    assert a + b / 2 == pytest.approx(0.0, abs=1e-12) and b > 0
    # the printed 0.7304s - 1.0649t, 0.2294s - 0.0629t, 2.1251t - 0.8646s are phi = 136.8
    fitted = printed_phi()
    assert len(fitted) == 6
    for v in fitted.values():
        assert v == pytest.approx(136.8, abs=0.01)
    printed = thresholds_at(136.8)
    assert printed.coef["r1"] == pytest.approx((0.7304, -1.0649), abs=1e-4)
    assert printed.coef["r2"] == pytest.approx((0.2294, -0.0629), abs=1e-4)
    assert printed.coef["r3"] == pytest.approx((-0.8646, 2.1251), abs=1e-4)


def test_lemma_conclusion_fails_below_120() -> None:
    thr = thresholds_at(100.0)
    assert thr.relation["r3"] == ">"  # sin(phi) + sin(2 phi) > 0 below 120 degrees
    assert not thr.lemma2_holds


def test_simulated_check_has_no_violations_at_137() -> None:
    chk = check_lemmas(137.0, cases=20_000, walks=50, walk_steps=200, seed=3)
    assert chk.lemma1_cases > 1000 and chk.lemma2_cases > 1000
    assert chk.lemma2_first_rotation > 0 and chk.lemma2_second_rotation > 0
    assert chk.violations == 0


def test_simulated_check_finds_violations_where_lemma_fails() -> None:
    # at 60 degrees two rotations do not always bring the robot closer: the check must see it
    chk = check_lemmas(60.0, cases=20_000, walks=0, seed=3)
    assert chk.lemma2_violations > 0
    assert chk.lemma1_violations == 0  # Lemma 1 does not depend on phi


@pytest.mark.parametrize("phi", [0.0, 360.0, float("nan"), -1.0])
def test_bad_phi(phi: float) -> None:
    with pytest.raises(ConfigError):
        thresholds_at(phi)
