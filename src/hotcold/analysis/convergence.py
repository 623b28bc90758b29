"""Convergence analysis (paper section 4.4): Lemma 1 (Hot mode) and Lemma 2 (Cold mode).

Frame of Lemma 2 (the paper's convergence figure): the robot has just entered Cold mode at
C = (0, 0) heading along +x; the target P = (-t, r) is t behind C along the heading
(t > s/2 is the horizontal distance) and r is its signed vertical distance (positive on the
side the robot turns to). The robot turns counter-clockwise by phi and steps to
D = s (cos phi, sin phi); if still Cold it turns again and steps to
E = D + s (cos 2 phi, sin 2 phi).

Each of the three distance inequalities (eq. 13-15) is linear in r and is solved with SymPy
for the threshold r_k = a_k s + b_k t, with the direction of the inequality given by the
sign of the coefficient of r.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp
from scipy.optimize import brentq

from hotcold.analysis._common import write_csv
from hotcold.analysis.params import ConvergenceParams

__all__ = [
    "PRINTED_137",
    "LemmaCheck",
    "Thresholds",
    "check_lemmas",
    "convergence_json",
    "printed_phi",
    "symbolic_thresholds",
    "thresholds_at",
    "write_convergence_outputs",
]

#: The coefficients printed in the paper for phi = 137 deg: r1 (s, t), r2 (s, t), r3 (s, t).
PRINTED_137: dict[str, dict[str, float]] = {
    "r1": {"s": 0.7304, "t": -1.0649},
    "r2": {"s": 0.2294, "t": -0.0629},
    "r3": {"s": -0.8646, "t": 2.1251},
}

PHI, S, T, R = sp.symbols("phi s t r", real=True)

_DEFAULT = ConvergenceParams()


def _solve_linear_in_r(expr: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """For ``expr > 0`` with expr linear in r: (coefficient of r, threshold on r)."""
    expr = sp.expand(expr)
    coeff = sp.trigsimp(sp.factor(sp.diff(expr, R)))
    rest = sp.trigsimp(sp.factor(expr.subs(R, 0)))
    return coeff, sp.simplify(-rest / coeff)


@lru_cache(maxsize=1)
def symbolic_thresholds() -> dict[str, dict[str, sp.Expr]]:
    """The three Lemma 2 thresholds for symbolic phi, s, t, with their r coefficients.

    Returns ``{"r1": {"coeff": c, "threshold": T, "a": dT/ds, "b": dT/dt}, ...}``; the
    inequality is ``r > T`` where ``c > 0`` and ``r < T`` where ``c < 0``.
    """
    c = sp.Matrix([0, 0])
    p = sp.Matrix([-T, R])
    d = c + S * sp.Matrix([sp.cos(PHI), sp.sin(PHI)])
    e = d + S * sp.Matrix([sp.cos(2 * PHI), sp.sin(2 * PHI)])

    def dist2(u: sp.Matrix, v: sp.Matrix) -> sp.Expr:
        w = u - v
        return w[0] ** 2 + w[1] ** 2

    # eq. 13: CP > DP  <=>  CP^2 - DP^2 > 0 (approach right after the first rotation)
    # eq. 14: DP > EP  <=>  DP^2 - EP^2 > 0 (approach right after the second rotation)
    # eq. 15: CP > EP  <=>  CP^2 - EP^2 > 0 (net approach after the two rotations)
    ineqs = {
        "r1": dist2(c, p) - dist2(d, p),
        "r2": dist2(d, p) - dist2(e, p),
        "r3": dist2(c, p) - dist2(e, p),
    }
    out: dict[str, dict[str, sp.Expr]] = {}
    for name, expr in ineqs.items():
        coeff, thr = _solve_linear_in_r(expr)
        a = sp.simplify(sp.diff(thr, S))
        b = sp.simplify(sp.diff(thr, T))
        out[name] = {"inequality": expr, "coeff": coeff, "threshold": thr, "a": a, "b": b}
    for name in ("r2", "r3"):
        diff = out[name]["threshold"] - out["r1"]["threshold"]
        out[name]["minus_r1"] = sp.factor(sp.trigsimp(sp.simplify(diff)))
    return out


@dataclass(frozen=True)
class Thresholds:
    """The thresholds at one phi: ``coef[name] = (a, b)`` for r_k = a s + b t."""

    phi: float
    coef: dict[str, tuple[float, float]]
    relation: dict[str, str]
    r2_minus_r1: tuple[float, float]
    r3_minus_r1: tuple[float, float]
    r1_below_r2: bool
    r1_below_r3: bool
    lemma2_holds: bool
    formulas: dict[str, str]


def _positive_for_t_above_half_s(alpha: float, beta: float, tol: float = 1e-12) -> bool:
    """Whether alpha s + beta t > 0 for every s > 0 and t > s/2."""
    at_edge = alpha + beta / 2  # value per unit s at t = s/2
    return beta >= -tol and at_edge >= -tol and (beta > tol or at_edge > tol)


def thresholds_at(phi_deg: float) -> Thresholds:
    """Evaluate the symbolic thresholds at ``phi_deg`` and state Lemma 2's conclusion
    (``phi_deg`` checked by :class:`~hotcold.analysis.params.ConvergenceParams`: in (0, 360),
    not 90, 180 or 270, where the thresholds divide by zero)."""
    phi_deg = ConvergenceParams.checked(phi=phi_deg).phi
    sym = symbolic_thresholds()
    val = math.radians(phi_deg)
    coef: dict[str, tuple[float, float]] = {}
    relation: dict[str, str] = {}
    for name, d in sym.items():
        coef[name] = (float(d["a"].subs(PHI, val)), float(d["b"].subs(PHI, val)))
        c = float(d["coeff"].subs({PHI: val, S: 1.0}))
        relation[name] = ">" if c > 0 else ("<" if c < 0 else "undefined")
    d21 = (coef["r2"][0] - coef["r1"][0], coef["r2"][1] - coef["r1"][1])
    d31 = (coef["r3"][0] - coef["r1"][0], coef["r3"][1] - coef["r1"][1])
    below2 = _positive_for_t_above_half_s(*d21)
    below3 = _positive_for_t_above_half_s(*d31)
    # Lemma 2: approach after the first rotation iff r > r1; otherwise r <= r1 < r2 and
    # r <= r1 < r3, so the second rotation approaches and the net distance decreases.
    holds = (
        relation["r1"] == ">"
        and relation["r2"] == "<"
        and relation["r3"] == "<"
        and below2
        and below3
    )
    formulas = {name: str(d["threshold"]) for name, d in sym.items()}
    formulas.update({f"{n}-r1": str(sym[n]["minus_r1"]) for n in ("r2", "r3")})
    return Thresholds(phi_deg, coef, relation, d21, d31, below2, below3, holds, formulas)


def printed_phi() -> dict[str, float]:
    """The phi (deg, in (120, 180)) at which each printed coefficient is exactly attained."""
    sym = symbolic_thresholds()
    out: dict[str, float] = {}
    for name, pr in PRINTED_137.items():
        for var, key in (("s", "a"), ("t", "b")):
            f = sp.lambdify(PHI, sym[name][key], "math")
            grid = np.linspace(120.5, 179.5, 1181)
            vals = np.array([f(math.radians(g)) - pr[var] for g in grid])
            roots = [
                brentq(lambda x, f=f, v=pr[var]: f(math.radians(x)) - v, grid[i], grid[i + 1])
                for i in range(len(grid) - 1)
                if np.sign(vals[i]) != np.sign(vals[i + 1])
            ]
            if roots:
                out[f"{name}.{var}"] = float(min(roots, key=lambda x: abs(x - 137.0)))
    return out


@dataclass(frozen=True)
class LemmaCheck:
    """Simulated checks of Lemmas 1 and 2: cases where the conditions hold, and violations."""

    lemma1_cases: int
    lemma1_violations: int
    lemma2_cases: int
    lemma2_violations: int
    lemma2_first_rotation: int
    lemma2_second_rotation: int

    @property
    def checked_cases(self) -> int:
        """All cases where a lemma's conditions hold."""
        return self.lemma1_cases + self.lemma2_cases

    @property
    def violations(self) -> int:
        """All cases where a lemma's claim failed although its conditions held."""
        return self.lemma1_violations + self.lemma2_violations


def _lemma1(a: np.ndarray, h: np.ndarray, p: np.ndarray, s: np.ndarray) -> tuple[int, int]:
    """Lemma 1 (eq. 12): AO >= s/2 along the heading  =>  |BP| <= |AP| after one step."""
    ao = np.einsum("ij,ij->i", p - a, h)
    b = a + s[:, None] * h
    cond = ao >= s / 2
    dab = np.linalg.norm(b - p, axis=1) - np.linalg.norm(a - p, axis=1)
    scale = 1e-9 * (1 + np.linalg.norm(a - p, axis=1))
    return int(cond.sum()), int((cond & (dab > scale)).sum())


def _lemma2(
    c: np.ndarray, h: np.ndarray, p: np.ndarray, s: np.ndarray, phi: float, thr: Thresholds
) -> tuple[int, int, int, int]:
    """Lemma 2 in the frame of C: t > s/2  =>  approach after rotation 1 (r > r1) or 2."""
    perp = np.column_stack([-h[:, 1], h[:, 0]])
    rel = p - c
    t = -np.einsum("ij,ij->i", rel, h)
    r = np.einsum("ij,ij->i", rel, perp)
    cond = t > s / 2
    ph = math.radians(phi)

    def rot(v: np.ndarray, ang: float) -> np.ndarray:
        ca, sa = math.cos(ang), math.sin(ang)
        return np.column_stack([ca * v[:, 0] - sa * v[:, 1], sa * v[:, 0] + ca * v[:, 1]])

    d = c + s[:, None] * rot(h, ph)
    e = d + s[:, None] * rot(h, 2 * ph)
    cp, dp, ep = (np.linalg.norm(q - p, axis=1) for q in (c, d, e))
    tol = 1e-9 * (1 + cp)
    a1, b1 = thr.coef["r1"]
    first = r > a1 * s + b1 * t
    ok_first = dp < cp + tol
    ok_second = (ep < dp + tol) & (ep < cp + tol)
    viol = cond & np.where(first, ~ok_first, ~ok_second)
    return (
        int(cond.sum()),
        int(viol.sum()),
        int((cond & first).sum()),
        int((cond & ~first).sum()),
    )


def check_lemmas(
    phi: float = _DEFAULT.phi,
    cases: int = _DEFAULT.cases,
    walks: int = _DEFAULT.walks,
    walk_steps: int = _DEFAULT.walk_steps,
    target_step: float = _DEFAULT.target_step,
    seed: int = _DEFAULT.seed,
) -> LemmaCheck:
    """Check Lemmas 1 and 2 by simulation (fading-free, SWS = 1, random-walk target).

    Two sources of geometries: ``cases`` random robot poses, step sizes and target
    positions (each target displaced by a random walk of up to 50 steps from a random
    start), and the states met by ``walks`` Hot-Cold walks of ``walk_steps`` steps, with
    a target that makes a random-walk step of length ``target_step`` (in robot steps)
    every cycle. For every geometry the lemma's claim is evaluated against the target's
    position at the decision (the target's random-walk displacement has zero mean). Only
    cases where the lemma's conditions hold are counted. The parameters are checked by
    :class:`~hotcold.analysis.params.ConvergenceParams` (a ConfigError names the wrong one).
    """
    p = ConvergenceParams.checked(
        phi=phi, cases=cases, walks=walks, walk_steps=walk_steps, target_step=target_step, seed=seed
    )
    phi, cases, walks, walk_steps = p.phi, p.cases, p.walks, p.walk_steps
    target_step = p.target_step
    thr = thresholds_at(phi)
    rng = np.random.default_rng(p.seed)
    acc = np.zeros(6, dtype=np.int64)

    def heading(n: int) -> np.ndarray:
        a = rng.uniform(0, 2 * np.pi, n)
        return np.column_stack([np.cos(a), np.sin(a)])

    if cases:
        s = rng.uniform(0.2, 5.0, cases)
        robot = rng.uniform(-50, 50, (cases, 2))
        start = robot + rng.uniform(-20, 20, (cases, 2))
        k = rng.integers(0, 51, cases)
        walk = np.zeros((cases, 2))
        for j in range(50):
            walk += (k > j)[:, None] * heading(cases) * rng.uniform(0, 1, cases)[:, None]
        target = start + walk
        h = heading(cases)
        acc[0:2] += _lemma1(robot, h, target, s)
        acc[2:6] += _lemma2(robot, h, target, s, phi, thr)
    if walks:
        ph = math.radians(phi)
        x = np.zeros((walks, 2))
        hd = heading(walks)
        p = rng.uniform(-40, 40, (walks, 2))
        s = np.ones(walks)
        d_prev = np.linalg.norm(p - x, axis=1)
        alive = np.ones(walks, dtype=bool)
        for _ in range(walk_steps):
            idx = np.flatnonzero(alive)
            if idx.size == 0:
                break
            a, hh, pp, ss = x[idx], hd[idx], p[idx], s[idx]
            acc[0:2] += _lemma1(a, hh, pp, ss)
            nxt = a + ss[:, None] * hh
            entered_cold = np.linalg.norm(nxt - pp, axis=1) > np.linalg.norm(a - pp, axis=1)
            if entered_cold.any():
                m = entered_cold
                acc[2:6] += _lemma2(nxt[m], hh[m], pp[m], ss[m], phi, thr)
            x[idx] = nxt
            p[idx] += heading(idx.size) * target_step
            d_now = np.linalg.norm(p[idx] - x[idx], axis=1)
            cold = d_now > d_prev[idx]
            ca, sa = math.cos(ph), math.sin(ph)
            hx, hy = hd[idx, 0].copy(), hd[idx, 1].copy()
            hd[idx, 0] = np.where(cold, ca * hx - sa * hy, hx)
            hd[idx, 1] = np.where(cold, sa * hx + ca * hy, hy)
            d_prev[idx] = d_now
            alive[idx] = d_now > 1.0
    return LemmaCheck(*(int(v) for v in acc))


def convergence_json(thr: Thresholds, chk: LemmaCheck) -> dict[str, Any]:
    """The JSON summary: thresholds at phi, Lemma 2's conclusion, the simulated check."""
    fitted = printed_phi()
    mean_fit = float(np.mean(list(fitted.values()))) if fitted else float("nan")
    diffs = {
        f"{n}.{v}": round(thr.coef[n][i] - PRINTED_137[n][v], 6)
        for n in PRINTED_137
        for i, v in enumerate(("s", "t"))
    }
    out: dict[str, Any] = {"analysis": "convergence", "phi": thr.phi}
    for name in ("r1", "r2", "r3"):
        a, b = thr.coef[name]
        out[name] = {
            "s": round(a, 6),
            "t": round(b, 6),
            "relation": f"r {thr.relation[name]} {a:.4f}s {'+' if b >= 0 else '-'} {abs(b):.4f}t",
            "formula": thr.formulas[name],
        }
    out.update(
        {
            "r2_minus_r1": {
                "s": round(thr.r2_minus_r1[0], 6),
                "t": round(thr.r2_minus_r1[1], 6),
                "formula": thr.formulas["r2-r1"],
            },
            "r3_minus_r1": {
                "s": round(thr.r3_minus_r1[0], 6),
                "t": round(thr.r3_minus_r1[1], 6),
                "formula": thr.formulas["r3-r1"],
            },
            "r1_below_r2_for_t_gt_half_s": thr.r1_below_r2,
            "r1_below_r3_for_t_gt_half_s": thr.r1_below_r3,
            "lemma2_conclusion_holds": thr.lemma2_holds,
            "checked_cases": chk.checked_cases,
            "violations": chk.violations,
            "lemma1": {"cases": chk.lemma1_cases, "violations": chk.lemma1_violations},
            "lemma2": {
                "cases": chk.lemma2_cases,
                "violations": chk.lemma2_violations,
                "approach_after_first_rotation": chk.lemma2_first_rotation,
                "approach_after_second_rotation": chk.lemma2_second_rotation,
            },
            "paper_printed_137": PRINTED_137,
            "difference_from_printed": diffs if abs(thr.phi - 137.0) < 1e-9 else None,
            "printed_values_correspond_to_phi": {k: round(v, 4) for k, v in fitted.items()},
            "printed_values_phi_mean": round(mean_fit, 4),
        }
    )
    return out


def write_convergence_outputs(thr: Thresholds, chk: LemmaCheck, out: Path) -> list[Path]:
    """Write the threshold figure (r_k against t at s = 1) and the CSVs under ``out``."""
    from hotcold.analysis.plotting import plt, save

    out = Path(out)
    rows = [
        [name, thr.relation[name], f"{a:.9f}", f"{b:.9f}", thr.formulas[name]]
        for name, (a, b) in thr.coef.items()
    ]
    paths = [
        write_csv(
            out / "convergence_thresholds.csv", ["threshold", "relation", "s", "t", "formula"], rows
        ),
        write_csv(
            out / "convergence_check.csv",
            ["lemma", "cases", "violations"],
            [
                ["1", chk.lemma1_cases, chk.lemma1_violations],
                ["2", chk.lemma2_cases, chk.lemma2_violations],
            ],
        ),
    ]
    t = np.linspace(0.5, 5.0, 200)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, (a, b) in thr.coef.items():
        ax.plot(t, a + b * t, label=f"{name}: r {thr.relation[name]} {a:.4f}s {b:+.4f}t")
    ax.axvline(0.5, color="grey", ls=":", lw=1)
    ax.set_xlabel("horizontal distance t (step lengths, s = 1)")
    ax.set_ylabel("threshold on the vertical distance r")
    ax.set_title(f"Lemma 2 thresholds at phi = {thr.phi:g} deg")
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(save(fig, out / "convergence_thresholds.png"))
    return paths
