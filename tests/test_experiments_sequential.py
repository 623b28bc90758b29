"""The multiple-look rule and the equivalence test, against plain references and on null data."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from hotcold.experiments.sequential import (
    ALPHA,
    check_budget,
    equivalent,
    look_level,
    looks,
    sequential_verdict,
    t_interval,
    tost_p,
)


def reference_tost(v: np.ndarray, delta: float) -> float:
    """TOST by two scipy one-sample t-tests: H0 mean ≤ −δ and H0 mean ≥ +δ."""
    lower = stats.ttest_1samp(v, -delta, alternative="greater").pvalue
    upper = stats.ttest_1samp(v, delta, alternative="less").pvalue
    return float(max(lower, upper))


@pytest.mark.parametrize(
    ("mean", "sd", "n", "delta"),
    [(0.1, 1.0, 30, 0.5), (0.45, 0.3, 12, 0.5), (-2.0, 1.0, 8, 0.5), (0.0, 5.0, 400, 1.0)],
)
def test_tost_is_two_scipy_one_sided_tests(mean, sd, n, delta) -> None:
    v = np.random.default_rng(3).normal(mean, sd, n)
    assert tost_p(v, delta) == pytest.approx(reference_tost(v, delta), rel=1e-9, abs=1e-12)


def test_tost_known_cases() -> None:
    tight = np.array([0.1, -0.1, 0.05, -0.05, 0.0, 0.02])
    assert equivalent(tight, 0.5, 0.05) and not equivalent(tight + 1.0, 0.5, 0.05)
    assert tost_p(np.array([1.0]), 0.5) == 1.0  # one value: no evidence
    assert tost_p(np.array([0.2, 0.2, np.nan]), 0.5) == 0.0  # no spread, inside the margin
    assert tost_p(np.array([0.7, 0.7]), 0.5) == 1.0
    with pytest.raises(ValueError, match="margin"):
        tost_p(tight, 0.0)


def test_looks_double_up_to_the_budget() -> None:
    assert looks(50, 400) == (50, 100, 200, 400)
    assert looks(50, 300) == (50, 100, 200, 300)
    assert looks(5, 5) == (5,)
    assert looks(3, 4) == (3, 4)
    assert look_level(10, 4) == pytest.approx(1 - ALPHA / 40)


@pytest.mark.parametrize("bad", [4, 100_001, 2.5, True])
def test_budget_is_validated(bad) -> None:
    with pytest.raises(ValueError, match="max seeds"):
        check_budget(5, bad)


def test_t_interval_is_the_textbook_one() -> None:
    v = np.array([1.0, 2.0, 4.0, 7.0])
    mean, lo, hi, n = t_interval(v, 0.9)
    half = stats.t.ppf(0.95, 3) * v.std(ddof=1) / 2.0
    assert (mean, n) == (3.5, 4) and (lo, hi) == pytest.approx((3.5 - half, 3.5 + half))


def _stream(rng: np.random.Generator, mean: float, budget: int):
    values = rng.normal(mean, 1.0, budget)
    return lambda n: values[:n]


def test_sequential_rule_keeps_its_error_on_null_data() -> None:
    """True mean exactly 0 against the claim "below 0": any verdict but "not resolved"
    needs an interval that misses the true value, which the rule allows with probability at
    most α over all four looks; looking four times at 95 % each does not keep it."""
    rng = np.random.default_rng(11)
    seed_looks = looks(10, 80)
    reps = 3000
    decided = naive = 0
    for _ in range(reps):
        draw = _stream(rng, 0.0, 80)
        verdict, _ = sequential_verdict(draw, seed_looks, (-np.inf, 0.0))
        decided += verdict != "not resolved"
        # the same data, each look at 95 % on its own
        naive += any(
            not (lo <= 0.0 <= hi) for lo, hi in (t_interval(draw(n), 0.95)[1:3] for n in seed_looks)
        )
    rate = decided / reps
    assert rate <= ALPHA  # the bound (its Monte Carlo error is about 0.003 here)
    assert naive / reps > ALPHA  # without the rule the error grows with the looks


def test_sequential_rule_decides_a_real_effect() -> None:
    """A real effect is decided, at an early look when it is large."""
    rng = np.random.default_rng(5)
    seed_looks = looks(10, 160)
    verdict, n = sequential_verdict(_stream(rng, -2.0, 160), seed_looks, (-np.inf, 0.0))
    assert verdict == "holds" and n == 10
    verdict, n = sequential_verdict(_stream(rng, -0.4, 160), seed_looks, (-np.inf, 0.0))
    assert verdict == "holds" and n > 10
    verdict, _ = sequential_verdict(_stream(rng, 1.0, 160), seed_looks, (-np.inf, 0.0))
    assert verdict == "does not hold"


def test_tost_keeps_its_error_at_the_margin() -> None:
    """A true difference on the margin (δ) is called equivalent with probability ≤ α."""
    rng = np.random.default_rng(2)
    reps, delta = 3000, 0.5
    hits = sum(equivalent(rng.normal(delta, 1.0, 40), delta, ALPHA) for _ in range(reps))
    assert hits / reps <= ALPHA + 0.01  # exact level α at the boundary; Monte Carlo slack
    inside = sum(equivalent(rng.normal(0.0, 1.0, 400), delta, ALPHA) for _ in range(200))
    assert inside / 200 > 0.9  # a true tie is found at enough seeds
