"""JSON summary, CSV tables and figures of the exhaustive analysis (:mod:`.exhaustive`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from hotcold.analysis._common import write_csv
from hotcold.analysis.exhaustive import ExhaustiveResult

__all__ = ["angle_ranges", "exhaustive_json", "write_exhaustive_outputs"]


def angle_ranges(phis: np.ndarray | list[int]) -> str:
    """Whole-degree angles as compact ranges, e.g. ``1-89, 180, 271-359`` ("none" if empty)."""
    values = sorted(int(p) for p in phis)
    if not values:
        return "none"
    parts, start, prev = [], values[0], values[0]
    for v in values[1:] + [None]:
        if v is not None and v == prev + 1:
            prev = v
            continue
        parts.append(f"{start}" if start == prev else f"{start}-{prev}")
        if v is not None:
            start = prev = v
    return ", ".join(parts)


def _halted(res: ExhaustiveResult) -> np.ndarray:
    per_phi_runs = res.runs // len(res.phis)
    return per_phi_runs - res.non_converging - res.capped


def exhaustive_json(res: ExhaustiveResult) -> dict[str, Any]:
    """The JSON summary of :func:`~hotcold.analysis.exhaustive.run_exhaustive`."""

    def f(x: float) -> float | None:
        return round(float(x), 6) if math.isfinite(x) else None

    halted = _halted(res)
    return {
        "analysis": "exhaustive",
        "runs": res.runs,
        "halted_runs": int(halted.sum()),
        "non_converging_runs": int(res.non_converging.sum()),
        "capped_runs": int(res.capped.sum()),
        "max_steps": res.max_steps,
        "ranges": {
            "phi": [int(res.phis.min()), int(res.phis.max())],
            "beta": [int(res.betas[0]), int(res.betas[-1])],
            "rho": [int(res.rhos[0]), int(res.rhos[-1])],
            "tau": [int(res.taus[0]), int(res.taus[-1])],
        },
        "phis": [int(p) for p in res.phis],
        "non_converging_phis": [int(p) for p in res.phis[res.non_converging > 0]],
        "capped_phis": [int(p) for p in res.phis[res.capped > 0]],
        "per_phi": [
            {
                "phi": int(p),
                "mean_steps": f(m),
                "halted_runs": int(h),
                "non_converging_runs": int(nc),
                "capped_runs": int(c),
                "mean_steps_per_tau": {
                    str(int(t)): f(v) for t, v in zip(res.taus, res.mean[i], strict=True)
                },
            }
            for i, (p, m, h, nc, c) in enumerate(
                zip(res.phis, res.per_phi_mean, halted, res.non_converging, res.capped, strict=True)
            )
        ],
        "best_phi": res.best_phi,
        "best_mean_steps": None if res.best_mean is None else round(res.best_mean, 6),
        "best_among": "phi whose walks all halt",
        "paper": {"best_phi": 135, "best_mean_steps": 75.87639, "runs": 7534800},
    }


def write_exhaustive_outputs(res: ExhaustiveResult, out: Path) -> list[Path]:
    """Write the phi x tau heatmap, the per-phi figure and their CSVs under ``out``."""
    from hotcold.analysis.plotting import heatmap, save

    out = Path(out)
    table = np.column_stack([res.mean, res.per_phi_mean])
    cols = [str(int(t)) for t in res.taus] + ["mean"]
    header = (
        ["phi"]
        + [f"tau_{int(t)}" for t in res.taus]
        + ["mean", "non_converging_runs", "capped_runs"]
    )
    rows = [
        [int(p)] + [f"{v:.6f}" for v in table[i]] + [int(res.non_converging[i]), int(res.capped[i])]
        for i, p in enumerate(res.phis)
    ]
    paths = [write_csv(out / "steps_heatmap.csv", header, rows)]
    fig = heatmap(
        table,
        [int(p) for p in res.phis],
        cols,
        title="Mean steps of the halted walks (last column: mean per phi; red: none halted)",
        xlabel="halt distance tau (step lengths)",
        ylabel="rotation angle phi (deg)",
        fmt="{:.2f}",
        value_label="mean steps to halt",
    )
    paths.append(save(fig, out / "steps_heatmap.png"))
    halted = _halted(res)
    paths.append(
        write_csv(
            out / "steps_per_phi.csv",
            ["phi", "mean_steps", "halted_runs", "non_converging_runs", "capped_runs"],
            [
                [int(p), "" if not math.isfinite(m) else f"{m:.6f}", int(h), int(nc), int(c)]
                for p, m, h, nc, c in zip(
                    res.phis, res.per_phi_mean, halted, res.non_converging, res.capped, strict=True
                )
            ],
        )
    )
    paths.append(save(_per_phi_figure(res), out / "steps_per_phi.png"))
    return paths


def _per_phi_figure(res: ExhaustiveResult):
    from hotcold.analysis.plotting import plt

    per_phi_runs = res.runs // len(res.phis)
    fig, (ax, bx) = plt.subplots(
        2, 1, figsize=(9, 6), sharex=True, gridspec_kw={"height_ratios": [3, 1.3]}
    )
    phis = res.phis
    all_halt = (res.non_converging == 0) & (res.capped == 0)
    ax.plot(
        phis,
        res.per_phi_mean,
        "--",
        color="gray",
        lw=0.9,
        label="mean over the halted walks only (some walks do not halt)",
    )
    ax.plot(
        phis,
        np.where(all_halt, res.per_phi_mean, np.nan),
        "-",
        color="tab:blue",
        lw=1.4,
        label="mean steps (every walk halts)",
    )
    for mask, style, label in (
        (res.non_converging > 0, {"marker": "x", "color": "crimson"}, "walks proven never to halt"),
        (
            res.capped > 0,
            {"marker": "^", "mfc": "none", "color": "darkorange"},
            f"walks stopped at the cap ({res.max_steps:,} steps)",
        ),
    ):
        if mask.any():
            ax.plot(
                phis[mask],
                res.per_phi_mean[mask],
                ls="none",
                ms=5,
                label=f"phi with {label}",
                **style,
            )
    if res.best_phi is not None:
        ax.plot(
            [res.best_phi],
            [res.best_mean],
            "*",
            color="black",
            ms=12,
            label=f"best phi (all walks halt): {res.best_phi} deg, {res.best_mean:.2f} steps",
        )
    if np.nanmax(res.per_phi_mean) > 10 * np.nanmin(res.per_phi_mean):
        ax.set_yscale("log")
    ax.set_ylabel("mean steps to halt")
    ax.set_title(
        f"Exhaustive analysis: {res.runs:,} fading-free walks, static target\n"
        f"beta {int(res.betas[0])}-{int(res.betas[-1])} deg, rho {int(res.rhos[0])}-"
        f"{int(res.rhos[-1])}, tau {int(res.taus[0])}-{int(res.taus[-1])} step lengths",
        fontsize=10,
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    width = 0.8 * float(np.min(np.diff(phis))) if len(phis) > 1 else 0.8
    nc_pct = 100.0 * res.non_converging / per_phi_runs
    cap_pct = 100.0 * res.capped / per_phi_runs
    bx.bar(phis, nc_pct, width=width, color="crimson", label="never halt (proven)")
    bx.bar(phis, cap_pct, width=width, bottom=nc_pct, color="darkorange", label="stopped at cap")
    bx.set_ylabel("walks not halting [%]")
    bx.set_xlabel("rotation angle phi (deg)")
    bx.grid(True, alpha=0.3)
    bx.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return fig
