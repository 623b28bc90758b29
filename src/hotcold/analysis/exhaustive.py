"""Exhaustive-simulation analysis of the rotation angle (paper section 4.3).

For every integer rotation angle phi, target direction beta, target distance rho and halt
distance tau, the fading-free Hot-Cold walk is simulated and its steps are counted.

Conventions (the paper leaves them open; see docs/analysis.md for the alternatives):

* the robot starts at the origin heading along +x (beta is measured from that heading);
  the target sits at rho * (cos beta, sin beta); the step is one distance unit;
* the halt test is done first: a robot already within tau of the target takes 0 steps;
* each step moves the robot one unit along its heading; if the new distance is <= tau the
  walk stops (that step counts); otherwise, if the new distance is strictly larger than the
  previous one ("Cold"), the heading turns counter-clockwise by phi; equal distance is Hot;
* headings are whole degrees, and cos/sin come from a table that is exact at multiples of
  90 degrees (as MATLAB's cosd/sind);
* a walk that has not halted after ``max_steps`` steps is counted as capped (not converged)
  and reported; it is excluded from the means.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit, prange

from hotcold.analysis._common import check_int_range, write_csv
from hotcold.errors import ConfigError

__all__ = [
    "CAPPED",
    "ExhaustiveResult",
    "degree_table",
    "exhaustive_json",
    "run_exhaustive",
    "walk_steps",
    "write_exhaustive_outputs",
]

CAPPED = -1


def degree_table() -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of 0..359 whole degrees, exact at 0, 90, 180 and 270."""
    rad = np.deg2rad(np.arange(360, dtype=np.float64))
    cos, sin = np.cos(rad), np.sin(rad)
    for deg, (c, s) in {0: (1.0, 0.0), 90: (0.0, 1.0), 180: (-1.0, 0.0), 270: (0.0, -1.0)}.items():
        cos[deg], sin[deg] = c, s
    return cos, sin


@njit(cache=True, parallel=True)
def _kernel(
    phis: np.ndarray,
    betas: np.ndarray,
    rhos: np.ndarray,
    taus: np.ndarray,
    max_steps: int,
    cos_t: np.ndarray,
    sin_t: np.ndarray,
    halt_first: bool,
    rotate_on_tie: bool,
) -> np.ndarray:  # pragma: no cover - compiled
    n_phi, n_beta, n_rho, n_tau = phis.size, betas.size, rhos.size, taus.size
    out = np.empty((n_phi, n_beta, n_rho, n_tau), dtype=np.int32)
    for job in prange(n_phi * n_beta):
        ip = job // n_beta
        ib = job - ip * n_beta
        turn = phis[ip] % 360
        b = betas[ib] % 360
        for ir in range(n_rho):
            tx = rhos[ir] * cos_t[b]
            ty = rhos[ir] * sin_t[b]
            for it in range(n_tau):
                tau = taus[it]
                x = 0.0
                y = 0.0
                h = 0
                d = math.sqrt(tx * tx + ty * ty)
                n = 0
                if halt_first and d <= tau:
                    out[ip, ib, ir, it] = 0
                    continue
                done = False
                while n < max_steps:
                    x += cos_t[h]
                    y += sin_t[h]
                    n += 1
                    dx = tx - x
                    dy = ty - y
                    dn = math.sqrt(dx * dx + dy * dy)
                    if dn <= tau:
                        done = True
                        break
                    if dn > d or (rotate_on_tie and dn == d):
                        h = (h + turn) % 360
                    d = dn
                out[ip, ib, ir, it] = n if done else -1
    return out


def walk_steps(
    phis: np.ndarray,
    betas: np.ndarray,
    rhos: np.ndarray,
    taus: np.ndarray,
    *,
    max_steps: int = 10_000,
    halt_before_first_step: bool = True,
    rotate_on_tie: bool = False,
    clockwise: bool = False,
) -> np.ndarray:
    """Steps of every walk, shape (phi, beta, rho, tau); ``CAPPED`` (-1) where not halted.

    ``phis`` and ``betas`` are whole degrees; ``rhos`` and ``taus`` are in step lengths.
    """
    phis = np.ascontiguousarray(phis, dtype=np.int64)
    betas = np.ascontiguousarray(betas, dtype=np.int64)
    rhos = np.ascontiguousarray(rhos, dtype=np.float64)
    taus = np.ascontiguousarray(taus, dtype=np.float64)
    if max_steps < 1:
        raise ConfigError(f"max_steps must be >= 1, got {max_steps}")
    if not (np.isfinite(rhos).all() and np.isfinite(taus).all()):
        raise ConfigError("rho and tau must be finite")
    if (taus < 0).any() or (rhos < 0).any():
        raise ConfigError("rho and tau must be >= 0")
    cos_t, sin_t = degree_table()
    turn = (-phis) % 360 if clockwise else phis % 360
    return _kernel(
        turn,
        betas,
        rhos,
        taus,
        int(max_steps),
        cos_t,
        sin_t,
        bool(halt_before_first_step),
        bool(rotate_on_tie),
    )


@dataclass(frozen=True)
class ExhaustiveResult:
    """Outcome of :func:`run_exhaustive`: ``mean[i, k]`` is the mean steps for phi i, tau k."""

    phis: np.ndarray
    betas: np.ndarray
    rhos: np.ndarray
    taus: np.ndarray
    runs: int
    mean: np.ndarray
    per_phi_mean: np.ndarray
    capped: np.ndarray
    max_steps: int
    best_phi: int | None
    best_mean: float | None


def run_exhaustive(
    phi_min: int = 121,
    phi_max: int = 143,
    beta_min: int = 0,
    beta_max: int = 359,
    rho_min: int = 10,
    rho_max: int = 100,
    tau_min: int = 1,
    tau_max: int = 10,
    *,
    max_steps: int = 10_000,
    halt_before_first_step: bool = True,
    rotate_on_tie: bool = False,
) -> ExhaustiveResult:
    """Run every walk of the inclusive integer ranges and average the steps per (phi, tau).

    The per-phi overall mean is over all halted walks of that phi (equal to the mean of the
    tau column means when nothing is capped). The best phi has the lowest overall mean.
    """
    check_int_range("phi", phi_min, phi_max, minimum=1, maximum=359)
    check_int_range("beta", beta_min, beta_max, minimum=0, maximum=359)
    check_int_range("rho", rho_min, rho_max, minimum=1, maximum=1_000_000)
    check_int_range("tau", tau_min, tau_max, minimum=1, maximum=1_000_000)
    check_int_range("max_steps", max_steps, max_steps, minimum=1, maximum=10**9)
    phis = np.arange(phi_min, phi_max + 1)
    betas = np.arange(beta_min, beta_max + 1)
    rhos = np.arange(rho_min, rho_max + 1)
    taus = np.arange(tau_min, tau_max + 1)
    steps = walk_steps(
        phis,
        betas,
        rhos,
        taus,
        max_steps=max_steps,
        halt_before_first_step=halt_before_first_step,
        rotate_on_tie=rotate_on_tie,
    )
    ok = steps != CAPPED
    vals = np.where(ok, steps, 0).astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = vals.sum(axis=(1, 2)) / ok.sum(axis=(1, 2))
        per_phi = vals.sum(axis=(1, 2, 3)) / ok.sum(axis=(1, 2, 3))
    capped = (~ok).sum(axis=(1, 2, 3))
    if np.isfinite(per_phi).any():
        idx = int(np.nanargmin(per_phi))
        best_phi, best_mean = int(phis[idx]), float(per_phi[idx])
    else:  # every walk capped
        best_phi, best_mean = None, None
    return ExhaustiveResult(
        phis,
        betas,
        rhos,
        taus,
        int(steps.size),
        mean,
        per_phi,
        capped,
        int(max_steps),
        best_phi,
        best_mean,
    )


def exhaustive_json(res: ExhaustiveResult) -> dict[str, Any]:
    """The JSON summary of :func:`run_exhaustive`."""

    def f(x: float) -> float | None:
        return round(float(x), 6) if math.isfinite(x) else None

    return {
        "analysis": "exhaustive",
        "runs": res.runs,
        "capped_runs": int(res.capped.sum()),
        "max_steps": res.max_steps,
        "ranges": {
            "phi": [int(res.phis[0]), int(res.phis[-1])],
            "beta": [int(res.betas[0]), int(res.betas[-1])],
            "rho": [int(res.rhos[0]), int(res.rhos[-1])],
            "tau": [int(res.taus[0]), int(res.taus[-1])],
        },
        "per_phi": [
            {
                "phi": int(p),
                "mean_steps": f(m),
                "capped_runs": int(c),
                "mean_steps_per_tau": {
                    str(int(t)): f(v) for t, v in zip(res.taus, res.mean[i], strict=True)
                },
            }
            for i, (p, m, c) in enumerate(zip(res.phis, res.per_phi_mean, res.capped, strict=True))
        ],
        "best_phi": res.best_phi,
        "best_mean_steps": None if res.best_mean is None else round(res.best_mean, 6),
        "paper": {"best_phi": 135, "best_mean_steps": 75.87639, "runs": 7534800},
    }


def write_exhaustive_outputs(res: ExhaustiveResult, out: Path) -> list[Path]:
    """Write the phi x tau heatmap (last column: per-phi mean) and its CSV under ``out``."""
    from hotcold.analysis.plotting import heatmap, save

    out = Path(out)
    table = np.column_stack([res.mean, res.per_phi_mean])
    cols = [str(int(t)) for t in res.taus] + ["mean"]
    header = ["phi"] + [f"tau_{int(t)}" for t in res.taus] + ["mean", "capped_runs"]
    rows = [
        [int(p)] + [f"{v:.6f}" for v in table[i]] + [int(res.capped[i])]
        for i, p in enumerate(res.phis)
    ]
    paths = [write_csv(out / "steps_heatmap.csv", header, rows)]
    fig = heatmap(
        table,
        [int(p) for p in res.phis],
        cols,
        title="Mean steps required (last column: overall mean per phi)",
        xlabel="halt distance tau (step lengths)",
        ylabel="rotation angle phi (deg)",
        fmt="{:.2f}",
    )
    paths.append(save(fig, out / "steps_heatmap.png"))
    return paths
