"""Exhaustive-simulation analysis (section 4.3) against a plain Python walk."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hotcold.analysis._walk import orbit_holds
from hotcold.analysis.exhaustive import (
    CAPPED,
    NON_CONVERGING,
    degree_table,
    exhaustive_at,
    run_exhaustive,
    walk_steps,
)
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
    assert int(res.capped.sum()) == 0 and int(res.non_converging.sum()) == 0
    assert res.best_phi == 135
    assert res.best_mean == pytest.approx(75.87639, abs=0.01)
    assert round(res.best_mean, 6) == 75.876432  # the value documented in docs/analysis.md
    # "the closer a rotation angle is to 135 degrees, the fewer steps"
    per = res.per_phi_mean
    assert all(np.diff(per[: 135 - 121 + 1]) < 0) and all(np.diff(per[135 - 121 :]) > 0)


def test_whole_range_favours_90_over_135() -> None:
    """Outside the paper's 121-143, 90 deg needs fewer steps than 135 deg, and is the best of a
    10-degree scan of the whole range among the angles whose walks all halt."""
    scan = sorted(set(range(10, 351, 10)) | {89, 91, 135, 137, 271})
    res = exhaustive_at(scan)
    by = dict(zip(res.phis.tolist(), res.per_phi_mean.tolist(), strict=True))
    bad = dict(zip(res.phis.tolist(), (res.non_converging + res.capped).tolist(), strict=True))
    assert by[90] < by[135] < by[137]
    assert round(by[90], 6) == 68.507424  # the value documented in docs/analysis.md
    assert res.best_phi == 90
    # 89 and 271 deg have walks that never halt; 90..270 all halt; 180 oscillates on a line
    assert bad[89] > 0 and bad[271] > 0 and bad[180] > 0
    assert all(bad[p] == 0 for p in scan if 90 <= p <= 270 and p != 180)
    # the 90..270 mirror: clockwise 90 is counter-clockwise 270
    assert by[270] == pytest.approx(by[90], rel=1e-5)


def test_one_walk_serves_unsorted_and_repeated_taus() -> None:
    taus = np.array([5, 1, 5, 3, 10])
    args = (np.array([60, 137, 179]), np.arange(0, 360, 29), np.array([10, 37, 88]))
    together = walk_steps(*args, taus, max_steps=3000)
    for k, t in enumerate(taus):
        alone = walk_steps(*args, np.array([t]), max_steps=3000)
        assert np.array_equal(together[..., k], alone[..., 0])


def test_detection_against_plain_walk() -> None:
    """A walk flagged as never halting does not halt in a plain walk five times as long; a walk
    that halts is never flagged; one stopped at the cap has not halted by then."""
    cap = 2_000
    phis = np.array([5, 20, 45, 60, 89, 178, 180, 271, 300, 345])
    betas, rhos, taus = np.arange(0, 360, 53), np.array([10, 41]), np.array([1, 6])
    got = walk_steps(phis, betas, rhos, taus, max_steps=cap)
    outcomes = {"flagged": 0, "capped": 0, "halted": 0, "halted after the cap": 0}
    for (i, j, k, m), g in np.ndenumerate(got):
        plain = plain_walk(int(phis[i]), int(betas[j]), float(rhos[k]), float(taus[m]), 5 * cap)
        where = (phis[i], betas[j], rhos[k], taus[m])
        if g == NON_CONVERGING:
            outcomes["flagged"] += 1
            assert plain == -1, where
        elif g == CAPPED:
            outcomes["capped"] += 1
            assert plain == -1 or plain > cap, where
            outcomes["halted after the cap"] += plain > cap
        else:
            outcomes["halted"] += 1
            assert plain == g, where
    assert all(v > 0 for v in outcomes.values()), outcomes  # the sample meets every case


def test_exact_cycle_and_closed_orbit_are_flagged_early() -> None:
    # phi = 180: back and forth on the x-axis, the state repeats exactly
    assert (
        walk_steps(np.array([180]), np.array([90]), np.array([10]), np.array([1]), max_steps=50)[
            0, 0, 0, 0
        ]
        == NON_CONVERGING
    )
    # phi = 45: an octagon around the target that closes only up to rounding (offset ~1e-15)
    orbit = (np.array([45]), np.array([277]), np.array([49]), np.array([2]))
    assert walk_steps(*orbit)[0, 0, 0, 0] == NON_CONVERGING
    assert plain_walk(45, 277, 49.0, 2.0, cap=50_000) == -1


def test_orbit_proof_depends_on_the_horizon() -> None:
    """The closed-orbit proof holds for a horizon, not for ever: the same period is refused when
    the rounding could build up past its margins before the cap."""
    cos_t, sin_t = degree_table()
    tx, ty = 49 * cos_t[277], 49 * sin_t[277]
    x = y = 0.0
    h = 0
    d = math.hypot(tx, ty)
    states = []
    for _ in range(4000):  # run into the orbit, recording the states
        x, y = x + cos_t[h], y + sin_t[h]
        dn = math.sqrt((tx - x) ** 2 + (ty - y) ** 2)
        if dn > d:
            h = (h + 45) % 360
        d = dn
        states.append((x, y, h, d))
    first, later = states[-33], states[-1]  # two periods of 16 steps apart
    assert first[2] == later[2] and abs(first[0] - later[0]) < 1e-9
    args = (*first, 32, later[0] - first[0], later[1] - first[1], tx, ty, 45, cos_t, sin_t, False)
    assert orbit_holds(*args, 2.0, 10_000)
    assert not orbit_holds(*args, 2.0, 10**17)  # too far: rounding could close any margin
    assert not orbit_holds(*args, first[3] + 1.0, 10_000)  # the halt distance is reached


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
    assert res.runs == 1 and int(res.non_converging.sum()) == 1 and int(res.capped.sum()) == 0
    assert math.isnan(res.per_phi_mean[0]) and res.best_phi is None
    # phi = 178 converges, but after the cap: capped, not flagged
    res = run_exhaustive(178, 178, 246, 246, 67, 67, 2, 2, max_steps=10_000)
    assert int(res.capped.sum()) == 1 and int(res.non_converging.sum()) == 0
    assert plain_walk(178, 246, 67.0, 2.0, cap=20_000) > 10_000


@pytest.mark.parametrize(
    "kwargs",
    [
        {"phi_min": 140, "phi_max": 130},
        {"phi_min": 0},
        {"tau_min": 0},
        {"rho_min": 50, "rho_max": 20},
        {"beta_max": 360},
        {"max_steps": 0},
        {"phi_max": 360},
    ],
)
def test_bad_parameters(kwargs: dict[str, int]) -> None:
    with pytest.raises(ConfigError):
        run_exhaustive(**kwargs)


@pytest.mark.parametrize("phis", [[], [0], [121, 121], [120.5], [360]])
def test_bad_phi_lists(phis: list) -> None:
    with pytest.raises(ConfigError):
        exhaustive_at(phis)
