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
* a walk proven never to halt (an exact cycle of its state, or a closed orbit whose decisions
  have margins that rounding cannot close before the cap; see :mod:`hotcold.analysis._walk`)
  is counted as non-converging; one that has not halted after ``max_steps`` steps without such
  a proof is counted as capped. Both are reported per phi and excluded from the means.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from hotcold.analysis._common import check_phi_list
from hotcold.analysis._walk import CAPPED, NON_CONVERGING, walk_kernel
from hotcold.analysis.params import ExhaustiveParams
from hotcold.errors import ConfigError
from hotcold.fields import field_at

__all__ = [
    "CAPPED",
    "NON_CONVERGING",
    "ExhaustiveResult",
    "degree_table",
    "exhaustive_at",
    "run_exhaustive",
    "walk_steps",
]

_DEFAULT = ExhaustiveParams()
#: the most capped steps one compiled call of :func:`exhaustive_at` may take (walks of a
#: slice of directions times the cap): about 0.2 s on the 2-core development machine
CALL_STEPS = 400_000_000


def degree_table() -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of 0..359 whole degrees, exact at 0, 90, 180 and 270."""
    rad = np.deg2rad(np.arange(360, dtype=np.float64))
    cos, sin = np.cos(rad), np.sin(rad)
    for deg, (c, s) in {0: (1.0, 0.0), 90: (0.0, 1.0), 180: (-1.0, 0.0), 270: (0.0, -1.0)}.items():
        cos[deg], sin[deg] = c, s
    return cos, sin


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
    """Steps of every walk, shape (phi, beta, rho, tau).

    ``NON_CONVERGING`` (-2) where the walk is proven never to halt, ``CAPPED`` (-1) where it
    has not halted after ``max_steps`` steps without such a proof. ``phis`` and ``betas`` are
    whole degrees; ``rhos`` and ``taus`` are in step lengths.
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
    order = np.argsort(-taus, kind="stable")  # one walk serves every tau, largest first
    desc = walk_kernel(
        turn,
        betas,
        rhos,
        np.ascontiguousarray(taus[order]),
        int(max_steps),
        cos_t,
        sin_t,
        bool(halt_before_first_step),
        bool(rotate_on_tie),
    )
    steps = np.empty_like(desc)
    steps[..., order] = desc
    return steps


@dataclass(frozen=True)
class ExhaustiveResult:
    """Outcome of :func:`run_exhaustive`.

    ``mean[i, k]`` is the mean steps of the halted walks for ``phis[i]``, ``taus[k]``;
    ``per_phi_mean[i]`` the mean over every halted walk of ``phis[i]``; ``non_converging[i]``
    and ``capped[i]`` count its walks proven never to halt and those stopped at the cap.
    """

    phis: np.ndarray
    betas: np.ndarray
    rhos: np.ndarray
    taus: np.ndarray
    runs: int
    mean: np.ndarray
    per_phi_mean: np.ndarray
    non_converging: np.ndarray
    capped: np.ndarray
    max_steps: int
    best_phi: int | None
    best_mean: float | None


def run_exhaustive(
    phi_min: int = _DEFAULT.phi_min,
    phi_max: int = _DEFAULT.phi_max,
    beta_min: int = _DEFAULT.beta_min,
    beta_max: int = _DEFAULT.beta_max,
    rho_min: int = _DEFAULT.rho_min,
    rho_max: int = _DEFAULT.rho_max,
    tau_min: int = _DEFAULT.tau_min,
    tau_max: int = _DEFAULT.tau_max,
    *,
    max_steps: int = _DEFAULT.max_steps,
    halt_before_first_step: bool = True,
    rotate_on_tie: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> ExhaustiveResult:
    """Run every walk of the inclusive integer ranges and average the steps per (phi, tau).

    The per-phi overall mean is over all halted walks of that phi (equal to the mean of the
    tau column means when every walk halts). The best phi has the lowest overall mean among
    the phi whose walks all halt (None if no phi qualifies): the mean over the halted walks of
    a phi where some never halt counts only the easy cases and is not comparable. The ranges
    and the cap are checked by :class:`~hotcold.analysis.params.ExhaustiveParams` (a
    ConfigError names the wrong one).
    """
    p = ExhaustiveParams.checked(
        phi_min=phi_min,
        phi_max=phi_max,
        beta_min=beta_min,
        beta_max=beta_max,
        rho_min=rho_min,
        rho_max=rho_max,
        tau_min=tau_min,
        tau_max=tau_max,
        max_steps=max_steps,
    )
    return exhaustive_at(
        list(range(p.phi_min, p.phi_max + 1)),
        p.beta_min,
        p.beta_max,
        p.rho_min,
        p.rho_max,
        p.tau_min,
        p.tau_max,
        max_steps=p.max_steps,
        halt_before_first_step=halt_before_first_step,
        rotate_on_tie=rotate_on_tie,
        progress=progress,
    )


def exhaustive_at(
    phis: Sequence[int],
    beta_min: int = _DEFAULT.beta_min,
    beta_max: int = _DEFAULT.beta_max,
    rho_min: int = _DEFAULT.rho_min,
    rho_max: int = _DEFAULT.rho_max,
    tau_min: int = _DEFAULT.tau_min,
    tau_max: int = _DEFAULT.tau_max,
    *,
    max_steps: int = _DEFAULT.max_steps,
    halt_before_first_step: bool = True,
    rotate_on_tie: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> ExhaustiveResult:
    """:func:`run_exhaustive` for a list of distinct whole-degree angles within the bounds of
    :class:`~hotcold.analysis.params.ExhaustiveParams`' ``phi_min`` (1 to 359);
    ``progress(done, total)`` is called after each angle."""
    phi_arr = check_phi_list(phis, *field_at("phi-min", ExhaustiveParams).int_bounds())
    p = ExhaustiveParams.checked(
        phi_min=int(phi_arr.min()),
        phi_max=int(phi_arr.max()),
        beta_min=beta_min,
        beta_max=beta_max,
        rho_min=rho_min,
        rho_max=rho_max,
        tau_min=tau_min,
        tau_max=tau_max,
        max_steps=max_steps,
    )
    max_steps = p.max_steps
    betas = np.arange(p.beta_min, p.beta_max + 1)
    rhos = np.arange(p.rho_min, p.rho_max + 1)
    taus = np.arange(p.tau_min, p.tau_max + 1)
    # one angle at a time, and its directions in slices of at most CALL_STEPS capped steps
    # (the walks of a slice still run in parallel): Ctrl-C is honoured between slices, a
    # fraction of a second apart even at an angle whose walks all run to the cap, and the
    # caller can show progress after each angle. The walks are independent: slicing
    # changes no result
    steps = np.empty((phi_arr.shape[0], betas.shape[0], rhos.shape[0], taus.shape[0]), np.int32)
    per_beta = rhos.shape[0] * taus.shape[0] * max_steps
    width = max(1, CALL_STEPS // per_beta)
    for i in range(phi_arr.shape[0]):
        for b0 in range(0, betas.shape[0], width):
            steps[i, b0 : b0 + width] = walk_steps(
                phi_arr[i : i + 1],
                betas[b0 : b0 + width],
                rhos,
                taus,
                max_steps=max_steps,
                halt_before_first_step=halt_before_first_step,
                rotate_on_tie=rotate_on_tie,
            )[0]
        if progress is not None:
            progress(i + 1, phi_arr.shape[0])
    ok = steps >= 0
    vals = np.where(ok, steps, 0).astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = vals.sum(axis=(1, 2)) / ok.sum(axis=(1, 2))
        per_phi = vals.sum(axis=(1, 2, 3)) / ok.sum(axis=(1, 2, 3))
    never = (steps == NON_CONVERGING).sum(axis=(1, 2, 3))
    capped = (steps == CAPPED).sum(axis=(1, 2, 3))
    best_phi, best_mean = _best(phi_arr, per_phi, never + capped == 0)
    return ExhaustiveResult(
        phi_arr,
        betas,
        rhos,
        taus,
        int(steps.size),
        mean,
        per_phi,
        never,
        capped,
        int(max_steps),
        best_phi,
        best_mean,
    )


def _best(
    phis: np.ndarray, per_phi: np.ndarray, all_halt: np.ndarray
) -> tuple[int | None, float | None]:
    """The phi of lowest mean among those whose walks all halt (None if there is none)."""
    if not all_halt.any():
        return None, None
    idx = int(np.flatnonzero(all_halt)[np.argmin(per_phi[all_halt])])
    return int(phis[idx]), float(per_phi[idx])
