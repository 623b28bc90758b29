"""The testbed's claims: the statistics they rest on, scenario 1's ideal time, the verdict
rule on constructed iterations, the per-iteration table against the runner's metrics, and the
CLI's verdict lines."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from hotcold.experiments import testbed_claims as tb
from hotcold.experiments.claims import Claim, Verdict, verdict_columns
from hotcold.experiments.sequential import (
    binomial_interval,
    indistinguishable_from_best,
    least_plausible_p,
)
from hotcold.experiments.testbed_claims import PROGRAMS, REACH_M, TESTBED_CLAIMS, scenario1_bound


@pytest.mark.parametrize(("k", "n"), [(1, 4), (3, 4), (4, 4), (2, 7), (10, 10)])
def test_least_plausible_p_gives_k_of_n_exactly_five_percent(k: int, n: int) -> None:
    p = least_plausible_p(k, n)
    assert stats.binom.sf(k - 1, n, p) == pytest.approx(0.05, rel=1e-9)
    # below it k of n is rarer than 5 %, above it more common
    assert stats.binom.sf(k - 1, n, 0.99 * p) < 0.05 < stats.binom.sf(k - 1, n, 1.01 * p)


def test_least_plausible_p_known_values() -> None:
    assert least_plausible_p(4, 4) == pytest.approx(0.05**0.25)
    assert least_plausible_p(1, 1) == pytest.approx(0.05)
    assert least_plausible_p(0, 4) == 0.0
    with pytest.raises(ValueError):
        least_plausible_p(5, 4)


@pytest.mark.parametrize(("k", "n"), [(0, 20), (3, 20), (20, 20), (57, 100), (1, 1)])
def test_binomial_interval_is_clopper_pearson(k: int, n: int) -> None:
    share, lo, hi = binomial_interval(k, n, 0.95)
    ref = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    assert share == k / n
    assert lo == pytest.approx(ref.low, abs=1e-12) and hi == pytest.approx(ref.high, abs=1e-12)


def test_indistinguishable_from_best_is_the_paired_rule() -> None:
    """Against a plain paired t-interval written here: the best, and every setting whose
    difference from it is not significantly worse."""
    rng = np.random.default_rng(7)
    shared = rng.normal(0, 10, 30)  # a per-seed offset every setting shares
    per_seed = {
        "a": pd.Series(shared + 5.0 + rng.normal(0, 0.5, 30)),
        "b": pd.Series(shared + 5.1 + rng.normal(0, 0.5, 30)),
        "c": pd.Series(shared + 8.0 + rng.normal(0, 0.5, 30)),
    }
    level = 0.975
    got = indistinguishable_from_best(per_seed, True, level)
    best = min(per_seed, key=lambda k: per_seed[k].mean())
    want = []
    for k, v in per_seed.items():
        d = (v - per_seed[best]).to_numpy()
        half = stats.t.ppf(0.5 + level / 2, d.size - 1) * d.std(ddof=1) / math.sqrt(d.size)
        if k == best or d.mean() - half <= 0:
            want.append(k)
    assert got == want and "c" not in got and best in got
    # higher is better: the order flips
    assert indistinguishable_from_best(per_seed, False, level) == ["c"]


def test_scenario1_bound_by_hand() -> None:
    """The paper's set-up: (30, 35) heading 50° in the 35 m × 40 m hall, target (5, 5),
    10 km/h, SWS 4, 0.5 s cycles, turns of 5 cycles, φ 137°, halt 3 m."""
    b = scenario1_bound()
    h = math.radians(50.0)
    to_wall = min((40.0 - 35.0) / math.sin(h), (35.0 - 30.0) / math.cos(h))
    speed = 10 / 3.6
    driven = min(speed * 4.0, to_wall)
    at = (30 + driven * math.cos(h), 35 + driven * math.sin(h))
    d = math.hypot(at[0] - 5, at[1] - 5)
    assert b["driven_m"] == pytest.approx(to_wall)  # the wall stops it before 4 s are up
    assert b["decide_s"] == 4.0 and b["turn_s"] == 2.5
    assert b["ideal_s"] == pytest.approx(4.0 + 2.5 + (d - 3.0) / speed)
    assert b["phi_error_deg"] == pytest.approx(43.0)
    assert b["phi_pass_m"] == pytest.approx(d * math.sin(math.radians(43.0)))
    assert b["start_distance_m"] == pytest.approx(math.hypot(25, 30))
    # the target lies at 230.19°, the robot faces 50°: 180.19° apart, i.e. 179.81°
    towards = math.degrees(math.atan2(5 - 35, 5 - 30)) % 360
    assert b["start_heading_error_deg"] == pytest.approx(360 - (towards - 50))


def test_scenario1_bound_follows_the_configuration() -> None:
    """Without walls the robot drives the full 4 s; a slower robot and longer turns take
    longer; φ = 180° leaves no heading error."""
    from hotcold.testbed import scenario_config

    open_field = scenario1_bound(scenario_config(1, "normal", world=None, robot={"safety": "none"}))
    assert open_field["driven_m"] == pytest.approx(4.0 * 10 / 3.6)
    slow = scenario1_bound(scenario_config(1, "normal", robot={"speed_kmh": 5.0}))
    assert slow["ideal_s"] > scenario1_bound()["ideal_s"]
    straight = scenario1_bound(scenario_config(1, "normal", policy={"phi_deg": 180.0}))
    assert straight["phi_error_deg"] == 0.0 and straight["phi_pass_m"] == pytest.approx(0.0)


def _results(reach_s: dict[str, list[float]]) -> tb.TestbedResults:
    """Constructed iterations: per program, the times to reach (NaN: never) of every scenario
    and noise level; closest at the reach time, final distance 1 m if reached."""
    tables = {}
    for program, times in reach_s.items():
        v = np.asarray(times, dtype=float)
        reached = np.isfinite(v)
        t = pd.DataFrame(
            {
                "seed": np.arange(1, v.size + 1),
                **{f"reach_{r:g}m_s": v for r in REACH_M},
                "min_distance_m": np.where(reached, 1.0, 20.0),
                "min_distance_t_s": np.where(reached, v, 0.0),
                "final_distance_m": np.where(reached, 1.0, 20.0),
                "packets_lost": 0,
            }
        )
        for number in (1, 2, 3):
            for noise in ("normal", "elevated"):
                tables[(number, noise, program)] = t
    return tb.TestbedResults(tables, len(next(iter(reach_s.values()))), 60.0, 230.0, 120)


def test_testbed_verdicts_follow_the_constructed_iterations() -> None:
    n = 200
    always = [10.0] * n  # every iteration reaches at 10 s (before every deadline)
    never = [math.nan] * n
    claims = tb.testbed_claims(_results({"paper": always, "prototype": never}))
    by = {(c.id, c.preset): c for c in claims}
    # one claim per spec, program and reading of "reached"
    assert len(claims) == len(PROGRAMS) * sum(2 if s.per_reach else 1 for s in TESTBED_CLAIMS)
    for c in claims:
        if c.id.startswith("tb-s3-closest"):
            continue  # the closest approach at 10 s is not between 30 and 35 s
        expected = Verdict.HOLDS if c.preset == "testbed-paper" else Verdict.FAILS
        assert c.verdict is expected, (c.id, c.preset, c.measured)
    assert by[("tb-s3-closest", "testbed-paper")].verdict is Verdict.FAILS
    assert all(c.seeds == n for c in claims)


def test_a_share_at_the_bound_is_not_resolved() -> None:
    """A share right at the least plausible one of 4 of 4 (47.3 %) leaves the interval
    straddling the bound; a 3-of-4 claim (bound 24.9 %) holds with it."""
    n = 100
    k = round(n * least_plausible_p(4, 4))
    times = [10.0] * k + [math.nan] * (n - k)
    claims = tb.testbed_claims(_results({"paper": times}))
    by = {c.id: c for c in claims}
    assert by["tb-s1-reach-all-3m"].verdict is Verdict.UNRESOLVED
    assert by["tb-s1-reach-20s-3m"].verdict is Verdict.HOLDS
    assert "not resolved at 100 seeds" in by["tb-s1-reach-all-3m"].verdict_text
    assert tb.testbed_columns(claims).startswith("Algorithm 1: ")


def test_reach_at_5m_comes_no_later_than_at_3m() -> None:
    """On real iterations: within 3 m is within 5 m, so 5 m is reached no later (property)."""
    from hotcold.testbed import iteration_table

    t = iteration_table(1, "normal", list(range(1, 41)), reach_m=REACH_M)
    r3, r5 = t["reach_3m_s"].to_numpy(), t["reach_5m_s"].to_numpy()
    assert (np.isfinite(r5) | ~np.isfinite(r3)).all()
    both = np.isfinite(r3)
    assert (r5[both] <= r3[both]).all()
    assert (t["min_distance_m"] <= t["final_distance_m"]).all()


def test_iteration_table_agrees_with_the_runner() -> None:
    """The table's reach at 3 m, closest, final distance and packets lost are those of
    ``run_scenario``'s iterations (the same seeds, the same engine)."""
    from hotcold.testbed import iteration_table, run_scenario

    run = run_scenario(2, "elevated", iterations=6)
    t = iteration_table(2, "elevated", [1, 2, 3, 4, 5, 6], reach_m=(3.0,))
    for row, it in zip(t.itertuples(), run.iterations, strict=True):
        reach = it["time_to_reach_s"]
        assert (reach is None and math.isnan(row.reach_3m_s)) or reach == row.reach_3m_s
        assert row.min_distance_m == it["min_distance_m"]
        assert row.final_distance_m == it["final_distance_m"]
        assert row.packets_lost == it["packets_lost"]


def test_iteration_table_rejects_bad_input() -> None:
    from hotcold.errors import ConfigError
    from hotcold.testbed import iteration_table

    with pytest.raises(ConfigError, match="reach_m"):
        iteration_table(1, "normal", [1], reach_m=(0.0,))
    with pytest.raises(ConfigError, match="seeds"):
        iteration_table(1, "normal", [])


def _claim(cid: str, preset: str, baseline: str, verdict: Verdict) -> Claim:
    return Claim(cid, "f", "p", "c", verdict, 10, "m", preset=preset, baseline=baseline)


def test_verdict_columns_count_every_claim_per_model_and_baseline() -> None:
    H, F, U = Verdict.HOLDS, Verdict.FAILS, Verdict.UNRESOLVED
    claims = [
        _claim("plain", "reference", "", H),  # one verdict, counted under both baselines
        _claim("tri", "reference", "static_lls", H),
        _claim("tri", "reference", "moving_lsq", F),
        _claim("plain", "paper", "", U),
        _claim("tri", "paper", "static_lls", F),
        _claim("tri", "paper", "moving_lsq", F),
    ]
    assert verdict_columns(claims) == [
        "2 claims, reference model: against the paper's eq.-1 trilateration 2 hold; "
        "against the strongest 1 holds, 1 does not hold",
        "2 claims, paper's equation: against the paper's eq.-1 trilateration 1 does not hold, "
        "1 not resolved; against the strongest 1 does not hold, 1 not resolved",
    ]
