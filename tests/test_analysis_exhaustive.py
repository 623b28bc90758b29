"""Exhaustive-simulation analysis (section 4.3) against a plain Python walk."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hotcold.analysis.exhaustive import CAPPED, run_exhaustive, walk_steps
from hotcold.errors import ConfigError

EXACT = {0: (1.0, 0.0), 90: (0.0, 1.0), 180: (-1.0, 0.0), 270: (0.0, -1.0)}


def cosd_sind(deg: int) -> tuple[float, float]:
    deg %= 360
    if deg in EXACT:
        return EXACT[deg]
    return math.cos(math.radians(deg)), math.sin(math.radians(deg))


def plain_walk(phi: int, beta: int, rho: float, tau: float, cap: int = 10_000) -> int:
    """Halt test first; unit step; rotate CCW by phi when strictly farther; stop at d <= tau."""
    cb, sb = cosd_sind(beta)
    tx, ty = rho * cb, rho * sb
    x = y = 0.0
    heading = 0
    d = math.hypot(tx, ty)
    if d <= tau:
        return 0
    for n in range(1, cap + 1):
        c, s = cosd_sind(heading)
        x, y = x + c, y + s
        d_new = math.sqrt((tx - x) ** 2 + (ty - y) ** 2)
        if d_new <= tau:
            return n
        if d_new > d:
            heading = (heading + phi) % 360
        d = d_new
    return -1


def test_walks_match_plain_loop() -> None:
    phis = np.array([121, 128, 135, 137, 143])
    betas = np.arange(0, 360, 13)
    rhos = np.array([10, 17, 46, 100])
    taus = np.array([1, 4, 10])
    got = walk_steps(phis, betas, rhos, taus)
    for i, p in enumerate(phis):
        for j, b in enumerate(betas):
            for k, r in enumerate(rhos):
                for m, t in enumerate(taus):
                    want = plain_walk(int(p), int(b), float(r), float(t))
                    assert got[i, j, k, m] == want, (p, b, r, t)


def test_reduced_means_match_plain_loop() -> None:
    res = run_exhaustive(134, 136, 0, 359, 10, 14, 2, 3)
    assert res.runs == 3 * 360 * 5 * 2
    for i, p in enumerate(range(134, 137)):
        for m, t in enumerate((2, 3)):
            steps = [plain_walk(p, b, r, t) for b in range(360) for r in range(10, 15)]
            assert res.mean[i, m] == pytest.approx(sum(steps) / len(steps), rel=1e-12)


def test_full_default_run_reproduces_paper() -> None:
    res = run_exhaustive()
    assert res.runs == 7_534_800
    assert int(res.capped.sum()) == 0
    assert res.best_phi == 135
    assert res.best_mean == pytest.approx(75.87639, abs=0.01)
    # "the closer a rotation angle is to 135 degrees, the fewer steps"
    per = res.per_phi_mean
    assert all(np.diff(per[: 135 - 121 + 1]) < 0) and all(np.diff(per[135 - 121 :]) > 0)


def test_conventions() -> None:
    # halt test before the first step: rho = tau gives 0 steps
    assert (
        walk_steps(np.array([135]), np.array([0]), np.array([10]), np.array([10]))[0, 0, 0, 0] == 0
    )
    # target straight ahead: rho - tau steps, no rotation
    assert (
        walk_steps(np.array([135]), np.array([0]), np.array([50]), np.array([3]))[0, 0, 0, 0] == 47
    )
    no_pre = walk_steps(
        np.array([135]), np.array([0]), np.array([10]), np.array([10]), halt_before_first_step=False
    )
    assert no_pre[0, 0, 0, 0] == 1
    # clockwise turns mirror beta: same mean over a full circle of beta
    a = walk_steps(np.array([135]), np.arange(360), np.arange(10, 30), np.array([2]))
    b = walk_steps(
        np.array([135]), np.arange(360), np.arange(10, 30), np.array([2]), clockwise=True
    )
    assert b.mean() == pytest.approx(a.mean(), rel=1e-3)


def test_non_converging_walks_are_counted() -> None:
    # phi = 180 walks back and forth along the x-axis: an off-axis target is never reached
    res = run_exhaustive(180, 180, 90, 90, 10, 10, 1, 1, max_steps=500)
    assert int(res.capped.sum()) == 1 and res.runs == 1
    assert math.isnan(res.per_phi_mean[0])
    steps = walk_steps(np.array([180]), np.array([90]), np.array([10]), np.array([1]), max_steps=50)
    assert steps[0, 0, 0, 0] == CAPPED


@pytest.mark.parametrize(
    "kwargs",
    [
        {"phi_min": 140, "phi_max": 130},
        {"phi_min": 0},
        {"tau_min": 0},
        {"rho_min": 50, "rho_max": 20},
        {"beta_max": 360},
        {"max_steps": 0},
    ],
)
def test_bad_parameters(kwargs: dict[str, int]) -> None:
    with pytest.raises(ConfigError):
        run_exhaustive(**kwargs)
