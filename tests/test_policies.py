"""Trilateration (eq. 1), the static control, and policy comparisons in the simulator."""

from __future__ import annotations

import numpy as np
import pytest

from hotcold.policies.trilateration import _on_range, lls_fix
from hotcold.sim import SimConfig, simulate


def lls_plain(anchors: np.ndarray) -> np.ndarray:
    """eq. 1 with numpy: x = (AᵀA)⁻¹Aᵀb after subtracting the last anchor's circle."""
    xk, yk, dk = anchors[-1]
    a = 2 * (anchors[:-1, :2] - [xk, yk])
    b = anchors[:-1, 0] ** 2 - xk**2 + anchors[:-1, 1] ** 2 - yk**2 - anchors[:-1, 2] ** 2 + dk**2
    return np.linalg.solve(a.T @ a, a.T @ b)


@pytest.mark.parametrize("seed", range(10))
def test_lls_fix_recovers_the_target_and_matches_plain_eq1(seed: int) -> None:
    rng = np.random.default_rng(seed)
    target = rng.uniform(-50, 50, 2)
    pos = rng.uniform(-10, 10, (int(rng.integers(3, 9)), 2))
    d = np.linalg.norm(pos - target, axis=1)
    anchors = np.column_stack([pos, d])
    ok, x, y = lls_fix(anchors, len(anchors), len(anchors) - 1)
    assert ok
    assert np.allclose([x, y], target, atol=1e-6)
    noisy = anchors.copy()
    noisy[:, 2] += rng.normal(0, 1.0, len(anchors))
    ok, x, y = lls_fix(noisy, len(noisy), len(noisy) - 1)
    assert ok
    assert np.allclose([x, y], lls_plain(noisy), atol=1e-6)


def test_lls_fix_rejects_collinear_anchors() -> None:
    pos = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])
    anchors = np.column_stack([pos, np.linalg.norm(pos - [5.0, -2.0], axis=1)])
    ok, _, _ = lls_fix(anchors, 4, 3)
    assert not ok


@pytest.mark.parametrize("seed", range(10))
def test_range_constraint_puts_the_fix_on_the_newest_range(seed: int) -> None:
    rng = np.random.default_rng(seed)
    ex, ey, x, y = rng.uniform(-100, 100, 4)
    d = float(rng.uniform(0.5, 100))
    ok, px, py = _on_range(ex, ey, x, y, d)
    assert ok
    assert np.hypot(px - x, py - y) == pytest.approx(d)
    # same bearing as the unconstrained fix
    assert np.arctan2(py - y, px - x) == pytest.approx(np.arctan2(ey - y, ex - x))
    assert not _on_range(x, y, x, y, d)[0]


@pytest.fixture(scope="module", params=["reference", "paper"])
def sigma0_runs(request):
    base = getattr(SimConfig, request.param)(radio={"sigma_db": 0.0})
    cfgs = [base.with_(policy={"name": n}) for n in ("hotcold", "trilateration", "static")]
    return base, simulate(cfgs, range(1, 21)).runs


def test_trilateration_follows_closely_without_fading(sigma0_runs) -> None:
    """The paper (section 5.1): without fading trilateration keeps every cycle in range."""
    base, runs = sigma0_runs
    tri = runs[runs.config == 1]
    assert (tri.cycles_in_range >= 0.99 * base.cycles).all()
    # never wanders off: its worst run stays far below the control's average distance
    control = runs[runs.config == 2].avg_distance_m.mean()
    assert tri.avg_distance_m.max() < 0.5 * control


def test_following_beats_standing_still_without_fading(sigma0_runs) -> None:
    base, runs = sigma0_runs
    mean = runs.groupby("config").mean()
    hotcold, tri, static = (mean.loc[i] for i in range(3))
    assert hotcold.avg_distance_m < 0.5 * static.avg_distance_m
    assert tri.avg_distance_m < static.avg_distance_m
    # both followers keep the target in range far more than the control
    assert hotcold.cycles_in_range > 0.9 * base.cycles
    assert hotcold.cycles_in_range > static.cycles_in_range
    assert tri.cycles_in_range > 0.8 * base.cycles
    assert tri.cycles_in_range > static.cycles_in_range


def test_static_robot_never_moves() -> None:
    cfg = SimConfig.paper(cycles=300, radio={"sigma_db": 2.0}, policy={"name": "static"})
    tr = simulate(cfg, [3], trajectories=True).trajectories[(0, 3)]
    assert tr.robot_x.nunique() == 1 and tr.robot_y.nunique() == 1
    assert not tr.moved.any()


def test_halt_threshold_given_in_dbm_overrides_the_distance() -> None:
    base = SimConfig.reference(cycles=400)
    never = simulate(base.with_(policy={"halt_dbm": 50.0}), [1]).runs.iloc[0]
    always = simulate(base.with_(policy={"halt_dbm": -200.0}), [1]).runs.iloc[0]
    assert never.cycles_in_halt == 0
    assert always.cycles_in_halt == 400 - 1  # all but the first cycle (window fill only)
