"""The claims' statistics on constructed sweep tables: verdicts follow the data.

A table is built from a known effect per setting plus a per-seed offset shared by every
setting of that seed (the common random numbers of the real sweep) plus a small independent
noise, so what each claim must say is known by construction.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from hotcold.experiments.claims import (
    BASELINES,
    Verdict,
    all_of,
    any_of,
    at_least,
    evaluate_claims,
    paired_interval,
)
from hotcold.experiments.figures import SIGMAS, SPEEDS, SWS_ALL

H, F, U, E = Verdict.HOLDS, Verdict.FAILS, Verdict.UNRESOLVED, Verdict.EQUIVALENT
CYCLES = 2000
KPIS = ("avg_distance_m", "cycles_in_range", "cycles_in_halt")


def table(
    effect,
    seeds: int = 12,
    noise: float = 0.2,
    shared: float = 40.0,
    eq1_shift: float = 0.0,
    first_seed: int = 1,
) -> pd.DataFrame:
    """``effect(policy, sws, sigma, speed, kpi)`` + a shared per-seed offset + noise; the
    trilateration rows twice, once per design, the eq.-1 design's shifted by ``eq1_shift``."""
    rng = np.random.default_rng(7 + first_seed)
    settings = [("hotcold", w, s, 7.2, None) for w in SWS_ALL for s in SIGMAS]
    settings += [("hotcold", w, 2.0, v, None) for w in SWS_ALL for v in SPEEDS if v != 7.2]
    settings += [("static", 4, s, 7.2, None) for s in SIGMAS]
    settings += [("trilateration", 4, s, 7.2, d) for d in BASELINES for s in SIGMAS]
    rows = []
    for seed in range(first_seed, first_seed + seeds):
        offset = shared * rng.standard_normal()
        for policy, sws, sigma, speed, design in settings:
            row = {
                "preset": "reference",
                "policy": policy,
                "design": design,
                "estimator": "mean",
                "sws": sws,
                "sigma_db": sigma,
                "robot_speed_kmh": speed,
                "phi_deg": 137.0,
                "cycles": CYCLES,
                "seed": seed,
                "point_key": f"{policy}-{design}-{sws}-{sigma:g}-{speed:g}",
            }
            for kpi in KPIS:
                base = effect(policy, sws, sigma, speed, kpi)
                base += eq1_shift if design == "static_lls" else 0.0
                row[kpi] = base + offset + noise * rng.standard_normal()
            rows.append(row)
    return pd.DataFrame(rows)


def claim(t: pd.DataFrame, claim_id: str, baseline: str = "static_lls", **kw):
    return next(
        c
        for c in evaluate_claims(t, "reference", **kw)
        if c.id == claim_id and c.baseline in ("", baseline)
    )


def verdict(t: pd.DataFrame, claim_id: str, baseline: str = "static_lls") -> Verdict | None:
    return claim(t, claim_id, baseline).verdict


def test_paired_interval_is_the_t_interval() -> None:
    v = np.array([1.0, 2.0, 4.0, 7.0])
    mean, lo, hi, n = paired_interval(v, 0.95)
    half = stats.t.ppf(0.975, 3) * v.std(ddof=1) / 2.0
    assert (
        (mean, n) == (3.5, 4)
        and lo == pytest.approx(3.5 - half)
        and hi == pytest.approx(3.5 + half)
    )
    assert paired_interval(np.array([2.0]))[1:3] == (-np.inf, np.inf)
    assert paired_interval(np.array([1.0, 1.0, np.nan]))[1:] == (1.0, 1.0, 2)


def test_three_valued_logic() -> None:
    assert all_of([H, H]) is H and all_of([H, U]) is U and all_of([U, F]) is F
    assert any_of([F, H]) is H and any_of([F, U]) is U and any_of([F, F]) is F
    assert at_least(2, [H, H, F]) is H and at_least(2, [H, F, F]) is F
    assert at_least(2, [H, U, F]) is U


def sws_distance(best: int, gap: float):
    def effect(policy, sws, sigma, speed, kpi):
        if policy != "hotcold":
            return 30.0
        return 20.0 + gap * abs(sws - best)

    return effect


@pytest.mark.parametrize(
    ("best", "gap", "noise", "expected"),
    [
        (5, 2.0, 0.2, H),  # clearly best inside 3–7
        (9, 2.0, 0.2, F),  # clearly best outside
        (7, 0.01, 3.0, U),  # SWS 7 and 8 indistinguishable at these seeds
    ],
)
def test_best_sws_claim_flips_with_the_data(best, gap, noise, expected) -> None:
    assert verdict(table(sws_distance(best, gap), noise=noise), "sws-distance") is expected


def test_pairing_uses_the_common_random_numbers() -> None:
    """A shared per-seed offset 100 times the effect does not hide it: the test is paired."""
    t = table(sws_distance(5, 0.5), shared=50.0, noise=0.1)
    assert verdict(t, "sws-distance") is H
    c = next(c for c in evaluate_claims(t, "reference") if c.id == "sws-distance")
    assert "SWS 5 − SWS" in c.key and "plausible best" in c.measured


def test_higher_is_better_for_cycles() -> None:
    def effect(policy, sws, sigma, speed, kpi):
        return 500.0 - 50.0 * abs(sws - 6) if kpi == "cycles_in_range" else 0.0

    assert verdict(table(effect), "sws-range") is H

    def worse(policy, sws, sigma, speed, kpi):
        return 500.0 + 50.0 * abs(sws - 6) if kpi == "cycles_in_range" else 0.0

    assert verdict(table(worse), "sws-range") is F


def test_speed_claim() -> None:
    def at18(best: int, gap: float):
        def effect(policy, sws, sigma, speed, kpi):
            return 10.0 + (gap * abs(sws - best) if speed == 18.0 else 0.0)

        return effect

    assert verdict(table(at18(3, 1.0)), "speed-sws3") is H
    assert verdict(table(at18(2, 1.0)), "speed-sws3") is F
    assert verdict(table(at18(3, 0.0), noise=2.0), "speed-sws3") is U


@pytest.mark.parametrize(("tri", "expected"), [(40.0, H), (10.0, F), (20.2, U)])
def test_beats_trilateration(tri, expected) -> None:
    def effect(policy, sws, sigma, speed, kpi):
        return {"hotcold": 20.0, "trilateration": tri, "static": 30.0}[policy]

    assert verdict(table(effect, noise=1.0), "beats-tri-distance") is expected


def test_trilateration_wins_only_at_sigma_zero() -> None:
    def effect(only0: bool):
        def f(policy, sws, sigma, speed, kpi):
            if policy == "trilateration":
                return 5.0 if (sigma == 0 or not only0) else 40.0
            return 20.0

        return f

    assert verdict(table(effect(True)), "tri-only-sigma0") is H
    assert verdict(table(effect(False)), "tri-only-sigma0") is F


@pytest.mark.parametrize(
    ("level", "noise", "expected"), [(30.5, 0.5, H), (40.0, 0.5, F), (32.9, 3.0, U)]
)
def test_control_about_30m(level, noise, expected) -> None:
    def effect(policy, sws, sigma, speed, kpi):
        return level if policy == "static" else 20.0

    # no shared offset here: the control's level itself is measured, not a difference
    assert verdict(table(effect, noise=noise, shared=0.0), "control-30m") is expected


def test_in_range_versus_control() -> None:
    def effect(cross: float):
        def f(policy, sws, sigma, speed, kpi):
            if kpi != "cycles_in_range":
                return 0.0
            if policy == "static":
                return 800.0
            return 800.0 + 100.0 * (cross - sigma)

        return f

    assert verdict(table(effect(5.5)), "in-range-vs-control") is H  # above for σ ≤ 5
    assert verdict(table(effect(3.5)), "in-range-vs-control") is F  # below already at σ = 4


def test_missing_data_is_not_evaluated() -> None:
    t = table(sws_distance(5, 1.0))
    c = next(c for c in evaluate_claims(t, "reference") if c.id == "ekf-similar")
    assert c.verdict is None and c.verdict_text == "not evaluated" and c.holds is None
    empty = evaluate_claims(t.iloc[:0], "reference", ["avg_distance_vs_sigma"])
    assert {c.figure for c in empty} == {"avg_distance_vs_sigma"}
    assert all(c.verdict is None for c in empty)


def test_a_tie_is_equivalent_not_unresolved() -> None:
    """SWS 1, 2 and 3 tie in cycles in halt (the rest worse): the best-in-3–6 claim cannot
    be decided by seeds, and with enough seeds it is equivalent within the margin."""

    def effect(policy, sws, sigma, speed, kpi):
        if kpi != "cycles_in_halt":
            return 0.0
        return 160.0 if sws <= 3 else 100.0

    c = claim(table(effect, seeds=40, noise=2.0), "sws-halt")
    assert c.verdict is E and c.verdict_text == "equivalent within ±10 cycles"
    assert {k.label for k in c.comparisons if k.equivalent} >= {"SWS 3 − SWS 1", "SWS 3 − SWS 2"}

    # a real gap of 30 cycles is no tie: SWS 1 is better, the claim does not hold
    def gap(policy, sws, sigma, speed, kpi):
        return (
            (190.0 if sws == 1 else 160.0 if sws <= 3 else 100.0)
            if kpi == "cycles_in_halt"
            else 0.0
        )

    assert verdict(table(gap, seeds=40, noise=2.0), "sws-halt") is F
    # too few seeds and too much noise: neither decided nor shown equivalent
    few = claim(table(effect, seeds=4, noise=20.0), "sws-halt")
    assert few.verdict is U and few.verdict_text == "not resolved at 4 seeds (budget spent)"


def test_comparative_claims_are_judged_against_each_baseline() -> None:
    """Hot-Cold 20 m, the strongest trilateration 10 m, the eq.-1 design 30 m further."""

    def effect(policy, sws, sigma, speed, kpi):
        return {"hotcold": 20.0, "trilateration": 10.0, "static": 30.0}[policy]

    t = table(effect, noise=1.0, eq1_shift=30.0)
    by = {c.baseline: c for c in evaluate_claims(t, "reference") if c.id == "beats-tri-distance"}
    assert set(by) == set(BASELINES)
    assert by["static_lls"].verdict is H and by["moving_lsq"].verdict is F
    # a claim without trilateration is judged once
    assert [c.baseline for c in evaluate_claims(t, "reference") if c.id == "control-30m"] == [""]


def test_deciding_keys_are_the_cells_of_open_comparisons() -> None:
    """Only the settings of the comparisons not resolved are offered more seeds."""

    def effect(policy, sws, sigma, speed, kpi):  # SWS 3 and 4 tie at the top, 7 far behind
        return 20.0 + (0.0 if sws in (3, 4) else 5.0 * abs(sws - 3)) if policy == "hotcold" else 30

    c = claim(table(effect, noise=1.0, seeds=6), "speed-sws3-of-3-7")
    assert c.verdict is U
    open_ = [k for k in c.comparisons if k.verdict is U]
    assert open_ and all("SWS 4" in k.label for k in open_)
    assert c.deciding_keys == {"hotcold-None-3-2-18", "hotcold-None-4-2-18"}


def test_the_speed_claim_has_one_row_per_reading() -> None:
    """SWS 2 is best over 1–10, SWS 3 best over 3–7: the two readings disagree."""

    def effect(policy, sws, sigma, speed, kpi):
        return 10.0 + (abs(sws - 2) if speed == 18.0 else 0.0)

    t = table(effect)
    assert verdict(t, "speed-sws3") is F and verdict(t, "speed-sws3-of-3-7") is H


def test_lower_noise_shorter_and_too_fast() -> None:
    def monotone(policy, sws, sigma, speed, kpi):
        return 10.0 + 3.0 * sigma + (5.0 if speed == 18.0 else 0.0)

    t = table(monotone)
    assert verdict(t, "lower-noise-shorter") is H
    assert verdict(t, "speed-too-fast") is H and verdict(t, "speed-too-fast-3-7") is H

    def dip(policy, sws, sigma, speed, kpi):  # distance drops from σ = 3 to 4; 18 km/h best
        return 10.0 + 3.0 * sigma - (8.0 if sigma >= 4 else 0.0) - (5.0 if speed == 18.0 else 0)

    t = table(dip)
    assert verdict(t, "lower-noise-shorter") is F and verdict(t, "speed-too-fast") is F


def test_all_in_range_at_sigma_zero() -> None:
    def effect(short: float):
        def f(policy, sws, sigma, speed, kpi):
            if kpi != "cycles_in_range":
                return 0.0
            return CYCLES - (short if (policy, sws) == ("hotcold", 7) else 0.0)

        return f

    # no shared offset: the share itself is measured, not a difference
    assert verdict(table(effect(0.0), shared=0.0, noise=1.0), "all-in-range-sigma0") is H
    assert verdict(table(effect(300.0), shared=0.0, noise=1.0), "all-in-range-sigma0") is F
