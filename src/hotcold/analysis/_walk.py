"""The compiled fading-free Hot-Cold walk of the exhaustive analysis, with its never-halting proof.

One walk per (phi, beta, rho) serves every halt distance tau: the trajectory does not depend on
tau (tau only decides where it is cut), so the walk runs once, with the tau values in
descending order, and records for each the first step whose distance is <= tau. The arithmetic
is that of a separate walk per tau, so every step count is the same to the bit.

A walk that does not halt is classified, without running it to the cap, when one of two proofs
applies (see docs/analysis.md, "Walks that never converge"):

* **exact cycle**: the state (x, y, heading, last distance) repeats bit for bit. The walk is a
  deterministic function of that state, so it repeats the cycle forever and, since no state
  of the cycle halted, never halts.
* **closed orbit**: the heading repeats after ``L`` steps and the position is back within a
  hair (``ORBIT_TOL``). The ``L`` steps from the earlier visit are replayed: if every
  comparison of that period (each distance against the previous one, and against tau) has a
  margin larger than twice the largest deviation that the offset and floating-point rounding
  can build up before the step cap (a bound derived from the unit roundoff, see
  :func:`orbit_holds`), every later period makes the same decisions, so the walk cannot halt
  before the cap.

States are compared with Brent's cycle-finding scheme: the state is saved at steps 1, 2, 4,
8, ... and each step is compared with the saved one. A walk that is proven never to halt is
``NON_CONVERGING`` (-2); one that reaches the cap without a proof is ``CAPPED`` (-1).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

__all__ = ["CAPPED", "NON_CONVERGING", "ORBIT_TOL", "orbit_holds", "walk_kernel"]

CAPPED = -1
NON_CONVERGING = -2

#: position offset (per coordinate, step lengths) under which a return is replayed and checked
ORBIT_TOL = 1e-9
#: unit roundoff of IEEE binary64 (round to nearest)
_U = 2.0**-53
#: bound on the relative error of a computed distance sqrt(dx*dx + dy*dy), with dx = tx - x:
#: about 3.5 unit roundoffs; 16 leaves a wide margin
_DIST_REL = 16.0 * _U
#: parallel lanes; lane k takes every LANES-th walk, so each thread gets a fair share of the slow
#: walks (those near phi = 180 deg take thousands of steps)
LANES = 4096


@njit(cache=True)
def orbit_holds(
    x: float,
    y: float,
    h: int,
    d: float,
    period: int,
    off_x: float,
    off_y: float,
    tx: float,
    ty: float,
    turn: int,
    cos_t: np.ndarray,
    sin_t: np.ndarray,
    rotate_on_tie: bool,
    tau: float,
    steps_left: int,
) -> bool:  # pragma: no cover - compiled
    """True if a walk that came back to heading ``h`` after ``period`` steps cannot halt soon.

    ``(x, y, h, d)`` is the earlier state and ``(off_x, off_y)`` the computed offset of the
    later position from it; the ``period`` steps from the earlier state are replayed.

    Bound (u: unit roundoff, B: largest coordinate met, L: period, P: periods up to the cap):
    a rounded addition errs by at most ``u (B + 2)`` per coordinate, so while the later walk
    makes the replayed decisions, its position per step drifts from the replayed one by at
    most ``s = 4 u (B + 2)`` (two walks, both coordinates) beyond the offset; over P periods
    it stays within ``E = P (|off| + s + 2 L s) + 2 L s`` of it, and each computed distance
    (relative error below 16 u) within ``E + 16 u (2 Dmax + E)``. If every distance
    comparison of the period has a gap above twice that, and every distance exceeds ``tau``
    by more, the decisions repeat in every later period up to ``steps_left`` steps: no halt.
    """
    bmax = max(abs(x), abs(y), abs(tx), abs(ty))
    dmin = d
    dmax = d
    gap = math.inf
    prev = d
    for _ in range(period):
        x += cos_t[h]
        y += sin_t[h]
        dx = tx - x
        dy = ty - y
        dn = math.sqrt(dx * dx + dy * dy)
        gap = min(gap, abs(dn - prev))
        if dn > prev or (rotate_on_tie and dn == prev):
            h = (h + turn) % 360
        prev = dn
        bmax = max(bmax, abs(x), abs(y))
        dmin = min(dmin, dn)
        dmax = max(dmax, dn)
    step_slack = 2.0 * _U * (bmax + 2.0) * 2.0  # two rounded additions, both coordinates
    offset = math.sqrt(off_x * off_x + off_y * off_y) + step_slack
    periods = steps_left // period + 2
    e_max = periods * (offset + 2.0 * period * step_slack) + 2.0 * period * step_slack
    if not e_max < 1.0:  # B + 2 must bound the coordinates of every later walk position
        return False
    dist_err = e_max + _DIST_REL * (2.0 * dmax + e_max)  # both computed distances' rounding
    return gap > 2.0 * dist_err and dmin - tau > dist_err


@njit(cache=True)
def _walk(
    tx: float,
    ty: float,
    turn: int,
    taus_desc: np.ndarray,
    max_steps: int,
    cos_t: np.ndarray,
    sin_t: np.ndarray,
    halt_first: bool,
    rotate_on_tie: bool,
    steps: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """One walk; ``steps[k]`` gets the outcome for ``taus_desc[k]`` (descending halt distances)."""
    n_tau = taus_desc.size
    x = 0.0
    y = 0.0
    h = 0
    d = math.sqrt(tx * tx + ty * ty)
    k = 0
    if halt_first:
        while k < n_tau and d <= taus_desc[k]:
            steps[k] = 0
            k += 1
    # Brent: the saved state, the steps since it was saved, and the next save point
    sx, sy, sh, sd = x, y, h, d
    since = 0
    power = 1
    replayed = False
    n = 0
    outcome = CAPPED
    while k < n_tau and n < max_steps:
        x += cos_t[h]
        y += sin_t[h]
        n += 1
        dx = tx - x
        dy = ty - y
        dn = math.sqrt(dx * dx + dy * dy)
        while k < n_tau and dn <= taus_desc[k]:
            steps[k] = n
            k += 1
        if dn > d or (rotate_on_tie and dn == d):
            h = (h + turn) % 360
        d = dn
        since += 1
        if h == sh and abs(x - sx) <= ORBIT_TOL and abs(y - sy) <= ORBIT_TOL and k < n_tau:
            if x == sx and y == sy and d == sd:
                outcome = NON_CONVERGING  # exact cycle
                break
            if not replayed:
                replayed = True  # at most one replay per save point: the cost stays linear
                if orbit_holds(
                    sx,
                    sy,
                    sh,
                    sd,
                    since,
                    x - sx,
                    y - sy,
                    tx,
                    ty,
                    turn,
                    cos_t,
                    sin_t,
                    rotate_on_tie,
                    taus_desc[k],
                    max_steps - n,
                ):
                    outcome = NON_CONVERGING
                    break
        if since == power:
            sx, sy, sh, sd = x, y, h, d
            since = 0
            power *= 2
            replayed = False
    while k < n_tau:
        steps[k] = outcome
        k += 1


@njit(cache=True, parallel=True)
def walk_kernel(
    phis: np.ndarray,
    betas: np.ndarray,
    rhos: np.ndarray,
    taus_desc: np.ndarray,
    max_steps: int,
    cos_t: np.ndarray,
    sin_t: np.ndarray,
    halt_first: bool,
    rotate_on_tie: bool,
) -> np.ndarray:  # pragma: no cover - compiled
    """Outcomes, shape (phi, beta, rho, tau) with tau in the order of ``taus_desc``."""
    n_phi, n_beta, n_rho, n_tau = phis.size, betas.size, rhos.size, taus_desc.size
    out = np.empty((n_phi, n_beta, n_rho, n_tau), dtype=np.int32)
    n_jobs = n_phi * n_beta * n_rho
    lanes = min(LANES, n_jobs)
    for lane in prange(lanes):
        for job in range(lane, n_jobs, lanes):
            ip = job // (n_beta * n_rho)
            rest = job - ip * (n_beta * n_rho)
            ib = rest // n_rho
            ir = rest - ib * n_rho
            b = betas[ib] % 360
            _walk(
                rhos[ir] * cos_t[b],
                rhos[ir] * sin_t[b],
                phis[ip] % 360,
                taus_desc,
                max_steps,
                cos_t,
                sin_t,
                halt_first,
                rotate_on_tie,
                out[ip, ib, ir],
            )
    return out
