"""The paper's claims about its simulation figures, checked against a measurement.

Every claim is evaluated from the plotted series of the figures (:mod:`figures`), never
hard-coded: a :class:`Claim` carries the paper's words, what was measured (in plain words,
with the numbers) and whether the claim holds under the stated criterion.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from hotcold.experiments.figures import (
    SPEEDS,
    SWS_COMPARE,
    FigureData,
)

__all__ = ["CLAIMS", "Claim", "evaluate_claims"]

CONTROL_NOMINAL_M = 30.0
CONTROL_TOLERANCE_M = 3.0
EKF_TOLERANCE_PP = 5.0


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and its check on one preset's measurement."""

    id: str
    figure: str
    paper: str
    criterion: str
    measured: str
    holds: bool | None  # None: could not be evaluated (data missing)
    preset: str = ""


def _pivot(fig: FigureData) -> pd.DataFrame:
    return fig.data.pivot_table(index="x", columns="series", values="y", aggfunc="first")


def _hc_cols(p: pd.DataFrame, sws: tuple[int, ...] = SWS_COMPARE) -> list[str]:
    return [f"Hot-Cold SWS {w}" for w in sws if f"Hot-Cold SWS {w}" in p.columns]


def _best_sws(fig: FigureData, paper_range: tuple[int, int], what: str) -> tuple[str, bool]:
    d = fig.data[fig.data["series"] == "mean ± std over σ"].sort_values("y", kind="stable")
    ranking = [int(x) for x in d["x"]]
    best = ranking[0]
    ok = paper_range[0] <= best <= paper_range[1]
    top = ", ".join(f"{int(x)} ({y:.2f})" for x, y in zip(d["x"][:5], d["y"][:5], strict=True))
    return (
        f"best SWS {best} (σ-averaged {what}); five best SWS (mean diff.): {top}",
        ok,
    )


def _c_best_sws(kpi: str, rng: tuple[int, int], what: str) -> Callable:
    def check(figs: dict[str, FigureData]) -> tuple[str, bool]:
        return _best_sws(figs[f"diff_{kpi}"], rng, what)

    return check


def _c_beats_tri_distance(figs: dict[str, FigureData]) -> tuple[str, bool]:
    p = _pivot(figs["avg_distance_vs_sigma"])
    cols = _hc_cols(p)
    sig = [s for s in p.index if 0 < s < 5]
    wins = [(s, c) for s in sig for c in cols if p.loc[s, c] < p.loc[s, "trilateration"]]
    parts = [
        f"σ={s:g}: Hot-Cold {p.loc[s, cols].min():.1f}–{p.loc[s, cols].max():.1f} m vs "
        f"trilateration {p.loc[s, 'trilateration']:.1f} m"
        for s in sig
    ]
    return (
        f"{len(wins)}/{len(sig) * len(cols)} (σ, SWS) pairs win; " + "; ".join(parts),
        len(wins) == len(sig) * len(cols),
    )


def _c_beats_tri_halt(figs: dict[str, FigureData]) -> tuple[str, bool]:
    p = _pivot(figs["cycles_in_halt_vs_sigma"])
    cols = _hc_cols(p)
    sig = [s for s in p.index if 0 < s < 5]
    wins = [(s, c) for s in sig for c in cols if p.loc[s, c] > p.loc[s, "trilateration"]]
    parts = [
        f"σ={s:g}: Hot-Cold {p.loc[s, cols].min():.0f}–{p.loc[s, cols].max():.0f} vs "
        f"trilateration {p.loc[s, 'trilateration']:.0f}"
        for s in sig
    ]
    return (
        f"{len(wins)}/{len(sig) * len(cols)} (σ, SWS) pairs win; " + "; ".join(parts),
        len(wins) == len(sig) * len(cols),
    )


def _c_tri_only_sigma0(figs: dict[str, FigureData]) -> tuple[str, bool]:
    p = _pivot(figs["avg_distance_vs_sigma"])
    cols = _hc_cols(p)
    tri_wins = [s for s in p.index if p.loc[s, "trilateration"] < p.loc[s, cols].min()]
    at0 = (
        f"σ=0: trilateration {p.loc[0.0, 'trilateration']:.2f} m vs best Hot-Cold "
        f"{p.loc[0.0, cols].min():.2f} m"
        if 0.0 in p.index
        else "σ=0 not measured"
    )
    where = ", ".join(f"{s:g}" for s in tri_wins) or "none"
    return (
        f"trilateration beats every SWS 3–7 at σ = {where}; {at0}",
        [float(s) for s in tri_wins] == [0.0],
    )


def _c_worse_than_static(figs: dict[str, FigureData]) -> tuple[str, bool]:
    p = _pivot(figs["avg_distance_vs_sigma"])
    cols = _hc_cols(p) + ["trilateration"]
    hi = [s for s in p.index if s >= 5]
    ctrl = "control (static)"
    worse = [(s, c) for s in hi for c in cols if p.loc[s, c] > p.loc[s, ctrl]]
    parts = [
        f"σ={s:g}: Hot-Cold {p.loc[s, _hc_cols(p)].min():.1f}–{p.loc[s, _hc_cols(p)].max():.1f}"
        f" m, trilateration {p.loc[s, 'trilateration']:.1f} m, control {p.loc[s, ctrl]:.1f} m"
        for s in hi
    ]
    return (
        f"{len(worse)}/{len(hi) * len(cols)} (σ, follower) pairs worse than control; "
        + "; ".join(parts),
        bool(hi) and len(worse) == len(hi) * len(cols),
    )


def _c_control_30(figs: dict[str, FigureData]) -> tuple[str, bool]:
    p = _pivot(figs["avg_distance_vs_sigma"])
    v = float(p["control (static)"].mean())
    return (f"control averages {v:.1f} m", abs(v - CONTROL_NOMINAL_M) <= CONTROL_TOLERANCE_M)


def _c_speed(figs: dict[str, FigureData]) -> tuple[str, bool]:
    p = _pivot(figs["avg_distance_vs_speed"])
    fast = max(SPEEDS)
    row = p.loc[fast]
    all_cols = [c for c in row.index if c.startswith("Hot-Cold")]
    best = min(all_cols, key=lambda c: row[c])
    best_cmp = min(_hc_cols(p), key=lambda c: row[c])
    ranked = sorted(all_cols, key=lambda c: row[c])[:3]
    top = ", ".join(f"{c.split()[-1]} ({row[c]:.2f} m)" for c in ranked)
    return (
        f"best SWS {best.split()[-1]} over SWS 1–10 (best of 3–7: {best_cmp.split()[-1]}); "
        f"three best: {top}",
        best == "Hot-Cold SWS 3",
    )


def _c_in_range(figs: dict[str, FigureData]) -> tuple[str, bool]:
    p = _pivot(figs["cycles_in_range_vs_sigma"])
    cols = _hc_cols(p)
    ctrl = "control (static)"
    better = [s for s in p.index if p.loc[s, cols].max() > p.loc[s, ctrl]]
    low = [s for s in p.index if s < 6]
    ok = all(s in better for s in low) and all(s not in better for s in p.index if s >= 6)
    where = ", ".join(f"{s:g}" for s in better) or "none"
    return (
        f"best SWS 3–7 stays in range longer than the control at σ = {where}; at σ=6: "
        f"best Hot-Cold {p.loc[6.0, cols].max():.0f} vs control {p.loc[6.0, ctrl]:.0f} cycles"
        if 6.0 in p.index
        else f"Hot-Cold longer in range at σ = {where}",
        ok,
    )


def _c_ekf(figs: dict[str, FigureData]) -> tuple[str, bool]:
    d = figs["ekf_correct_vs_r"].data
    parts, diffs = [], []
    for ekf in [s for s in dict.fromkeys(d["series"]) if s.startswith("EKF")]:
        sigma = ekf.split("=", 1)[1].strip()
        e = d[d["series"] == ekf].set_index("x")["y"]
        m = d[d["series"] == f"window mean σ = {sigma}"].set_index("x")["y"]
        diff = (e - m).dropna()
        diffs.extend(np.abs(diff).tolist())
        parts.append(
            f"σ={sigma}: mean {m.iloc[0]:.1f}%, EKF {e.min():.1f}–{e.max():.1f}% "
            f"(best R = {e.idxmax():g})"
        )
    share = float(np.mean(np.asarray(diffs) <= EKF_TOLERANCE_PP)) if diffs else float("nan")
    return (
        f"EKF within {EKF_TOLERANCE_PP:g} pp of the mean for {100 * share:.0f}% of (σ, R); "
        + "; ".join(parts),
        share >= 0.5,
    )


#: (id, figure, the paper's words, criterion, check)
CLAIMS: tuple[tuple[str, str, str, str, Callable], ...] = (
    (
        "sws-distance",
        "diff_avg_distance",
        "SWS 3–7 give the smallest differences from the minimum average distance",
        "σ-averaged best SWS in 3–7",
        _c_best_sws("avg_distance", (3, 7), "difference from the minimum distance"),
    ),
    (
        "sws-range",
        "diff_cycles_in_range",
        "SWS 4–7 keep the robot in range longest",
        "σ-averaged best SWS in 4–7",
        _c_best_sws("cycles_in_range", (4, 7), "difference from the maximum cycles in range"),
    ),
    (
        "sws-halt",
        "diff_cycles_in_halt",
        "SWS 3–6 reach halt distance most often",
        "σ-averaged best SWS in 3–6",
        _c_best_sws("cycles_in_halt", (3, 6), "difference from the maximum cycles in halt"),
    ),
    (
        "beats-tri-distance",
        "avg_distance_vs_sigma",
        "Hot-Cold beats trilateration in average distance for 0 < σ < 5",
        "every SWS 3–7 below trilateration at σ = 1–4",
        _c_beats_tri_distance,
    ),
    (
        "tri-only-sigma0",
        "avg_distance_vs_sigma",
        "trilateration wins only at σ = 0",
        "trilateration below every SWS 3–7 at σ = 0 and at no other σ",
        _c_tri_only_sigma0,
    ),
    (
        "worse-than-static",
        "avg_distance_vs_sigma",
        "for σ ≥ 5 following is worse than standing still",
        "every follower (SWS 3–7, trilateration) above the control at σ ≥ 5",
        _c_worse_than_static,
    ),
    (
        "control-30m",
        "avg_distance_vs_sigma",
        "the static control averages about 30 m",
        f"control within ±{CONTROL_TOLERANCE_M:g} m of {CONTROL_NOMINAL_M:g} m",
        _c_control_30,
    ),
    (
        "in-range-vs-control",
        "cycles_in_range_vs_sigma",
        "Hot-Cold stays in range longer than "
        "the control for σ < 6; for higher σ standing still is better",
        "best SWS 3–7 above the control exactly for σ < 6",
        _c_in_range,
    ),
    (
        "beats-tri-halt",
        "cycles_in_halt_vs_sigma",
        "Hot-Cold reaches halt distance more often than trilateration for 0 < σ < 5",
        "every SWS 3–7 above trilateration at σ = 1–4",
        _c_beats_tri_halt,
    ),
    (
        "speed-sws3",
        "avg_distance_vs_speed",
        "at 18 km/h and σ = 2 the best SWS is 3",
        "lowest average distance at 18 km/h among SWS 1–10 is SWS 3",
        _c_speed,
    ),
    (
        "ekf-similar",
        "ekf_correct_vs_r",
        "EKF and window mean perform similarly",
        f"EKF within {EKF_TOLERANCE_PP:g} percentage points of the mean for at least half of "
        "the (σ, R) points",
        _c_ekf,
    ),
)


def evaluate_claims(figs: list[FigureData], preset: str) -> list[Claim]:
    """Check every claim on one preset's figures."""
    by_name = {f.name: f for f in figs if f.preset == preset}
    out = []
    for cid, figure, paper, criterion, check in CLAIMS:
        try:
            measured, holds = check(by_name)
            holds_v: bool | None = bool(holds)
        except (KeyError, ValueError, IndexError) as exc:
            measured, holds_v = f"not evaluated (missing data: {exc})", None
        out.append(Claim(cid, figure, paper, criterion, measured, holds_v, preset))
    return out
