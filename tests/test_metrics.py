"""The metrics stage: KPI bookkeeping and the scoring of Hot/Cold indications."""

from __future__ import annotations

import numpy as np
import pytest

from hotcold.policies.decision import (
    COLD,
    HOT,
    NO_INDICATION,
    WINDOW_CLOSED_FIRST,
    WINDOW_CLOSED_SECOND,
    WINDOW_OPEN,
    WINDOW_UNUSED,
)
from hotcold.sim import SimConfig, simulate
from hotcold.sim.metrics import (
    METRICS_DTYPE,
    METRICS_PARAMS_DTYPE,
    after_step,
    book_cycle,
    pack_metrics,
)


def test_an_indication_is_correct_when_it_agrees_with_the_true_change() -> None:
    m = np.zeros(1, dtype=METRICS_DTYPE)
    # a window of two readings at 10 m and 12 m (mean 11), then one at 13 m and 15 m (14):
    # the robot fell behind, so "cold" is correct and "hot" is not
    after_step(m[0], 10.0, False, WINDOW_OPEN, NO_INDICATION)
    after_step(m[0], 12.0, False, WINDOW_CLOSED_FIRST, NO_INDICATION)
    after_step(m[0], 13.0, False, WINDOW_OPEN, NO_INDICATION)
    after_step(m[0], 15.0, False, WINDOW_CLOSED_SECOND, COLD)
    assert (m["decisions"][0], m["correct_decisions"][0]) == (1, 1)
    assert m["true_first"][0] == 11.0 and m["true_second"][0] == 14.0
    after_step(m[0], 9.0, False, WINDOW_CLOSED_FIRST, NO_INDICATION)
    after_step(m[0], 20.0, True, WINDOW_CLOSED_SECOND, HOT)  # 9 m -> 20 m: hot is wrong
    assert (m["decisions"][0], m["correct_decisions"][0]) == (2, 1)
    # a missing reading neither enters a window nor is scored; halts are counted
    after_step(m[0], 50.0, True, WINDOW_UNUSED, NO_INDICATION)
    assert m["window_true_n"][0] == 0 and m["cycles_in_halt"][0] == 2


@pytest.mark.parametrize("preset", ["reference", "paper"])
def test_without_fading_every_indication_of_sws_1_is_correct(preset: str) -> None:
    """At σ = 0 and SWS 1 a reading is a strictly decreasing function of the distance at
    which it was taken, so each comparison tells exactly whether the robot fell behind."""
    cfg = SimConfig.preset(preset, radio={"sigma_db": 0.0}, policy={"sws": 1})
    runs = simulate(cfg, range(1, 6)).runs
    assert (runs.decisions > 100).all()
    assert (runs.correct_decisions == runs.decisions).all()


def test_with_fading_some_indications_are_wrong_and_more_so_for_small_windows() -> None:
    base = SimConfig.reference(radio={"sigma_db": 4.0})
    runs = simulate([base.with_(policy={"sws": w}) for w in (1, 8)], range(1, 11)).runs
    rate = runs.groupby("config").apply(lambda g: g.correct_decisions.sum() / g.decisions.sum())
    assert 0.5 < rate[0] < rate[1] < 1.0


def test_reference_bookkeeping_skips_cycle_0_and_lags_in_range_by_two() -> None:
    m = np.zeros(1, dtype=METRICS_DTYPE)
    p = np.zeros(1, dtype=METRICS_PARAMS_DTYPE)
    p["range_m"] = 10.0
    p["skip_first_distance"] = 1
    p["in_range_lag"] = 2
    reads = [20.0, 30.0, 5.0, 40.0]
    starts = [1.0, 20.0, 30.0, 5.0]
    for k, (d0, d_read) in enumerate(zip(starts, reads, strict=True)):
        book_cycle(m[0], p[0], k, d0)
        after_step(m[0], d_read, False, WINDOW_UNUSED, NO_INDICATION)
    assert m["sum_distance_m"][0] == 20.0 + 30.0 + 5.0  # cycle 0 left out
    # cycles 0, 1: no reading two cycles back (in range); 2: 20 m (out); 3: 30 m (out)
    assert m["cycles_in_range"][0] == 2
    p["skip_first_distance"] = 0
    p["in_range_lag"] = 0
    m2 = np.zeros(1, dtype=METRICS_DTYPE)
    for k, d0 in enumerate(starts):
        book_cycle(m2[0], p[0], k, d0)
    assert m2["sum_distance_m"][0] == sum(starts)
    assert m2["cycles_in_range"][0] == 2  # 1 m and 5 m


def test_pack_metrics_fills_the_record_by_field() -> None:
    ref = SimConfig.reference().metrics  # the published simulator's bookkeeping
    rec = pack_metrics(ref, 31.5)
    assert rec.dtype == METRICS_PARAMS_DTYPE and rec.shape == ()
    assert rec["range_m"] == 31.5
    assert rec["skip_first_distance"] == 1 and rec["in_range_lag"] == 2
    plain = pack_metrics(SimConfig.paper().metrics, 40.0)
    assert (plain["skip_first_distance"], plain["in_range_lag"]) == (0, 0)
