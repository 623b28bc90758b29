"""Numerical analysis (section 4.2) against plain brute-force loops."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hotcold.analysis.numerical import rotations_required, run_numerical
from hotcold.errors import ConfigError


def brute_omega(phi: int, theta: int, eps: int) -> int:
    """Eq. 2-8 literally: the lowest kappa in [0, phi] that admits an integer omega >= 0."""
    for kappa in range(phi + 1):
        # |omega - (theta + 360 kappa)/phi| <= eps/phi < 1 here (eps < phi): +/-2 is ample
        centre = (theta + 360 * kappa) // phi
        for omega in range(max(0, centre - 2), centre + 3):
            if theta - eps <= omega * phi - 360 * kappa <= theta + eps:
                return omega
    return -1


@pytest.mark.parametrize("phi", [121, 126, 135, 139, 140])
def test_rotations_match_brute_force(phi: int) -> None:
    thetas = np.arange(0, 360, 7)
    epss = np.array([0, 1, 4, 11, 22, 30])
    got = rotations_required(phi, thetas[None, :], epss[:, None])
    for j, e in enumerate(epss):
        for k, th in enumerate(thetas):
            assert got[j, k] == brute_omega(phi, int(th), int(e)), (phi, th, e)


def test_reduced_run_matches_brute_force_means_and_invalid_cells() -> None:
    res = run_numerical(130, 136, 0, 6)
    for i, phi in enumerate(range(130, 137)):
        for j, e in enumerate(range(0, 7)):
            omegas = [brute_omega(phi, th, e) for th in range(360)]
            if min(omegas) < 0:
                assert res.invalid[i, j]
                assert math.isnan(res.mean[i, j])
            else:
                assert not res.invalid[i, j]
                assert res.mean[i, j] == pytest.approx(sum(omegas) / 360)
        valid = [res.mean[i, j] for j in range(7) if not res.invalid[i, j]]
        if valid:
            assert res.per_phi_mean[i] == pytest.approx(sum(valid) / len(valid))


def test_paper_numbers_phi_139() -> None:
    res = run_numerical()
    assert res.best_phi == 139
    assert res.best_mean == pytest.approx(16.78, abs=0.005)
    # the heatmap legend of the paper: darkest 179.5 (eps = 0, phi coprime with 360), lightest 3
    assert np.nanmax(res.mean) == pytest.approx(179.5)
    assert round(float(np.nanmin(res.mean))) == 3
    # phi = 135 (gcd 45 with 360) reaches only multiples of 45: eps < 22 is invalid
    i = 135 - 121
    assert res.invalid[i, :22].all() and not res.invalid[i, 22:].any()
    # the phi with no invalid cell are those coprime with 360
    full = [int(p) for p, bad in zip(res.phis, res.invalid.any(axis=1), strict=True) if not bad]
    assert full == [p for p in range(121, 144) if math.gcd(p, 360) == 1]


def test_whole_range() -> None:
    """Every phi in 1..359 is solved; the best of eq. 4 is then no longer 139 deg."""
    res = run_numerical(1, 359)
    assert res.phis.tolist() == list(range(1, 360))
    # phi reaches only multiples of g = gcd(phi, 360): no epsilon <= 30 is valid when g > 60
    never_valid = [int(p) for p, v in zip(res.phis, res.valid_eps_fraction, strict=True) if v == 0]
    assert never_valid == [p for p in range(1, 360) if math.gcd(p, 360) > 60]
    assert all(np.isnan(res.per_phi_mean[p - 1]) for p in never_valid)
    full = [int(p) for p, bad in zip(res.phis, res.invalid.any(axis=1), strict=True) if not bad]
    assert full == [p for p in range(1, 360) if math.gcd(p, 360) == 1]
    means = {p: float(res.per_phi_mean[p - 1]) for p in full}
    assert res.best_phi == min(means, key=means.get)
    assert res.best_phi != 139 and res.best_mean < means[139]
    assert round(means[139], 4) == 16.7764  # the same as in the paper's range
    assert (res.best_phi, round(res.best_mean, 4)) == (203, 16.5347)  # docs/analysis.md


@pytest.mark.parametrize(
    "args", [(140, 130, 0, 30), (0, 10, 0, 30), (121, 143, 5, 2), (121, 360, 0, 1)]
)
def test_bad_ranges_raise(args: tuple[int, int, int, int]) -> None:
    with pytest.raises(ConfigError):
        run_numerical(*args)
