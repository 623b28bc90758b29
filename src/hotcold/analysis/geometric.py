"""Geometrical analysis of the rotation angle (paper section 4.1).

The robot steps from A to B (one step ``s``), finds itself farther from the target and
rotates counter-clockwise by phi; it steps to C, is farther again, rotates by phi and steps
to D. Being closer at A than at B puts the target left of the perpendicular bisector of AB
(the y-axis, A = (-s/2, 0), B = (s/2, 0)); being closer at B than at C puts it on B's side
of the perpendicular bisector of BC (the paper's "bisector AM", which passes through A at
120 degrees). The target area is the intersection of the two half-planes. The analysis asks
for which phi the third step lands strictly inside that area, i.e. for which phi the area is
reached in the fewest (three) steps; the paper gives 120 < phi < 144 degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hotcold.analysis._common import check_positive, write_csv
from hotcold.analysis.params import GeometricParams

__all__ = [
    "Construction",
    "construct",
    "geometric_json",
    "in_target_area",
    "run_geometric",
    "target_interval",
    "write_geometric_outputs",
]

_DEFAULT = GeometricParams()


@dataclass(frozen=True)
class Construction:
    """The points A, B, C, D of the three-step construction for one phi (degrees)."""

    phi: float
    step: float
    a: tuple[float, float]
    b: tuple[float, float]
    c: tuple[float, float]
    d: tuple[float, float]

    @property
    def bc_midpoint(self) -> tuple[float, float]:
        """The midpoint M of BC, on the second bisector."""
        return ((self.b[0] + self.c[0]) / 2, (self.b[1] + self.c[1]) / 2)


def construct(phi: float, step: float = _DEFAULT.step) -> Construction:
    """The three steps A->B, B->C, C->D with counter-clockwise rotations by ``phi`` degrees
    (checked by :class:`~hotcold.analysis.params.GeometricParams`)."""
    params = GeometricParams.checked(phis=(phi,), step=step)
    (phi,), step = params.phis, params.step
    p = math.radians(phi)
    a = (-step / 2, 0.0)
    b = (step / 2, 0.0)
    c = (b[0] + step * math.cos(p), b[1] + step * math.sin(p))
    d = (c[0] + step * math.cos(2 * p), c[1] + step * math.sin(2 * p))
    return Construction(phi, step, a, b, c, d)


def _margins(con: Construction, point: tuple[float, float]) -> tuple[float, float]:
    """Signed margins of ``point`` inside the two half-planes (both > 0: strictly inside).

    First: closer to A than to B, |PB|^2 - |PA|^2. Second: closer to B than to C,
    |PC|^2 - |PB|^2. Both are divided by the step to be lengths.
    """
    x, y = point

    def d2(q: tuple[float, float]) -> float:
        return (x - q[0]) ** 2 + (y - q[1]) ** 2

    return ((d2(con.b) - d2(con.a)) / con.step, (d2(con.c) - d2(con.b)) / con.step)


def in_target_area(con: Construction, point: tuple[float, float], tol: float = 1e-9) -> bool:
    """Whether ``point`` lies strictly inside the target area of the construction."""
    m1, m2 = _margins(con, point)
    return m1 > tol * con.step and m2 > tol * con.step


def _inside_margin(phi: float) -> float:
    con = construct(phi, 1.0)
    return min(_margins(con, con.d))


def target_interval(resolution_deg: float = 0.25, tol_deg: float = 1e-10) -> list[float]:
    """The interval (lo, hi) of counter-clockwise phi in (0, 180) for which D is strictly inside.

    A scan of phi at ``resolution_deg`` finds where the margin of D changes sign and each
    edge is refined by bisection to ``tol_deg``. (The mirror interval 360-hi..360-lo is the
    same construction with clockwise rotations.)
    """
    check_positive("resolution_deg", resolution_deg)
    grid = np.arange(resolution_deg, 180.0, resolution_deg)
    inside = np.array([_inside_margin(float(p)) > 0 for p in grid])
    if not inside.any():
        raise ValueError("no rotation angle reaches the target area in three steps")
    first = int(np.argmax(inside))
    last = len(inside) - 1 - int(np.argmax(inside[::-1]))

    def edge(outside: float, inner: float) -> float:
        while abs(inner - outside) > tol_deg:
            mid = (outside + inner) / 2
            if _inside_margin(mid) > 0:
                inner = mid
            else:
                outside = mid
        return (outside + inner) / 2

    lo_out = float(grid[first - 1]) if first > 0 else 1e-9
    hi_out = float(grid[last + 1]) if last + 1 < len(grid) else 180.0 - 1e-9
    return [edge(lo_out, float(grid[first])), edge(hi_out, float(grid[last]))]


def run_geometric(
    phis: tuple[float, ...] = _DEFAULT.phis, step: float = _DEFAULT.step
) -> dict[str, Any]:
    """Constructions for ``phis`` plus the computed interval and its closed form (the
    parameters checked by :class:`~hotcold.analysis.params.GeometricParams`).

    Closed form: D inside the second half-plane iff |DB| = 2s|cos(phi/2)| < s, i.e.
    phi > 120 deg; D left of the y-axis iff 1/2 + cos(phi) + cos(2 phi) < 0, i.e.
    cos(phi) > -(1 + sqrt 5)/4, phi < 144 deg.
    """
    p = GeometricParams.checked(phis=phis, step=step)
    cons = [construct(phi, p.step) for phi in p.phis]
    lo, hi = target_interval()
    return {
        "interval": [lo, hi],
        "closed_form": [
            math.degrees(math.acos(-0.5)),
            math.degrees(math.acos(-(1 + math.sqrt(5)) / 4)),
        ],
        "constructions": cons,
    }


def geometric_json(res: dict[str, Any]) -> dict[str, Any]:
    """The JSON summary of :func:`run_geometric`."""
    return {
        "analysis": "geometric",
        "interval_deg": [round(v, 9) for v in res["interval"]],
        "closed_form_deg": [round(v, 9) for v in res["closed_form"]],
        "paper_interval_deg": [120, 144],
        "constructions": [
            {
                "phi": c.phi,
                "step": c.step,
                "A": list(c.a),
                "B": list(c.b),
                "C": list(c.c),
                "D": list(c.d),
                "D_in_target_area": in_target_area(c, c.d),
                "D_margins": list(_margins(c, c.d)),
            }
            for c in res["constructions"]
        ],
    }


def _draw(ax: Any, con: Construction) -> None:
    s = con.step
    lim = 1.6 * s
    # target area: x < 0 and closer to B than to C
    xs, ys = np.meshgrid(np.linspace(-lim, lim, 400), np.linspace(-lim, lim, 400))
    m1 = xs < 0
    m2 = ((xs - con.c[0]) ** 2 + (ys - con.c[1]) ** 2) > (
        (xs - con.b[0]) ** 2 + (ys - con.b[1]) ** 2
    )
    ax.contourf(xs, ys, (m1 & m2).astype(float), levels=[0.5, 1.5], colors=["#c6dbef"])
    ax.axvline(0.0, color="grey", lw=1, ls="--")
    mx, my = con.bc_midpoint
    vx, vy = con.c[0] - con.b[0], con.c[1] - con.b[1]
    ax.plot([mx - 3 * vy, mx + 3 * vy], [my + 3 * vx, my - 3 * vx], color="grey", lw=1, ls=":")
    pts = [con.a, con.b, con.c, con.d]
    ax.plot([p[0] for p in pts], [p[1] for p in pts], "-o", color="k")
    for name, p in zip("ABCD", pts, strict=True):
        ax.annotate(name, p, textcoords="offset points", xytext=(5, 5))
    ax.annotate("M", (mx, my), textcoords="offset points", xytext=(5, -10), color="grey")
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_title(f"rotation angle {con.phi:g} deg")


def write_geometric_outputs(res: dict[str, Any], out: Path) -> list[Path]:
    """Write the construction figure (one panel per phi) and the points CSV under ``out``."""
    from hotcold.analysis.plotting import plt, save

    out = Path(out)
    cons: list[Construction] = res["constructions"]
    fig, axes = plt.subplots(1, len(cons), figsize=(5 * len(cons), 5), squeeze=False)
    for ax, con in zip(axes[0], cons, strict=True):
        _draw(ax, con)
    fig.suptitle("Three consecutive steps; shaded: target area")
    fig.tight_layout()
    paths = [save(fig, out / "geometric_construction.png")]
    rows = []
    for c in cons:
        for name, p in zip("ABCD", (c.a, c.b, c.c, c.d), strict=True):
            rows.append([c.phi, name, f"{p[0]:.9f}", f"{p[1]:.9f}"])
    paths.append(write_csv(out / "geometric_points.csv", ["phi", "point", "x", "y"], rows))
    lo, hi = res["interval"]
    paths.append(write_csv(out / "geometric_interval.csv", ["lo_deg", "hi_deg"], [[lo, hi]]))
    return paths
