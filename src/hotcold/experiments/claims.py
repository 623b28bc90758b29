"""The paper's claims about its simulation figures, tested on the sweep's per-seed results.

Every claim is evaluated from the sweep table, never hard-coded. Runs with the same seed share
their random numbers across policies and settings (common random numbers: the same target path
and the same fading), so a claim "A beats B" is tested on the *paired* per-seed differences
A − B, with a Student-t confidence interval over the seeds (:func:`paired_interval`).

A claim is made of one or more comparisons, each an interval against a region (the values the
claim says the true quantity lies in: below 0, above 0, within a tolerance). One comparison is
*holds* when its whole interval lies in the region, *does not hold* when the whole interval
lies outside, *not resolved* otherwise. The comparisons are combined with three-valued logic
(:func:`all_of`, :func:`any_of`, :func:`at_least`). The intervals of one claim are
simultaneous: with k comparisons each is a 1 − 0.05/k interval (Bonferroni), so with
probability at least 95 % every interval of the claim covers its true value, and then the
verdict, whichever it is, is right. "Not resolved at N seeds" is the honest answer where the
seeds cannot tell.

Claims about an argmin ("the best SWS is 3", "the best SWS lies in 3–7") compare every
candidate a in the named set A with every setting b outside it: the claim holds if some a is
significantly better than every b; it does not hold if every a is significantly worse than
some b; otherwise it is not resolved. The report also names the *plausible best* settings:
those not significantly worse than the observed best.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
import pandas as pd

from hotcold.experiments.figures import (
    DEFAULT_PHI,
    EKF_SIGMAS,
    EKF_SWS,
    KALMAN_RS,
    SIGMAS,
    SPEED_SIGMA,
    SPEEDS,
    SWS_ALL,
    SWS_COMPARE,
    default_rows,
)

__all__ = [
    "CLAIMS",
    "LEVEL",
    "Claim",
    "ClaimSpec",
    "Comparison",
    "Verdict",
    "all_of",
    "any_of",
    "at_least",
    "comparisons_table",
    "evaluate_claims",
    "paired_interval",
    "verdict_counts",
]

#: confidence level of every claim's (simultaneous) intervals
LEVEL = 0.95
CONTROL_NOMINAL_M = 30.0
CONTROL_TOLERANCE_M = 3.0
EKF_TOLERANCE_PP = 5.0
INF = math.inf


class Verdict(Enum):
    HOLDS = "holds"
    FAILS = "does not hold"
    UNRESOLVED = "not resolved"


_PLURAL = {Verdict.HOLDS: "hold", Verdict.FAILS: "do not hold"}  # 1 holds, 2 hold


def _predicate(v: Verdict) -> str:
    """The verdict as the verb of a sentence: "holds", "does not hold", "is not resolved"."""
    return "is not resolved" if v is Verdict.UNRESOLVED else v.value


def verdict_counts(verdicts: Sequence[Verdict | None]) -> str:
    """How many claims got each verdict, in the order holds, does not hold, not resolved,
    not evaluated (``None``): for example ``"2 hold, 1 does not hold, 3 not resolved"``."""
    parts = []
    for v in [*Verdict, None]:
        n = sum(1 for x in verdicts if x is v)
        if n:
            word = "not evaluated" if v is None else v.value if n == 1 else _PLURAL.get(v, v.value)
            parts.append(f"{n} {word}")
    return ", ".join(parts)


def all_of(vs: Sequence[Verdict]) -> Verdict:
    """Three-valued AND: holds if all hold, does not hold if any does not."""
    if any(v is Verdict.FAILS for v in vs):
        return Verdict.FAILS
    return Verdict.HOLDS if all(v is Verdict.HOLDS for v in vs) else Verdict.UNRESOLVED


def any_of(vs: Sequence[Verdict]) -> Verdict:
    """Three-valued OR: holds if any holds, does not hold if all do not."""
    if any(v is Verdict.HOLDS for v in vs):
        return Verdict.HOLDS
    return Verdict.FAILS if all(v is Verdict.FAILS for v in vs) else Verdict.UNRESOLVED


def at_least(m: int, vs: Sequence[Verdict]) -> Verdict:
    """Holds if at least ``m`` hold; does not hold if more than ``len(vs) - m`` do not."""
    if sum(v is Verdict.HOLDS for v in vs) >= m:
        return Verdict.HOLDS
    if sum(v is Verdict.FAILS for v in vs) > len(vs) - m:
        return Verdict.FAILS
    return Verdict.UNRESOLVED


def paired_interval(values: np.ndarray, level: float = LEVEL) -> tuple[float, float, float, int]:
    """Mean and two-sided Student-t interval of ``values`` (per-seed values or paired
    differences; NaN dropped): ``(mean, lo, hi, n)``; below two values the interval is
    unbounded, with zero spread it is the point."""
    from scipy import stats

    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    n = int(v.size)
    if n == 0:
        return float("nan"), -INF, INF, 0
    mean = float(v.mean())
    if n < 2:
        return mean, -INF, INF, n
    half = float(stats.t.ppf(0.5 + level / 2, n - 1)) * float(v.std(ddof=1)) / math.sqrt(n)
    return mean, mean - half, mean + half, n


@dataclass(frozen=True)
class Comparison:
    """One interval of a claim against the region the claim puts its true value in."""

    label: str
    unit: str
    mean: float
    lo: float
    hi: float
    n: int
    region: tuple[float, float]  # open interval (a, b) the claim says the value lies in

    @property
    def verdict(self) -> Verdict:
        a, b = self.region
        if a < self.lo and self.hi < b:
            return Verdict.HOLDS
        if self.hi <= a or self.lo >= b:
            return Verdict.FAILS
        return Verdict.UNRESOLVED

    @property
    def margin(self) -> float:
        """How far the interval is inside (> 0) or outside (< 0) the region."""
        a, b = self.region
        if self.verdict is Verdict.FAILS:
            return -max(a - self.hi, self.lo - b)
        return min(self.lo - a, b - self.hi)

    def text(self) -> str:
        u = f" {self.unit}" if self.unit else ""
        if not math.isfinite(self.lo):
            return f"{self.label}: {_num(self.mean)}{u} (one seed: no interval)"
        return f"{self.label}: {_num(self.mean)}{u} [{_num(self.lo)}, {_num(self.hi)}]"


def _num(v: float) -> str:
    if not math.isfinite(v):
        return "–"
    a = abs(v)
    s = f"{v:.0f}" if a >= 100 else f"{v:.1f}" if a >= 10 else f"{v:.2f}"
    return s.replace("-", "−")


@dataclass(frozen=True)
class _Ask:
    """A comparison to be made: per-seed values, label, unit and the claim's region."""

    label: str
    values: np.ndarray
    region: tuple[float, float]
    unit: str


@dataclass(frozen=True)
class ClaimSpec:
    """A claim of the paper: where it is drawn, its words, the criterion and its test."""

    id: str
    figure: str
    paper: str
    criterion: str
    #: one preset's rows -> (comparisons to make, verdict from their verdicts, prose)
    test: Callable[[pd.DataFrame], tuple[list[_Ask], Callable, Callable]]


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and its test on one preset's measurement."""

    id: str
    figure: str
    paper: str
    criterion: str
    verdict: Verdict | None  # None: could not be evaluated (data missing)
    seeds: int
    measured: str  # the measured quantities with their intervals, in words
    key: str = ""  # the comparison that decides the verdict, in short
    comparisons: tuple[Comparison, ...] = field(default_factory=tuple)
    preset: str = ""

    @property
    def holds(self) -> bool | None:
        """True: holds; False: does not hold; None: not resolved or not evaluated."""
        return {Verdict.HOLDS: True, Verdict.FAILS: False}.get(self.verdict)  # type: ignore[arg-type]

    @property
    def verdict_text(self) -> str:
        if self.verdict is None:
            return "not evaluated"
        if self.verdict is Verdict.UNRESOLVED:
            return f"not resolved at {self.seeds} seed{'s' if self.seeds != 1 else ''}"
        return self.verdict.value


# --- per-seed values from the sweep table -------------------------------------------------


class _Rows:
    """One preset's rows, split by policy once, with the selections cached."""

    def __init__(self, t: pd.DataFrame):
        self.frame = t
        self.by_policy = {p: g for p, g in t.groupby("policy")} if "policy" in t else {}
        self._cache: dict = {}

    def __getitem__(self, col: str) -> pd.Series:
        return self.frame[col]

    def __contains__(self, col: str) -> bool:
        return col in self.frame

    def __len__(self) -> int:
        return len(self.frame)

    def select(self, **eq: object) -> pd.DataFrame:
        key = tuple(sorted((k, repr(v)) for k, v in eq.items()))
        if key not in self._cache:
            policy = eq.pop("policy", None)
            base = self.by_policy.get(policy, self.frame.iloc[:0]) if policy else self.frame
            self._cache[key] = default_rows(base, **eq)
        return self._cache[key]


def _rows(t: pd.DataFrame | _Rows, **eq: object) -> pd.DataFrame:
    return t.select(**eq) if isinstance(t, _Rows) else default_rows(t, **eq)


def _per_seed(t: pd.DataFrame, kpi: str, **eq: object) -> pd.Series:
    """Per-seed values of ``kpi`` of the one setting ``eq`` selects (φ and speed default)."""
    rows = _rows(t, **eq)
    if rows.empty:
        raise KeyError(f"no runs for {eq}")
    if rows["seed"].duplicated().any():
        raise ValueError(f"{eq} selects more than one setting")
    return rows.set_index("seed")[kpi].astype(float).sort_index()


def _diff(a: pd.Series, b: pd.Series) -> np.ndarray:
    both = pd.concat([a, b], axis=1, join="inner")
    return (both.iloc[:, 0] - both.iloc[:, 1]).to_numpy()


def _hc(t: pd.DataFrame, kpi: str, sws: int, sigma: float, **eq: object) -> pd.Series:
    return _per_seed(t, kpi, policy="hotcold", estimator="mean", sws=sws, sigma_db=sigma, **eq)


def _base(t: pd.DataFrame, kpi: str, policy: str, sigma: float, **eq: object) -> pd.Series:
    return _per_seed(t, kpi, policy=policy, sigma_db=sigma, **eq)


def _sigma_avg(t: pd.DataFrame, kpi: str, sws: int) -> pd.Series:
    """Per seed, the mean over σ of ``kpi`` at one SWS (what the diff figures rank)."""
    sig = [s for s in SIGMAS if (np.isclose(t["sigma_db"].astype(float), s)).any()]
    if not sig:
        raise KeyError("no σ")
    return pd.concat([_hc(t, kpi, sws, s) for s in sig], axis=1, join="inner").mean(axis=1)


BELOW, ABOVE = (-INF, 0.0), (0.0, INF)


# --- claims about an argmin ---------------------------------------------------------------


def _argmin_test(
    values: dict[int, pd.Series], named: Sequence[int], lower_better: bool, unit: str, what: str
) -> tuple[list[_Ask], Callable, Callable]:
    """Best of ``values`` lies in ``named``: every named a against every other b."""
    inside = [w for w in values if w in named]
    outside = [w for w in values if w not in named]
    if not inside or not outside:
        raise KeyError("the argmin claim needs settings inside and outside the named set")
    sign = 1.0 if lower_better else -1.0
    asks = [
        _Ask(
            f"SWS {a} − SWS {b}",
            _diff(values[a], values[b]),
            BELOW if lower_better else ABOVE,
            unit,
        )
        for a in inside
        for b in outside
    ]
    n_out = len(outside)

    def verdict(vs: list[Verdict]) -> Verdict:
        return any_of([all_of(vs[i * n_out : (i + 1) * n_out]) for i in range(len(inside))])

    def prose(cs: list[Comparison]) -> tuple[str, str]:
        means = {w: float(v.mean()) for w, v in values.items()}
        best = min(means, key=lambda w: sign * means[w])
        a = min(inside, key=lambda w: sign * means[w])
        b = min(outside, key=lambda w: sign * means[w])
        pair = next(c for c in cs if c.label == f"SWS {a} − SWS {b}")
        plausible = _plausible_best(values, lower_better, len(cs))
        if len(named) > 1:
            pick = f"best of {min(named)}–{max(named)}: SWS {a}, best of the rest: SWS {b}"
        else:
            pick = f"best of the rest: SWS {b}"
        text = (
            f"Observed best SWS {best} ({what} {_num(means[best])} {unit}); {pick}; "
            f"{pair.text()}; plausible best (not significantly worse than SWS {best}): "
            f"{', '.join(f'SWS {w}' for w in plausible)}"
        )
        return text, pair.text()

    return asks, verdict, prose


def _plausible_best(values: dict[int, pd.Series], lower_better: bool, k: int) -> list[int]:
    sign = 1.0 if lower_better else -1.0
    best = min(values, key=lambda w: sign * float(values[w].mean()))
    level = 1 - (1 - LEVEL) / max(1, k)
    out = []
    for w, v in values.items():
        if w == best:
            out.append(w)
            continue
        _, lo, hi, _ = paired_interval(sign * _diff(v, values[best]), level)
        if lo <= 0:  # not significantly worse than the best
            out.append(w)
    return out


def _best_sws(kpi: str, named: tuple[int, ...], unit: str, what: str) -> Callable:
    lower = kpi == "avg_distance_m"

    def test(t: pd.DataFrame):
        values = {w: _sigma_avg(t, kpi, w) for w in SWS_ALL if (t["sws"] == w).any()}
        return _argmin_test(values, named, lower, unit, what)

    return test


def _speed_sws3(t: pd.DataFrame):
    fast = max(SPEEDS)
    values = {
        w: _hc(t, "avg_distance_m", w, SPEED_SIGMA, robot_speed_kmh=fast)
        for w in SWS_ALL
        if (t["sws"] == w).any()
    }
    return _argmin_test(values, (3,), True, "m", "average distance")


# --- claims made of comparisons per (σ, setting) -----------------------------------------


def _count(cs: list[Comparison]) -> str:
    h = sum(c.verdict is Verdict.HOLDS for c in cs)
    f = sum(c.verdict is Verdict.FAILS for c in cs)
    return f"Of {len(cs)} comparisons {h} hold, {f} do not, {len(cs) - h - f} are not resolved"


def _decisive(cs: list[Comparison], verdict: Verdict) -> Comparison:
    """The comparison that decides ``verdict``: the narrowest win, the clearest failure."""
    same = [c for c in cs if c.verdict is verdict] or list(cs)
    if verdict is Verdict.HOLDS:
        return min(same, key=lambda c: c.margin)
    if verdict is Verdict.FAILS:
        return min(same, key=lambda c: c.margin)  # most negative margin: clearest failure
    return max(same, key=lambda c: c.hi - c.lo)


def _decisive_any(cs: list[Comparison], verdict: Verdict) -> Comparison:
    """The comparison that decides a "some" group: the clearest win; if all fail, the
    weakest failure; else one not resolved (the widest)."""
    same = [c for c in cs if c.verdict is verdict] or list(cs)
    if verdict is Verdict.UNRESOLVED:
        return max(same, key=lambda c: c.hi - c.lo)
    return max(same, key=lambda c: c.margin)


def _all_prose(verdict_fn: Callable) -> Callable:
    def prose(cs: list[Comparison]) -> tuple[str, str]:
        v = verdict_fn([c.verdict for c in cs])
        key = _decisive(cs, v).text()
        return f"{_count(cs)}; decisive: {key}", key

    return prose


def _beats_tri(kpi: str, region: tuple[float, float], unit: str) -> Callable:
    def test(t: pd.DataFrame):
        asks = []
        for s in (1.0, 2.0, 3.0, 4.0):
            tri = _base(t, kpi, "trilateration", s)
            for w in SWS_COMPARE:
                d = _diff(_hc(t, kpi, w, s), tri)
                asks.append(_Ask(f"SWS {w} − trilateration at σ = {s:g} dB", d, region, unit))
        return asks, all_of, _all_prose(all_of)

    return test


def _tri_only_sigma0(t: pd.DataFrame):
    kpi = "avg_distance_m"
    sig = [s for s in SIGMAS if (np.isclose(t["sigma_db"].astype(float), s)).any()]
    if 0.0 not in sig:
        raise KeyError("σ = 0 not measured")
    asks, groups = [], []
    for s in sig:
        tri = _base(t, kpi, "trilateration", s)
        start = len(asks)
        for w in SWS_COMPARE:
            d = _diff(tri, _hc(t, kpi, w, s))
            # at σ = 0 the claim is that trilateration is below every SWS; elsewhere that
            # some SWS is below trilateration
            asks.append(
                _Ask(f"trilateration − SWS {w} at σ = {s:g} dB", d, BELOW if s == 0 else ABOVE, "m")
            )
        groups.append((s, start, len(asks)))

    def verdict(vs: list[Verdict]) -> Verdict:
        return all_of([(all_of if s == 0 else any_of)(vs[a:b]) for s, a, b in groups])

    def prose(cs: list[Comparison]) -> tuple[str, str]:
        parts, keys = [], []
        for s, a, b in groups:
            g = cs[a:b]
            v = (all_of if s == 0 else any_of)([c.verdict for c in g])
            if s == 0:
                c = _decisive(g, v)
                parts.append(
                    f"At σ = 0 dB trilateration below every SWS 3–7 {_predicate(v)} ({c.text()})"
                )
            else:
                c = _decisive_any(g, v)
                parts.append(
                    f"at σ = {s:g} dB some SWS below trilateration {_predicate(v)} ({c.text()})"
                )
            keys.append((v, c))
        overall = verdict([c.verdict for c in cs])
        key = next((c for v, c in keys if v is overall), keys[0][1])
        return "; ".join(parts), key.text()

    return asks, verdict, prose


def _worse_than_static(t: pd.DataFrame):
    kpi = "avg_distance_m"
    asks = []
    for s in (5.0, 6.0):
        ctrl = _base(t, kpi, "static", s)
        for w in SWS_COMPARE:
            d = _diff(_hc(t, kpi, w, s), ctrl)
            asks.append(_Ask(f"SWS {w} − control at σ = {s:g} dB", d, ABOVE, "m"))
        d = _diff(_base(t, kpi, "trilateration", s), ctrl)
        asks.append(_Ask(f"trilateration − control at σ = {s:g} dB", d, ABOVE, "m"))
    return asks, all_of, _all_prose(all_of)


def _control_30(t: pd.DataFrame):
    sig = [s for s in SIGMAS if (np.isclose(t["sigma_db"].astype(float), s)).any()]
    per_seed = pd.concat(
        [_base(t, "avg_distance_m", "static", s) for s in sig], axis=1, join="inner"
    ).mean(axis=1)
    region = (CONTROL_NOMINAL_M - CONTROL_TOLERANCE_M, CONTROL_NOMINAL_M + CONTROL_TOLERANCE_M)
    asks = [_Ask("control's average distance (mean over σ)", per_seed.to_numpy(), region, "m")]

    def prose(cs: list[Comparison]) -> tuple[str, str]:
        return cs[0].text()[0].upper() + cs[0].text()[1:], cs[0].text()

    return asks, all_of, prose


def _in_range(t: pd.DataFrame):
    kpi = "cycles_in_range"
    sig = [s for s in SIGMAS if (np.isclose(t["sigma_db"].astype(float), s)).any()]
    asks, groups = [], []
    for s in sig:
        ctrl = _base(t, kpi, "static", s)
        start = len(asks)
        for w in SWS_COMPARE:
            d = _diff(_hc(t, kpi, w, s), ctrl)
            asks.append(
                _Ask(f"SWS {w} − control at σ = {s:g} dB", d, ABOVE if s < 6 else BELOW, "cycles")
            )
        groups.append((s, start, len(asks)))

    def group_verdict(s: float, vs: list[Verdict]) -> Verdict:
        return (any_of if s < 6 else all_of)(vs)

    def verdict(vs: list[Verdict]) -> Verdict:
        return all_of([group_verdict(s, vs[a:b]) for s, a, b in groups])

    def prose(cs: list[Comparison]) -> tuple[str, str]:
        parts, keys = [], []
        for s, a, b in groups:
            g = cs[a:b]
            v = group_verdict(s, [c.verdict for c in g])
            if s < 6:
                c = _decisive_any(g, v)
                parts.append(
                    f"{'At' if not parts else 'at'} σ = {s:g} dB some SWS above the control "
                    f"{_predicate(v)} ({c.text()})"
                )
            else:
                c = _decisive(g, v)
                parts.append(
                    f"at σ = {s:g} dB every SWS below the control {_predicate(v)} ({c.text()})"
                )
            keys.append((v, c))
        overall = verdict([c.verdict for c in cs])
        key = next((c for v, c in keys if v is overall), keys[0][1])
        return "; ".join(parts), key.text()

    return asks, verdict, prose


def _pct_per_seed(t: pd.DataFrame, **eq: object) -> pd.Series:
    rows = _rows(t, policy="hotcold", sws=EKF_SWS, **eq)
    if rows.empty:
        raise KeyError(f"no runs for {eq}")
    d = rows.set_index("seed")
    dec = d["decisions"].astype(float)
    return (100.0 * d["correct_decisions"].astype(float) / dec.where(dec > 0)).sort_index()


def _ekf(t: pd.DataFrame):
    asks = []
    tol = (-EKF_TOLERANCE_PP, EKF_TOLERANCE_PP)
    for s in EKF_SIGMAS:
        mean = _pct_per_seed(t, sigma_db=s, estimator="mean")
        for r in KALMAN_RS:
            ekf = _pct_per_seed(t, sigma_db=s, estimator="kalman", kalman_r=r)
            asks.append(
                _Ask(f"EKF (R = {r:g}) − mean at σ = {s:g} dB", _diff(ekf, mean), tol, "pp")
            )
    need = math.ceil(len(asks) / 2)

    def verdict(vs: list[Verdict]) -> Verdict:
        return at_least(need, vs)

    def prose(cs: list[Comparison]) -> tuple[str, str]:
        h = sum(c.verdict is Verdict.HOLDS for c in cs)
        f = sum(c.verdict is Verdict.FAILS for c in cs)
        per = []
        for s in EKF_SIGMAS:
            g = [c for c in cs if c.label.endswith(f"σ = {s:g} dB")]
            best = max(g, key=lambda c: c.mean)
            within = sum(c.verdict is Verdict.HOLDS for c in g)
            per.append(f"σ = {s:g} dB: {within}/{len(g)} within; the EKF's best R: {best.text()}")
        key = (
            f"{h}/{len(cs)} (σ, R) points within ±{EKF_TOLERANCE_PP:g} pp, {f} outside "
            f"(need {need})"
        )
        return f"{key}, {len(cs) - h - f} not resolved; " + "; ".join(per), key

    return asks, verdict, prose


#: every claim of section 5.1, in report order
CLAIMS: tuple[ClaimSpec, ...] = (
    ClaimSpec(
        "sws-distance",
        "diff_avg_distance",
        "SWS 3–7 give the smallest differences from the minimum average distance",
        "the SWS with the lowest σ-averaged average distance is one of 3–7",
        _best_sws("avg_distance_m", (3, 4, 5, 6, 7), "m", "σ-averaged distance"),
    ),
    ClaimSpec(
        "sws-range",
        "diff_cycles_in_range",
        "SWS 4–7 keep the robot in range longest",
        "the SWS with the most σ-averaged cycles in range is one of 4–7",
        _best_sws("cycles_in_range", (4, 5, 6, 7), "cycles", "σ-averaged cycles in range"),
    ),
    ClaimSpec(
        "sws-halt",
        "diff_cycles_in_halt",
        "SWS 3–6 reach halt distance most often",
        "the SWS with the most σ-averaged cycles in halt is one of 3–6",
        _best_sws("cycles_in_halt", (3, 4, 5, 6), "cycles", "σ-averaged cycles in halt"),
    ),
    ClaimSpec(
        "beats-tri-distance",
        "avg_distance_vs_sigma",
        "Hot-Cold beats trilateration in average distance for 0 < σ < 5",
        "every SWS 3–7 below trilateration at σ = 1–4 dB",
        _beats_tri("avg_distance_m", BELOW, "m"),
    ),
    ClaimSpec(
        "tri-only-sigma0",
        "avg_distance_vs_sigma",
        "trilateration wins only at σ = 0",
        "trilateration below every SWS 3–7 at σ = 0; at every other σ some SWS 3–7 below it",
        _tri_only_sigma0,
    ),
    ClaimSpec(
        "worse-than-static",
        "avg_distance_vs_sigma",
        "for σ ≥ 5 following is worse than standing still",
        "every follower (SWS 3–7, trilateration) above the control at σ = 5, 6 dB",
        _worse_than_static,
    ),
    ClaimSpec(
        "control-30m",
        "avg_distance_vs_sigma",
        "the static control averages about 30 m",
        f"control's average distance within {CONTROL_NOMINAL_M:g} ± {CONTROL_TOLERANCE_M:g} m",
        _control_30,
    ),
    ClaimSpec(
        "in-range-vs-control",
        "cycles_in_range_vs_sigma",
        "Hot-Cold stays in range longer than the control for σ < 6; for higher σ standing "
        "still is better",
        "some SWS 3–7 above the control at each σ < 6 dB; every SWS 3–7 below it at σ = 6 dB",
        _in_range,
    ),
    ClaimSpec(
        "beats-tri-halt",
        "cycles_in_halt_vs_sigma",
        "Hot-Cold reaches halt distance more often than trilateration for 0 < σ < 5",
        "every SWS 3–7 above trilateration at σ = 1–4 dB",
        _beats_tri("cycles_in_halt", ABOVE, "cycles"),
    ),
    ClaimSpec(
        "speed-sws3",
        "avg_distance_vs_speed",
        "at 18 km/h and σ = 2 the best SWS is 3",
        "SWS 3 below every other SWS 1–10 in average distance at 18 km/h, σ = 2 dB",
        _speed_sws3,
    ),
    ClaimSpec(
        "ekf-similar",
        "ekf_correct_vs_r",
        "EKF and window mean perform similarly",
        f"EKF within ±{EKF_TOLERANCE_PP:g} percentage points of the window mean at no fewer "
        "than half of the (σ, R) points",
        _ekf,
    ),
)


def _evaluate(spec: ClaimSpec, t: pd.DataFrame, preset: str) -> Claim:
    seeds = int(t["seed"].nunique()) if "seed" in t and len(t) else 0
    try:
        asks, verdict_fn, prose = spec.test(t)
        level = 1 - (1 - LEVEL) / len(asks)
        cs = []
        for a in asks:
            mean, lo, hi, n = paired_interval(a.values, level)
            cs.append(Comparison(a.label, a.unit, mean, lo, hi, n, a.region))
        verdict = verdict_fn([c.verdict for c in cs])
        measured, key = prose(cs)
        seeds = min((c.n for c in cs), default=seeds)
        k = len(cs)
        what = "values" if spec.id == "control-30m" else "paired differences"
        measured += f" ({what} over {seeds} seeds; " + (
            f"{k} simultaneous {100 * LEVEL:g} % intervals)"
            if k > 1
            else f"{100 * LEVEL:g} % interval)"
        )
        return Claim(
            spec.id,
            spec.figure,
            spec.paper,
            spec.criterion,
            verdict,
            seeds,
            measured,
            key,
            tuple(cs),
            preset,
        )
    except (KeyError, ValueError, IndexError) as exc:
        return Claim(
            spec.id,
            spec.figure,
            spec.paper,
            spec.criterion,
            None,
            seeds,
            f"not evaluated (missing data: {exc})",
            "",
            (),
            preset,
        )


def comparisons_table(claims: Sequence[Claim]) -> pd.DataFrame:
    """Every comparison of every claim: one row each, with its interval and verdict."""
    rows = [
        {
            "claim": c.id,
            "preset": c.preset,
            "comparison": k.label,
            "unit": k.unit,
            "mean": k.mean,
            "lo": k.lo,
            "hi": k.hi,
            "seeds": k.n,
            "level": 1 - (1 - LEVEL) / len(c.comparisons),
            "region_lo": k.region[0],
            "region_hi": k.region[1],
            "verdict": k.verdict.value,
            "claim_verdict": c.verdict_text,
        }
        for c in claims
        for k in c.comparisons
    ]
    return pd.DataFrame(rows)


def evaluate_claims(
    table: pd.DataFrame, preset: str, figures: Sequence[str] | None = None
) -> list[Claim]:
    """Test every claim (or those about ``figures``) on one preset's rows of the sweep table."""
    t = table[table["preset"] == preset] if "preset" in table else table
    if "phi_deg" in t:  # the φ study's runs at other angles are not part of the claims
        phi = t["phi_deg"].astype(float)  # (empty in the rows of followers without a φ)
        t = t[phi.isna() | np.isclose(phi, DEFAULT_PHI)]
    specs = [s for s in CLAIMS if figures is None or s.figure in figures]
    rows = _Rows(t)
    return [_evaluate(s, rows, preset) for s in specs]
