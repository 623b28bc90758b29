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
simultaneous over its k comparisons and the L looks at the seeds
(:mod:`hotcold.experiments.sequential`): each is a 1 − 0.05/(k·L) interval (Bonferroni), so
with probability at least 95 % every interval the claim ever shows covers its true value, and
then the verdict, whichever it is, is right. A claim left open only by differences that are
zero within a margin ±δ (:func:`equivalence_margin`; two one-sided t-tests at the
comparison's share of the error) is *equivalent within ±δ*: a tie that more seeds cannot
break. "Not resolved at N seeds" is the honest answer where the seeds cannot tell.

Claims about trilateration (``comparative``) are judged once per baseline design
(:data:`BASELINES`): the paper's eq. 1 (``static_lls``) and the project's strongest
(``moving_lsq``). Where the paper can be read several ways, each reading is its own claim.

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
from hotcold.experiments.sequential import (
    ALPHA,
    equivalent,
    indistinguishable_from_best,
    look_level,
    t_interval,
)

__all__ = [
    "BASELINES",
    "CLAIMS",
    "LEVEL",
    "Claim",
    "ClaimSpec",
    "Comparison",
    "Verdict",
    "all_of",
    "any_of",
    "at_least",
    "claim_specs",
    "claim_table",
    "comparisons_table",
    "equivalence_margin",
    "evaluate_claims",
    "paired_interval",
    "verdict_columns",
    "verdict_counts",
]

#: confidence level of every claim's (simultaneous) intervals
LEVEL = 0.95
CONTROL_NOMINAL_M = 30.0
CONTROL_TOLERANCE_M = 3.0
EKF_TOLERANCE_PP = 5.0
INF = math.inf
#: "100 % of cycles in range": the mean share above this [%]
ALL_IN_RANGE_PCT = 99.0
#: "almost 0 % cycles in halt": below this share of the run's cycles
NEAR_ZERO_HALT_SHARE = 0.01
#: equivalence margins (TOST) of paired differences: average distance [m], and cycles in
#: range or halt as a share of the run's cycles
DISTANCE_MARGIN_M = 0.5
CYCLES_MARGIN_SHARE = 0.005


class Verdict(Enum):
    HOLDS = "holds"
    FAILS = "does not hold"
    EQUIVALENT = "equivalent"
    UNRESOLVED = "not resolved"


_PLURAL = {Verdict.HOLDS: "hold", Verdict.FAILS: "do not hold"}  # 1 holds, 2 hold


def _predicate(v: Verdict) -> str:
    """The verdict as the verb of a sentence: "holds", "does not hold", "is not resolved"."""
    return f"is {v.value}" if v in (Verdict.UNRESOLVED, Verdict.EQUIVALENT) else v.value


def verdict_counts(verdicts: Sequence[Verdict | None]) -> str:
    """How many claims got each verdict, in the order holds, does not hold, equivalent, not
    resolved, not evaluated (``None``): for example ``"2 hold, 1 does not hold, 3 not
    resolved"``."""
    parts = []
    for v in [*Verdict, None]:
        n = sum(1 for x in verdicts if x is v)
        if n:
            word = "not evaluated" if v is None else v.value if n == 1 else _PLURAL.get(v, v.value)
            parts.append(f"{n} {word}")
    return ", ".join(parts)


def verdict_columns(claims: Sequence[Claim]) -> list[str]:
    """The verdicts of every column of the claims table, one line per radio model: per
    trilateration baseline, the counts over every claim (a claim not about trilateration
    has one verdict, counted under both baselines), e.g. ``"reference model: against eq.-1
    trilateration 12 hold, 9 do not hold; against the strongest 10 hold, 11 do not hold"``."""
    from hotcold.experiments.grid import PRESETS

    names = {"reference": "reference model", "paper": "paper's equation"}
    against = {"static_lls": "the paper's eq.-1 trilateration", "moving_lsq": "the strongest"}
    lines = []
    for preset in PRESETS:
        mine = [c for c in claims if c.preset == preset]
        if not mine:
            continue
        ids = list(dict.fromkeys(c.id for c in mine))
        parts = []
        for b in BASELINES:
            by = {c.id: c for c in mine if c.baseline in ("", b)}
            vs = [by[i].verdict for i in ids if i in by]
            parts.append(f"against {against.get(b, b)} {verdict_counts(vs)}")
        lines.append(f"{len(ids)} claims, {names.get(preset, preset)}: " + "; ".join(parts))
    return lines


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
    return t_interval(values, level)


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
    #: equivalence margin of a difference against zero (None: no equivalence test)
    delta: float | None = None
    #: the difference is zero within ±delta by TOST at the comparison's share of the error
    equivalent: bool = False
    #: the sweep settings (point keys) whose runs the comparison uses
    keys: frozenset = frozenset()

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
    values: np.ndarray | pd.Series  # a Series carries the point keys it came from in attrs
    region: tuple[float, float]
    unit: str


@dataclass(frozen=True)
class ClaimSpec:
    """A claim of the paper: where it is drawn, its words, the criterion and its test.

    A *comparative* claim involves trilateration; it is judged once per baseline design
    (:data:`BASELINES`) and its test takes the design as second argument."""

    id: str
    figure: str
    paper: str
    criterion: str
    #: one preset's rows (and the trilateration design of a comparative claim) ->
    #: (comparisons to make, verdict from their verdicts, prose)
    test: Callable[..., tuple[list[_Ask], Callable, Callable]]
    comparative: bool = False
    #: a claim that reads one sentence of the paper one of several ways says which
    reading: str = ""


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
    #: the trilateration design a comparative claim is judged against ("" otherwise)
    baseline: str = ""
    #: how many looks the claim's intervals are shared out over (Bonferroni)
    looks: int = 1
    #: no look is left: a claim not resolved now stays so
    budget_spent: bool = True
    reading: str = ""

    @property
    def holds(self) -> bool | None:
        """True: holds; False: does not hold; None: equivalent, not resolved or not
        evaluated."""
        return {Verdict.HOLDS: True, Verdict.FAILS: False}.get(self.verdict)  # type: ignore[arg-type]

    @property
    def margin_text(self) -> str:
        """The equivalence margin of the tied comparisons, e.g. ``"±0.5 m"``."""
        tied = [c for c in self.comparisons if c.equivalent and c.delta is not None]
        if not tied:
            return ""
        c = tied[0]
        return f"±{c.delta:g} {c.unit}".rstrip()

    @property
    def verdict_text(self) -> str:
        if self.verdict is None:
            return "not evaluated"
        if self.verdict is Verdict.UNRESOLVED:
            n = f"{self.seeds} seed{'s' if self.seeds != 1 else ''}"
            return f"not resolved at {n}" + (" (budget spent)" if self.budget_spent else "")
        if self.verdict is Verdict.EQUIVALENT:
            return f"equivalent within {self.margin_text}"
        return self.verdict.value

    @property
    def deciding_keys(self) -> frozenset:
        """The sweep settings of the comparisons not resolved: where more seeds can help."""
        out: frozenset = frozenset()
        for c in self.comparisons:
            if c.verdict is Verdict.UNRESOLVED:
                out |= c.keys
        return out


# --- per-seed values from the sweep table -------------------------------------------------


class _Rows:
    """One preset's rows, split by policy and σ once, with the selections and the per-seed
    series cached (the claims select the same settings many times)."""

    def __init__(self, t: pd.DataFrame):
        self.frame = t
        self.by_policy = {p: g for p, g in t.groupby("policy")} if "policy" in t else {}
        self._cache: dict = {}
        self._by_sigma: dict = {}
        self.series: dict = {}

    def _policy_sigma(self, policy: object, sigma: float) -> pd.DataFrame:
        """The rows of one policy at one σ (split once per policy)."""
        if policy not in self._by_sigma:
            g = self.by_policy.get(policy, self.frame.iloc[:0])
            split = {}
            if "sigma_db" in g and len(g):
                for value, part in g.groupby(g["sigma_db"].astype(float).round(9)):
                    split[float(value)] = part
            self._by_sigma[policy] = (split, g.iloc[:0])
        split, empty = self._by_sigma[policy]
        return split.get(round(float(sigma), 9), empty)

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
            if policy and isinstance(eq.get("sigma_db"), float):
                base = self._policy_sigma(policy, eq.pop("sigma_db"))
            else:
                base = self.by_policy.get(policy, self.frame.iloc[:0]) if policy else self.frame
            self._cache[key] = default_rows(base, **eq)
        return self._cache[key]


def _rows(t: pd.DataFrame | _Rows, **eq: object) -> pd.DataFrame:
    return t.select(**eq) if isinstance(t, _Rows) else default_rows(t, **eq)


def _keys(*series: pd.Series) -> frozenset:
    """The sweep settings (point keys) the per-seed series came from."""
    out: frozenset = frozenset()
    for s in series:
        out |= s.attrs.get("keys", frozenset())
    return out


def _with_keys(s: pd.Series, keys: frozenset) -> pd.Series:
    s.attrs = {"keys": keys}
    return s


def _per_seed(t: pd.DataFrame | _Rows, kpi: str, **eq: object) -> pd.Series:
    """Per-seed values of ``kpi`` of the one setting ``eq`` selects (φ and speed default);
    the Series' ``attrs["keys"]`` holds the setting's point key."""
    if not isinstance(t, _Rows):
        return _series_of(default_rows(t, **eq), kpi, eq)
    key = (kpi, tuple(sorted((k, repr(v)) for k, v in eq.items())))
    if key not in t.series:
        t.series[key] = _series_of(t.select(**eq), kpi, eq)
    return t.series[key]


def _series_of(rows: pd.DataFrame, kpi: str, eq: dict) -> pd.Series:
    if rows.empty:
        raise KeyError(f"no runs for {eq}")
    if rows["seed"].duplicated().any():
        raise ValueError(f"{eq} selects more than one setting")
    keys = frozenset(rows["point_key"]) if "point_key" in rows else frozenset()
    return _with_keys(rows.set_index("seed")[kpi].astype(float).sort_index(), keys)


def _diff(a: pd.Series, b: pd.Series) -> pd.Series:
    """Per-seed differences a − b over the seeds both have (paired)."""
    if not a.index.equals(b.index):
        idx = a.index.intersection(b.index)
        a, b = a.loc[idx], b.loc[idx]
    d = pd.Series(a.to_numpy() - b.to_numpy(), index=a.index)
    return _with_keys(d, _keys(a, b))


def _hc(t: pd.DataFrame, kpi: str, sws: int, sigma: float, **eq: object) -> pd.Series:
    return _per_seed(t, kpi, policy="hotcold", estimator="mean", sws=sws, sigma_db=sigma, **eq)


def _base(t: pd.DataFrame, kpi: str, policy: str, sigma: float, **eq: object) -> pd.Series:
    return _per_seed(t, kpi, policy=policy, sigma_db=sigma, **eq)


def _tri(t: pd.DataFrame, kpi: str, design: str, sigma: float, **eq: object) -> pd.Series:
    """Per-seed values of trilateration of one ``design`` (the table's ``design`` column)."""
    return _per_seed(t, kpi, policy="trilateration", design=design, sigma_db=sigma, **eq)


def _mean_of(parts: list[pd.Series]) -> pd.Series:
    """Per seed, the mean of the series (over the seeds all of them have)."""
    idx = parts[0].index
    for p in parts[1:]:
        if not p.index.equals(idx):
            idx = idx.intersection(p.index)
    stacked = np.vstack(
        [p.to_numpy() if p.index.equals(idx) else p.loc[idx].to_numpy() for p in parts]
    )
    return _with_keys(pd.Series(stacked.mean(axis=0), index=idx), _keys(*parts))


def _sigmas(t: pd.DataFrame) -> list[float]:
    return [s for s in SIGMAS if (np.isclose(t["sigma_db"].astype(float), s)).any()]


def _sigma_avg(t: pd.DataFrame, kpi: str, sws: int) -> pd.Series:
    """Per seed, the mean over σ of ``kpi`` at one SWS (what the diff figures rank)."""
    sig = _sigmas(t)
    if not sig:
        raise KeyError("no σ")
    return _mean_of([_hc(t, kpi, sws, s) for s in sig])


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
    return indistinguishable_from_best(values, lower_better, 1 - (1 - LEVEL) / max(1, k))


def _best_sws(kpi: str, named: tuple[int, ...], unit: str, what: str) -> Callable:
    lower = kpi == "avg_distance_m"

    def test(t: pd.DataFrame):
        values = {w: _sigma_avg(t, kpi, w) for w in SWS_ALL if (t["sws"] == w).any()}
        return _argmin_test(values, named, lower, unit, what)

    return test


def _speed_best(named: tuple[int, ...], among: tuple[int, ...]) -> Callable:
    """The best SWS at 18 km/h, σ = 2 lies in ``named``, ranked among ``among``."""

    def test(t: pd.DataFrame):
        fast = max(SPEEDS)
        values = {
            w: _hc(t, "avg_distance_m", w, SPEED_SIGMA, robot_speed_kmh=fast)
            for w in among
            if (t["sws"] == w).any()
        }
        return _argmin_test(values, named, True, "m", "average distance")

    return test


# --- claims made of comparisons per (σ, setting) -----------------------------------------


def _count(cs: list[Comparison]) -> str:
    h = sum(c.verdict is Verdict.HOLDS for c in cs)
    f = sum(c.verdict is Verdict.FAILS for c in cs)
    e = sum(c.equivalent for c in cs if c.verdict is Verdict.UNRESOLVED)
    tied = f" ({e} of them equivalent to zero)" if e else ""
    return (
        f"Of {len(cs)} comparisons {h} hold, {f} do not, {len(cs) - h - f} are not resolved" + tied
    )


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


def _groups(
    groups: list[tuple[str, int, int, Callable]],
) -> tuple[Callable, Callable]:
    """A claim made of groups of comparisons (``(words, start, stop, all_of|any_of)``),
    every group required: its verdict and its prose."""

    def verdict(vs: list[Verdict]) -> Verdict:
        return all_of([fn(vs[a:b]) for _, a, b, fn in groups])

    def prose(cs: list[Comparison]) -> tuple[str, str]:
        parts, keys = [], []
        for words, a, b, fn in groups:
            g = cs[a:b]
            v = fn([c.verdict for c in g])
            c = (_decisive if fn is all_of else _decisive_any)(g, v)
            parts.append(f"{words} {_predicate(v)} ({c.text()})")
            keys.append((v, c))
        overall = verdict([c.verdict for c in cs])
        key = next((c for v, c in keys if v is overall), keys[0][1])
        text = "; ".join(parts)
        return text[0].upper() + text[1:], key.text()

    return verdict, prose


def _beats_tri(kpi: str, region: tuple[float, float], unit: str, sigmas: tuple) -> Callable:
    def test(t: pd.DataFrame, design: str):
        asks = []
        for s in sigmas:
            tri = _tri(t, kpi, design, s)
            for w in SWS_COMPARE:
                d = _diff(_hc(t, kpi, w, s), tri)
                asks.append(_Ask(f"SWS {w} − trilateration at σ = {s:g} dB", d, region, unit))
        return asks, all_of, _all_prose(all_of)

    return test


def _tri_only_sigma0(t: pd.DataFrame, design: str):
    kpi = "avg_distance_m"
    sig = _sigmas(t)
    if 0.0 not in sig:
        raise KeyError("σ = 0 not measured")
    asks, groups = [], []
    for s in sig:
        tri = _tri(t, kpi, design, s)
        start = len(asks)
        for w in SWS_COMPARE:
            d = _diff(tri, _hc(t, kpi, w, s))
            # at σ = 0 the claim is that trilateration is below every SWS; elsewhere that
            # some SWS is below trilateration
            asks.append(
                _Ask(f"trilateration − SWS {w} at σ = {s:g} dB", d, BELOW if s == 0 else ABOVE, "m")
            )
        if s == 0:
            groups.append(
                ("at σ = 0 dB trilateration below every SWS 3–7", start, len(asks), all_of)
            )
        else:
            groups.append(
                (f"at σ = {s:g} dB some SWS below trilateration", start, len(asks), any_of)
            )
    verdict, prose = _groups(groups)
    return asks, verdict, prose


def _worse_than_static(t: pd.DataFrame, design: str):
    kpi = "avg_distance_m"
    asks = []
    for s in (5.0, 6.0):
        ctrl = _base(t, kpi, "static", s)
        for w in SWS_COMPARE:
            d = _diff(_hc(t, kpi, w, s), ctrl)
            asks.append(_Ask(f"SWS {w} − control at σ = {s:g} dB", d, ABOVE, "m"))
        d = _diff(_tri(t, kpi, design, s), ctrl)
        asks.append(_Ask(f"trilateration − control at σ = {s:g} dB", d, ABOVE, "m"))
    return asks, all_of, _all_prose(all_of)


def _control_30(t: pd.DataFrame):
    per_seed = _mean_of([_base(t, "avg_distance_m", "static", s) for s in _sigmas(t)])
    region = (CONTROL_NOMINAL_M - CONTROL_TOLERANCE_M, CONTROL_NOMINAL_M + CONTROL_TOLERANCE_M)
    asks = [_Ask("control's average distance (mean over σ)", per_seed, region, "m")]

    def prose(cs: list[Comparison]) -> tuple[str, str]:
        return cs[0].text()[0].upper() + cs[0].text()[1:], cs[0].text()

    return asks, all_of, prose


def _in_range(t: pd.DataFrame):
    kpi = "cycles_in_range"
    asks, groups = [], []
    for s in _sigmas(t):
        ctrl = _base(t, kpi, "static", s)
        start = len(asks)
        for w in SWS_COMPARE:
            d = _diff(_hc(t, kpi, w, s), ctrl)
            asks.append(
                _Ask(f"SWS {w} − control at σ = {s:g} dB", d, ABOVE if s < 6 else BELOW, "cycles")
            )
        if s < 6:
            groups.append((f"at σ = {s:g} dB some SWS above the control", start, len(asks), any_of))
        else:
            groups.append(
                (f"at σ = {s:g} dB every SWS below the control", start, len(asks), all_of)
            )
    verdict, prose = _groups(groups)
    return asks, verdict, prose


def _all_in_range_sigma0(t: pd.DataFrame, design: str):
    """At σ = 0 every SWS 3–7 and trilateration keep the robot in range in (nearly) every
    cycle: the mean share of cycles in range above 99 %."""
    cycles = float(t["cycles"].iloc[0])
    region = (ALL_IN_RANGE_PCT, INF)
    asks = []
    for w in SWS_COMPARE:
        v = 100.0 * _hc(t, "cycles_in_range", w, 0.0) / cycles
        asks.append(_Ask(f"SWS {w}: share of cycles in range at σ = 0 dB", v, region, "%"))
    v = 100.0 * _tri(t, "cycles_in_range", design, 0.0) / cycles
    asks.append(_Ask("trilateration: share of cycles in range at σ = 0 dB", v, region, "%"))
    return asks, all_of, _all_prose(all_of)


def _tri_halt_near_zero(t: pd.DataFrame, design: str):
    """At σ = 2–6 trilateration's cycles in halt are almost zero, like the control's: below
    1 % of the run's cycles."""
    cycles = float(t["cycles"].iloc[0])
    region = (-INF, NEAR_ZERO_HALT_SHARE * cycles)
    asks = [
        _Ask(
            f"trilateration's cycles in halt at σ = {s:g} dB",
            _tri(t, "cycles_in_halt", design, s),
            region,
            "cycles",
        )
        for s in _sigmas(t)
        if s > 1
    ]
    return asks, all_of, _all_prose(all_of)


def _lower_noise_shorter(t: pd.DataFrame, design: str):
    """Every follower's average distance grows with σ: each step σ → σ + 1 lengthens it."""
    sig = _sigmas(t)
    asks = []
    series = [(f"SWS {w}", lambda s, w=w: _hc(t, "avg_distance_m", w, s)) for w in SWS_COMPARE]
    series.append(("trilateration", lambda s: _tri(t, "avg_distance_m", design, s)))
    for name, at in series:
        for a, b in zip(sig, sig[1:], strict=False):
            asks.append(_Ask(f"{name}: σ = {a:g} − σ = {b:g} dB", _diff(at(a), at(b)), BELOW, "m"))
    return asks, all_of, _all_prose(all_of)


def _too_fast(sws: tuple[int, ...]) -> Callable:
    """For each SWS some slower robot speed gives a shorter average distance than 18 km/h."""

    def test(t: pd.DataFrame):
        fast = max(SPEEDS)
        asks, groups = [], []
        for w in sws:
            at18 = _hc(t, "avg_distance_m", w, SPEED_SIGMA, robot_speed_kmh=fast)
            start = len(asks)
            for v in SPEEDS:
                if v == fast:
                    continue
                d = _diff(at18, _hc(t, "avg_distance_m", w, SPEED_SIGMA, robot_speed_kmh=v))
                asks.append(_Ask(f"SWS {w}: 18 − {v:g} km/h", d, ABOVE, "m"))
            groups.append(
                (f"SWS {w}: some slower speed shorter than 18 km/h", start, len(asks), any_of)
            )
        verdict, prose = _groups(groups)
        return asks, verdict, prose

    return test


def _effective_below_5(t: pd.DataFrame):
    """At every σ 0–4 some SWS 3–7 keeps the robot closer than the control does."""
    kpi = "avg_distance_m"
    asks, groups = [], []
    for s in [s for s in _sigmas(t) if s < 5]:
        ctrl = _base(t, kpi, "static", s)
        start = len(asks)
        for w in SWS_COMPARE:
            asks.append(
                _Ask(
                    f"SWS {w} − control at σ = {s:g} dB", _diff(_hc(t, kpi, w, s), ctrl), BELOW, "m"
                )
            )
        groups.append((f"at σ = {s:g} dB some SWS below the control", start, len(asks), any_of))
    verdict, prose = _groups(groups)
    return asks, verdict, prose


def _pct_per_seed(t: pd.DataFrame, **eq: object) -> pd.Series:
    rows = _rows(t, policy="hotcold", sws=EKF_SWS, **eq)
    if rows.empty:
        raise KeyError(f"no runs for {eq}")
    keys = frozenset(rows["point_key"]) if "point_key" in rows else frozenset()
    d = rows.set_index("seed")
    dec = d["decisions"].astype(float)
    pct = (100.0 * d["correct_decisions"].astype(float) / dec.where(dec > 0)).sort_index()
    return _with_keys(pct, keys)


def _ekf_asks(t: pd.DataFrame) -> list[_Ask]:
    asks = []
    tol = (-EKF_TOLERANCE_PP, EKF_TOLERANCE_PP)
    for s in EKF_SIGMAS:
        mean = _pct_per_seed(t, sigma_db=s, estimator="mean")
        for r in KALMAN_RS:
            ekf = _pct_per_seed(t, sigma_db=s, estimator="kalman", kalman_r=r)
            asks.append(
                _Ask(f"EKF (R = {r:g}) − mean at σ = {s:g} dB", _diff(ekf, mean), tol, "pp")
            )
    return asks


def _ekf(t: pd.DataFrame):
    asks = _ekf_asks(t)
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


def _ekf_some_r(t: pd.DataFrame):
    """Per σ, at some R of the grid the EKF is within ±5 pp of the window mean."""
    asks = _ekf_asks(t)
    n = len(KALMAN_RS)
    groups = [
        (f"at σ = {s:g} dB some R within ±{EKF_TOLERANCE_PP:g} pp", i * n, (i + 1) * n, any_of)
        for i, s in enumerate(EKF_SIGMAS)
    ]
    verdict, prose = _groups(groups)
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
        "lower-noise-shorter",
        "avg_distance_vs_sigma",
        "lower noise yields shorter following distance",
        "for every SWS 3–7 and trilateration, each step σ → σ + 1 dB lengthens the average "
        "distance",
        _lower_noise_shorter,
        comparative=True,
    ),
    ClaimSpec(
        "beats-tri-distance",
        "avg_distance_vs_sigma",
        "Hot-Cold beats trilateration in average distance for 0 < σ < 5",
        "every SWS 3–7 below trilateration at σ = 1–4 dB",
        _beats_tri("avg_distance_m", BELOW, "m", (1.0, 2.0, 3.0, 4.0)),
        comparative=True,
    ),
    ClaimSpec(
        "tri-only-sigma0",
        "avg_distance_vs_sigma",
        "trilateration wins only at σ = 0",
        "trilateration below every SWS 3–7 at σ = 0; at every other σ some SWS 3–7 below it",
        _tri_only_sigma0,
        comparative=True,
    ),
    ClaimSpec(
        "worse-than-static",
        "avg_distance_vs_sigma",
        "for σ ≥ 5 following is worse than standing still",
        "every follower (SWS 3–7, trilateration) above the control at σ = 5, 6 dB",
        _worse_than_static,
        comparative=True,
    ),
    ClaimSpec(
        "control-30m",
        "avg_distance_vs_sigma",
        "the static control averages about 30 m",
        f"control's average distance within {CONTROL_NOMINAL_M:g} ± {CONTROL_TOLERANCE_M:g} m",
        _control_30,
    ),
    ClaimSpec(
        "effective-below-5",
        "avg_distance_vs_sigma",
        "Hot-Cold follows effectively below σ = 5 (above it RSSI-based following becomes "
        "unreliable)",
        "at every σ = 0–4 dB some SWS 3–7 below the control in average distance",
        _effective_below_5,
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
        "in-range-vs-tri",
        "cycles_in_range_vs_sigma",
        "similar conclusions for cycles in range (Hot-Cold beats trilateration for 0 < σ < 5)",
        "every SWS 3–7 above trilateration in cycles in range at σ = 1–4 dB",
        _beats_tri("cycles_in_range", ABOVE, "cycles", (1.0, 2.0, 3.0, 4.0)),
        comparative=True,
    ),
    ClaimSpec(
        "all-in-range-sigma0",
        "cycles_in_range_vs_sigma",
        "without noise both Hot-Cold and trilateration achieve 100 % of cycles in range",
        f"at σ = 0 every SWS 3–7 and trilateration above {ALL_IN_RANGE_PCT:g} % of cycles in "
        "range (mean over seeds)",
        _all_in_range_sigma0,
        comparative=True,
    ),
    ClaimSpec(
        "beats-tri-halt",
        "cycles_in_halt_vs_sigma",
        "Hot-Cold reaches halt distance more often than trilateration for 0 < σ < 5",
        "every SWS 3–7 above trilateration at σ = 1–4 dB",
        _beats_tri("cycles_in_halt", ABOVE, "cycles", (1.0, 2.0, 3.0, 4.0)),
        comparative=True,
        reading="σ = 1–4, as for average distance",
    ),
    ClaimSpec(
        "beats-tri-halt-all-sigma",
        "cycles_in_halt_vs_sigma",
        "excluding σ = 0, Hot-Cold reaches halt distance clearly more often than trilateration",
        "every SWS 3–7 above trilateration at σ = 1–6 dB",
        _beats_tri("cycles_in_halt", ABOVE, "cycles", (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)),
        comparative=True,
        reading="every σ but 0, as the sentence on cycles in halt says",
    ),
    ClaimSpec(
        "tri-halt-near-zero",
        "cycles_in_halt_vs_sigma",
        "for σ > 1 the trilateration curve overlaps the control at almost 0 % cycles in halt",
        f"trilateration's cycles in halt below {100 * NEAR_ZERO_HALT_SHARE:g} % of the run at "
        "every σ = 2–6 dB",
        _tri_halt_near_zero,
        comparative=True,
    ),
    ClaimSpec(
        "speed-sws3",
        "avg_distance_vs_speed",
        "at 18 km/h and σ = 2 the best SWS is 3",
        "SWS 3 below every other SWS 1–10 in average distance at 18 km/h, σ = 2 dB",
        _speed_best((3,), SWS_ALL),
        reading="best over every simulated SWS 1–10",
    ),
    ClaimSpec(
        "speed-sws3-of-3-7",
        "avg_distance_vs_speed",
        "at 18 km/h and σ = 2 the best SWS is 3",
        "SWS 3 below every other SWS 4–7 in average distance at 18 km/h, σ = 2 dB",
        _speed_best((3,), SWS_COMPARE),
        reading="best over SWS 3–7, the set the paper carries forward",
    ),
    ClaimSpec(
        "speed-too-fast",
        "avg_distance_vs_speed",
        "if the robot moves too fast, tracking degrades",
        "for every SWS 1–10 some robot speed below 18 km/h gives a shorter average distance "
        "than 18 km/h (σ = 2 dB)",
        _too_fast(SWS_ALL),
        reading="every SWS 1–10",
    ),
    ClaimSpec(
        "speed-too-fast-3-7",
        "avg_distance_vs_speed",
        "if the robot moves too fast, tracking degrades",
        "for every SWS 3–7 some robot speed below 18 km/h gives a shorter average distance "
        "than 18 km/h (σ = 2 dB)",
        _too_fast(SWS_COMPARE),
        reading="every SWS 3–7, the set the paper carries forward",
    ),
    ClaimSpec(
        "ekf-similar",
        "ekf_correct_vs_r",
        "EKF and window mean perform similarly",
        f"EKF within ±{EKF_TOLERANCE_PP:g} percentage points of the window mean at no fewer "
        "than half of the (σ, R) points",
        _ekf,
        reading="over the whole R grid 0.1–64 dB²",
    ),
    ClaimSpec(
        "ekf-similar-some-r",
        "ekf_correct_vs_r",
        "EKF and window mean perform similarly",
        f"at each σ = 1, 2, 4 dB the EKF within ±{EKF_TOLERANCE_PP:g} percentage points of the "
        "window mean at some R of the grid",
        _ekf_some_r,
        reading="at a well-chosen R (the paper gives no grid)",
    ),
)

#: the trilateration designs comparative claims are judged against: the paper's eq. 1
#: (the zig-zag design of the trilateration follower) and the project's strongest (default)
BASELINES = {
    "static_lls": "paper's eq.-1 trilateration (static_lls)",
    "moving_lsq": "strongest trilateration (moving_lsq)",
}


def equivalence_margin(unit: str, cycles: float) -> float | None:
    """The margin ±δ within which a paired difference in ``unit`` counts as zero: 0.5 m of
    average distance, 0.5 % of the run's cycles (10 of 2,000) of cycles in range or halt."""
    if unit == "m":
        return DISTANCE_MARGIN_M
    if unit == "cycles":
        return CYCLES_MARGIN_SHARE * cycles
    return None


def _evaluate(
    spec: ClaimSpec,
    t: pd.DataFrame,
    preset: str,
    design: str = "",
    n_looks: int = 1,
    budget_spent: bool = True,
) -> Claim:
    seeds = int(t["seed"].nunique()) if "seed" in t and len(t) else 0
    base = dict(id=spec.id, figure=spec.figure, paper=spec.paper, criterion=spec.criterion,
                preset=preset, baseline=design, looks=n_looks, budget_spent=budget_spent,
                reading=spec.reading)  # fmt: skip
    try:
        asks, verdict_fn, prose = spec.test(t, design) if spec.comparative else spec.test(t)
        k = len(asks)
        level = look_level(k, n_looks)
        alpha_each = ALPHA / (k * n_looks)
        cycles = float(t["cycles"].iloc[0]) if "cycles" in t and len(t) else 2000.0
        cs = []
        for a in asks:
            mean, lo, hi, n = paired_interval(a.values, level)
            delta = equivalence_margin(a.unit, cycles) if 0.0 in a.region else None
            tied = delta is not None and equivalent(a.values, delta, alpha_each)
            keys = (
                a.values.attrs.get("keys", frozenset())
                if hasattr(a.values, "attrs")
                else frozenset()
            )
            cs.append(Comparison(a.label, a.unit, mean, lo, hi, n, a.region, delta, tied, keys))
        verdict = verdict_fn([c.verdict for c in cs])
        open_ = [c for c in cs if c.verdict is Verdict.UNRESOLVED]
        if verdict is Verdict.UNRESOLVED and open_ and all(c.equivalent for c in open_):
            verdict = Verdict.EQUIVALENT  # what is left undecided is a tie within ±δ
        measured, key = prose(cs)
        # N: the most seeds a comparison reached (the comparisons left open when a claim is
        # not resolved: those are the ones that were given more seeds)
        counted = [c.n for c in open_ if verdict is Verdict.UNRESOLVED] or [c.n for c in cs]
        seeds = max(counted, default=seeds)
        fewest = min((c.n for c in cs), default=seeds)
        span = f"{fewest}–{max(c.n for c in cs)}" if cs and fewest != max(c.n for c in cs) else ""
        what = "paired differences" if any(" − " in c.label for c in cs) else "values"
        looks_words = f" shared over {n_looks} looks" if n_looks > 1 else ""
        measured += f" ({what} over {span or seeds} seeds; " + (
            f"{k} simultaneous intervals, each at {100 * level:.4g} %{looks_words})"
            if k > 1
            else f"one interval at {100 * level:.4g} %{looks_words})"
        )
        return Claim(verdict=verdict, seeds=seeds, measured=measured, key=key,
                     comparisons=tuple(cs), **base)  # fmt: skip
    except (KeyError, ValueError, IndexError) as exc:
        return Claim(verdict=None, seeds=seeds, measured=f"not evaluated (missing data: {exc})",
                     **base)  # fmt: skip


def comparisons_table(claims: Sequence[Claim]) -> pd.DataFrame:
    """Every comparison of every claim: one row each, with its interval and verdict."""
    rows = [
        {
            "claim": c.id,
            "preset": c.preset,
            "baseline": c.baseline,
            "comparison": k.label,
            "unit": k.unit,
            "mean": k.mean,
            "lo": k.lo,
            "hi": k.hi,
            "seeds": k.n,
            "level": look_level(len(c.comparisons), c.looks),
            "region_lo": k.region[0],
            "region_hi": k.region[1],
            "verdict": k.verdict.value,
            "equivalence_margin": k.delta,
            "equivalent": k.equivalent,
            "claim_verdict": c.verdict_text,
        }
        for c in claims
        for k in c.comparisons
    ]
    return pd.DataFrame(rows)


def claim_specs(figures: Sequence[str] | None = None) -> list[ClaimSpec]:
    """The claims about ``figures`` (all with None)."""
    return [s for s in CLAIMS if figures is None or s.figure in figures]


def claim_table(table: pd.DataFrame, preset: str) -> pd.DataFrame:
    """One preset's rows of the sweep table at the paper's φ (the φ study's runs at other
    angles are not part of the claims)."""
    t = table[table["preset"] == preset] if "preset" in table else table
    if "phi_deg" in t:
        phi = t["phi_deg"].astype(float)  # (empty in the rows of followers without a φ)
        t = t[phi.isna() | np.isclose(phi, DEFAULT_PHI)]
    return t


def evaluate_claims(
    table: pd.DataFrame,
    preset: str,
    figures: Sequence[str] | None = None,
    *,
    n_looks: int = 1,
    budget_spent: bool = True,
    only: set[tuple[str, str]] | None = None,
) -> list[Claim]:
    """Test every claim (or those about ``figures``) on one preset's rows of the sweep
    table; a comparative claim once per baseline design (:data:`BASELINES`).

    ``n_looks``: how many looks the claims' error is shared over (:mod:`sequential`);
    ``budget_spent``: whether this is the last look; ``only``: evaluate only these
    ``(claim id, baseline)`` pairs."""
    rows = _Rows(claim_table(table, preset))
    out = []
    for s in claim_specs(figures):
        for design in BASELINES if s.comparative else ("",):
            if only is None or (s.id, design) in only:
                out.append(_evaluate(s, rows, preset, design, n_looks, budget_spent))
    return out
