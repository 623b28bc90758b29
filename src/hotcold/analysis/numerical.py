"""Numerical analysis of the rotation angle (paper section 4.2, eq. 2-9).

For every integer rotation angle phi, target angle theta and deviation epsilon, the number
omega of fixed rotations such that omega*phi lands within theta +/- epsilon, solved as the
paper formulates it: kappa is the lowest non-negative integer, kappa in [0, phi], for which
the interval of eq. 3 contains an integer omega >= 0.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hotcold.analysis._common import write_csv
from hotcold.analysis.params import NumericalParams

__all__ = [
    "NumericalResult",
    "numerical_json",
    "rotations_required",
    "run_numerical",
    "write_numerical_outputs",
]

UNREACHABLE = -1

_DEFAULT = NumericalParams()


def rotations_required(phi: int, theta: np.ndarray, eps: np.ndarray) -> np.ndarray:
    """omega for integer ``phi`` and integer arrays ``theta``, ``eps`` (broadcast together).

    Returns an int64 array; ``UNREACHABLE`` (-1) where no kappa in [0, phi] admits an integer
    omega >= 0.
    """
    phi = NumericalParams.checked(phi_min=phi, phi_max=phi).phi_min
    theta_b, eps_b = np.broadcast_arrays(np.asarray(theta, np.int64), np.asarray(eps, np.int64))
    omega = np.full(theta_b.shape, UNREACHABLE, dtype=np.int64)
    todo = np.ones(theta_b.shape, dtype=bool)
    # eq. 8: kappa in [0, phi], kappa integer; consecutive kappa are tried, the first wins.
    for kappa in range(phi + 1):
        # eq. 3: (theta - eps + 360 kappa)/phi <= omega <= (theta + eps + 360 kappa)/phi
        low_num = theta_b - eps_b + 360 * kappa
        high_num = theta_b + eps_b + 360 * kappa
        # eq. 7: omega in Z* (non-negative integers); exact integer ceil / floor.
        lo = np.maximum(-((-low_num) // phi), 0)
        hi = high_num // phi
        hit = todo & (lo <= hi)
        omega[hit] = lo[hit]
        todo &= ~hit
        if not todo.any():
            break
    return omega


@dataclass(frozen=True)
class NumericalResult:
    """Outcome of :func:`run_numerical`.

    ``omega[i, j, k]`` is omega for ``phis[i]``, ``eps[j]``, ``thetas[k]`` (-1: unreachable);
    ``mean[i, j]`` is omega-bar (eq. 9) over theta, NaN where the cell is invalid.
    """

    phis: np.ndarray
    eps: np.ndarray
    thetas: np.ndarray
    omega: np.ndarray
    mean: np.ndarray
    invalid: np.ndarray
    per_phi_mean: np.ndarray
    valid_fraction: np.ndarray
    valid_eps_fraction: np.ndarray
    best_phi: int | None
    best_mean: float | None


def run_numerical(
    phi_min: int = _DEFAULT.phi_min,
    phi_max: int = _DEFAULT.phi_max,
    eps_min: int = _DEFAULT.eps_min,
    eps_max: int = _DEFAULT.eps_max,
    theta_min: int = _DEFAULT.theta_min,
    theta_max: int = _DEFAULT.theta_max,
    progress: Callable[[int, int], None] | None = None,
) -> NumericalResult:
    """Solve eq. 3 for every integer phi, epsilon and theta of the given inclusive ranges
    (checked by :class:`~hotcold.analysis.params.NumericalParams`: a ConfigError names the
    wrong one); ``progress(done, total)`` is called after each phi.

    A (phi, epsilon) cell is invalid when some theta is unreachable. Per phi, the overall
    mean is the mean of omega-bar over the valid epsilon cells; the valid fraction is the
    share of (theta, epsilon) trials that have a solution. The best phi (eq. 4) is the one
    with the lowest overall mean among those with no invalid trial.
    """
    p = NumericalParams.checked(
        phi_min=phi_min,
        phi_max=phi_max,
        eps_min=eps_min,
        eps_max=eps_max,
        theta_min=theta_min,
        theta_max=theta_max,
    )
    phis = np.arange(p.phi_min, p.phi_max + 1)
    eps = np.arange(p.eps_min, p.eps_max + 1)
    thetas = np.arange(p.theta_min, p.theta_max + 1)
    rows = []
    for i, phi in enumerate(phis):
        rows.append(rotations_required(int(phi), thetas[None, :], eps[:, None]))
        if progress is not None:
            progress(i + 1, phis.shape[0])
    omega = np.stack(rows)
    reached = omega != UNREACHABLE
    invalid = ~reached.all(axis=2)
    # eq. 9: omega-bar = sum_i omega_i / n over the n target angles.
    mean = np.where(invalid, np.nan, np.where(reached, omega, 0).mean(axis=2))
    with np.errstate(all="ignore"):
        per_phi = np.array([np.nanmean(row) if np.isfinite(row).any() else np.nan for row in mean])
    valid_fraction = reached.mean(axis=(1, 2))
    valid_eps_fraction = (~invalid).mean(axis=1)
    # eq. 4: phi = argmin omega-bar, among the phi with no invalid trial.
    full = ~invalid.any(axis=1)
    if full.any():
        idx = int(np.flatnonzero(full)[np.argmin(per_phi[full])])
        best_phi, best_mean = int(phis[idx]), float(per_phi[idx])
    else:
        best_phi, best_mean = None, None
    return NumericalResult(
        phis,
        eps,
        thetas,
        omega,
        mean,
        invalid,
        per_phi,
        valid_fraction,
        valid_eps_fraction,
        best_phi,
        best_mean,
    )


def _f(x: float) -> float | None:
    return None if not np.isfinite(x) else round(float(x), 6)


def numerical_json(res: NumericalResult) -> dict[str, Any]:
    """The JSON summary: per-phi mean and valid fraction, and the best phi."""
    return {
        "analysis": "numerical",
        "phi_range": [int(res.phis[0]), int(res.phis[-1])],
        "eps_range": [int(res.eps[0]), int(res.eps[-1])],
        "theta_range": [int(res.thetas[0]), int(res.thetas[-1])],
        "per_phi": [
            {
                "phi": int(p),
                "mean_rotations": _f(m),
                "valid_fraction": round(float(v), 6),
                "valid_eps_fraction": round(float(ve), 6),
            }
            for p, m, v, ve in zip(
                res.phis,
                res.per_phi_mean,
                res.valid_fraction,
                res.valid_eps_fraction,
                strict=True,
            )
        ],
        # phi with some unreachable (theta, epsilon) trial: eq. 4 leaves them out of the best
        "phis_with_unreachable_angles": [int(p) for p in res.phis[res.invalid.any(axis=1)]],
        "best_phi": res.best_phi,
        "best_mean_rotations": None if res.best_mean is None else round(res.best_mean, 6),
        "paper": {"best_phi": 139, "best_mean_rotations": 16.78},
    }


def write_numerical_outputs(res: NumericalResult, out: Path) -> list[Path]:
    """Write the heatmap, the per-phi figure and their CSVs under ``out``; return the paths."""
    from hotcold.analysis.plotting import heatmap, plt, save

    out = Path(out)
    paths = []
    header = ["phi"] + [f"eps_{int(e)}" for e in res.eps]
    rows = [
        [int(p)]
        + ["X" if res.invalid[i, j] else f"{res.mean[i, j]:.6f}" for j in range(res.eps.size)]
        for i, p in enumerate(res.phis)
    ]
    paths.append(write_csv(out / "rotations_heatmap.csv", header, rows))
    paths.append(
        write_csv(
            out / "rotations_per_phi.csv",
            ["phi", "mean_rotations", "valid_fraction", "valid_eps_fraction"],
            [
                [int(p), "" if not np.isfinite(m) else f"{m:.6f}", f"{v:.6f}", f"{ve:.6f}"]
                for p, m, v, ve in zip(
                    res.phis,
                    res.per_phi_mean,
                    res.valid_fraction,
                    res.valid_eps_fraction,
                    strict=True,
                )
            ],
        )
    )
    fig = heatmap(
        res.mean,
        [int(p) for p in res.phis],
        [str(int(e)) for e in res.eps],
        title="Mean rotations required (omega-bar); red: some theta unreachable",
        xlabel="deviation epsilon (deg)",
        ylabel="rotation angle phi (deg)",
        invalid=res.invalid,
        value_label="mean rotations required",
    )
    paths.append(save(fig, out / "rotations_heatmap.png"))
    fig, ax = plt.subplots(figsize=(8, 4))
    ms = 5 if res.phis.size <= 60 else 2.5
    ax.plot(res.phis, res.per_phi_mean, "o-", ms=ms, lw=1, color="tab:blue", label="mean rotations")
    if res.best_phi is not None:
        ax.plot(
            [res.best_phi],
            [res.best_mean],
            "*",
            ms=12,
            color="black",
            zorder=5,
            label=f"best phi with every trial valid: {res.best_phi} deg ({res.best_mean:.4f})",
        )
    ax.set_xlabel("rotation angle phi (deg)")
    ax.set_ylabel("overall mean rotations (valid epsilon)")
    ax2 = ax.twinx()
    ax2.bar(
        res.phis, 100 * res.valid_fraction, alpha=0.25, color="tab:orange", label="valid trials"
    )
    ax2.set_ylabel("valid trials (%)")
    ax2.set_ylim(0, 105)
    handles = ax.get_legend_handles_labels()[0] + ax2.get_legend_handles_labels()[0]
    ax.legend(handles=handles, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.17), ncol=3)
    ax.set_zorder(ax2.get_zorder() + 1)  # the line over the bars
    ax.patch.set_visible(False)
    ax.set_title("Rotations required and valid trials per rotation angle")
    fig.tight_layout()
    paths.append(save(fig, out / "rotations_per_phi.png"))
    return paths
