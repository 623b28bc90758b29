"""The claims' statistics over several looks at the seeds: the multiple-look rule and TOST.

A claim that is not resolved at the first look gets more seeds, in the cells that decide it,
and is looked at again. The looks are fixed before any data is seen, by the first seed count
and the budget alone (:func:`looks`: N, 2N, 4N, ... up to the budget), so their number L is
known in advance. Every interval of a claim of k comparisons, at every look, is a two-sided
Student-t interval at level 1 − α/(k·L) (:func:`look_level`): by Bonferroni over the k
comparisons and the L looks, with probability at least 1 − α every interval the claim ever
shows covers its true value, and then the verdict, at whichever look it was reached, is
right. Stopping at the first look that decides cannot inflate the error, since the bound
holds for all looks together.

A tie cannot be decided by more seeds; it is tested for *equivalence* instead: two one-sided
t-tests (TOST) of the paired differences against the margin ±δ (:func:`tost_p`); the
difference is equivalent to zero within ±δ when the larger one-sided p-value is below the
comparison's share α/(k·L) of the error.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

__all__ = [
    "ALPHA",
    "binomial_interval",
    "check_budget",
    "equivalent",
    "indistinguishable_from_best",
    "least_plausible_p",
    "look_level",
    "looks",
    "sequential_verdict",
    "t_interval",
    "tost_p",
]

#: the error every claim's verdict is allowed over all its looks together
ALPHA = 0.05


def check_budget(first: int, budget: int) -> int:
    """``budget`` if it is a seed count of at least ``first`` (and at most 100,000)."""
    if isinstance(budget, bool) or not isinstance(budget, int):
        raise ValueError(f"max seeds: {budget!r} is not a whole number")
    if budget < first:
        raise ValueError(
            f"max seeds: {budget} is below the first look's {first} seeds; give at least {first}"
        )
    if budget > 100_000:
        raise ValueError(f"max seeds: {budget} is above the limit of 100000")
    return budget


def looks(first: int, budget: int) -> tuple[int, ...]:
    """The seed counts at which the claims are looked at: ``first``, doubling, and the
    budget last (``looks(50, 400) == (50, 100, 200, 400)``; ``looks(50, 300)`` ends
    ``200, 300``). Fixed by the two numbers alone, before any data is seen."""
    if first < 1:
        raise ValueError(f"first look: {first} seeds; need at least 1")
    check_budget(first, budget)
    out = [first]
    while out[-1] < budget:
        out.append(min(2 * out[-1], budget))
    return tuple(out)


def look_level(k: int, n_looks: int, alpha: float = ALPHA) -> float:
    """Two-sided level of each interval of a claim of ``k`` comparisons looked at
    ``n_looks`` times: 1 − α/(k·L)."""
    if k < 1 or n_looks < 1:
        raise ValueError("a claim needs at least one comparison and one look")
    return 1.0 - alpha / (k * n_looks)


def t_interval(values: np.ndarray, level: float) -> tuple[float, float, float, int]:
    """Mean and two-sided Student-t interval of ``values`` (NaN dropped): ``(mean, lo, hi,
    n)``; below two values the interval is unbounded, with zero spread it is the point.
    (The t quantile is ``scipy.special.stdtrit``, what ``scipy.stats.t.ppf`` computes,
    without importing ``scipy.stats``.)"""
    from scipy import special

    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    n = int(v.size)
    if n == 0:
        return float("nan"), -math.inf, math.inf, 0
    mean = float(v.mean())
    if n < 2:
        return mean, -math.inf, math.inf, n
    half = float(special.stdtrit(n - 1, 0.5 + level / 2)) * float(v.std(ddof=1)) / math.sqrt(n)
    return mean, mean - half, mean + half, n


def tost_p(values: np.ndarray, delta: float) -> float:
    """p-value of the two one-sided t-tests of H0: |mean| ≥ δ against H1: |mean| < δ
    (NaN dropped): the larger of P(T ≥ t₁) for t₁ = (x̄ + δ)/se and P(T ≤ t₂) for
    t₂ = (x̄ − δ)/se, T Student with n − 1 degrees of freedom. 1 below two values; with zero
    spread 0 if |x̄| < δ, else 1. (``scipy.special.stdtr`` is the t distribution function
    ``scipy.stats.t`` evaluates.)"""
    from scipy import special

    if not delta > 0:
        raise ValueError(f"equivalence margin: {delta!r} must be above 0")
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    n = int(v.size)
    if n < 2:
        return 1.0
    mean = float(v.mean())
    se = float(v.std(ddof=1)) / math.sqrt(n)
    if se == 0.0:
        return 0.0 if abs(mean) < delta else 1.0
    p_lower = float(special.stdtr(n - 1, -(mean + delta) / se))  # H0: mean ≤ −δ
    p_upper = float(special.stdtr(n - 1, (mean - delta) / se))  # H0: mean ≥ +δ
    return max(p_lower, p_upper)


def equivalent(values: np.ndarray, delta: float, alpha: float) -> bool:
    """The mean of ``values`` is within ±δ of zero by TOST at level ``alpha``."""
    return tost_p(values, delta) < alpha


def sequential_verdict(
    draw: Callable[[int], np.ndarray],
    seed_looks: Sequence[int],
    region: tuple[float, float],
    k: int = 1,
    alpha: float = ALPHA,
) -> tuple[str, int]:
    """One comparison under the multiple-look rule: at each look, the first ``n`` values of
    ``draw(n)`` (a stream: the first n of a longer draw are the same values) give the
    interval at :func:`look_level`; stop at the first look whose interval lies wholly in the
    region (``"holds"``) or wholly outside it (``"does not hold"``); else ``"not resolved"``
    at the last look. Returns the verdict and the seeds it used."""
    level = look_level(k, len(seed_looks), alpha)
    a, b = region
    n = seed_looks[0]
    for n in seed_looks:
        _, lo, hi, _ = t_interval(draw(n), level)
        if a < lo and hi < b:
            return "holds", n
        if hi <= a or lo >= b:
            return "does not hold", n
    return "not resolved", n


def binomial_interval(successes: int, n: int, level: float) -> tuple[float, float, float]:
    """The share ``successes / n`` and its exact two-sided (Clopper–Pearson) interval at
    ``level``: ``(share, lo, hi)``; with no trials the interval is [0, 1] around NaN."""
    from scipy import special

    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"binomial interval: {successes} successes of {n} trials")
    if n == 0:
        return float("nan"), 0.0, 1.0
    a = (1.0 - level) / 2
    lo = 0.0 if successes == 0 else float(special.betaincinv(successes, n - successes + 1, a))
    hi = 1.0 if successes == n else float(special.betaincinv(successes + 1, n - successes, 1 - a))
    return successes / n, lo, hi


def least_plausible_p(k: int, n: int, alpha: float = ALPHA) -> float:
    """The smallest success probability p under which ``k`` or more successes in ``n``
    trials have probability at least ``alpha``: P(X ≥ k | n, p) = I_p(k, n − k + 1), so
    p = the ``alpha`` quantile of Beta(k, n − k + 1) (0 for k = 0; 4 of 4: alpha^(1/4))."""
    from scipy import special

    if not 0 <= k <= n or n < 1:
        raise ValueError(f"least plausible p: {k} of {n}")
    return 0.0 if k == 0 else float(special.betaincinv(k, n - k + 1, alpha))


def indistinguishable_from_best(per_seed: dict, lower_is_better: bool, level: float) -> list:
    """The settings (keys of ``per_seed``: per-seed values of one KPI, a pandas Series
    indexed by seed each) not significantly worse than the observed best: the best (by
    mean) and every other whose paired per-seed difference from it (over the seeds both
    have; runs of one seed share their random numbers) has a Student-t interval at ``level``
    reaching the best's side of zero. In the order of ``per_seed``."""
    import pandas as pd

    sign = 1.0 if lower_is_better else -1.0
    means = {k: float(np.nanmean(np.asarray(v, dtype=float))) for k, v in per_seed.items()}
    best = min(means, key=lambda k: sign * means[k])
    b = pd.Series(per_seed[best])
    out = []
    for k, v in per_seed.items():
        if k == best:
            out.append(k)
            continue
        a = pd.Series(v)
        idx = a.index.intersection(b.index)
        d = sign * (a.loc[idx].to_numpy(dtype=float) - b.loc[idx].to_numpy(dtype=float))
        _, lo, _, _ = t_interval(d, level)
        if lo <= 0:  # not significantly worse than the best
            out.append(k)
    return out
