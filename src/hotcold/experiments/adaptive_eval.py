"""Evaluation of adaptive Hot-Cold against every fixed SWS (``docs/adaptive.md``).

Three comparisons, all with common random numbers (every policy on the same seeds, which
are not the seeds the shipped table was tuned on):

per condition
    σ × robot speed: adaptive Hot-Cold (the package's table) against fixed SWS 1..10 at
    φ = 137° (the paper's); the best fixed SWS of the condition and the paired 95 %
    interval of adaptive's difference from it.
average over conditions
    each policy's average distance averaged over every condition.
non-stationary fading
    a σ schedule (time) and a shadowing zone (place), adaptive against every fixed SWS.

``python -m hotcold.experiments.adaptive_eval [--seeds N] [--cycles N]`` prints the tables
as Markdown.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

from hotcold.experiments.tune import paired_ci
from hotcold.sim import SimConfig, simulate

__all__ = ["compare", "nonstationary_scenarios", "per_condition"]

FIXED_SWS = tuple(range(1, 11))
PHI_DEG = 137.0


def compare(base: SimConfig, seeds: Sequence[int], sws: Sequence[int] = FIXED_SWS) -> dict:
    """Adaptive and fixed-SWS Hot-Cold on ``base``: per-seed average distances, the best
    fixed SWS and the paired interval of adaptive minus it."""
    cfgs = [base.with_(policy={"name": "adaptive"})]
    cfgs += [base.with_(policy={"name": "hotcold", "sws": s, "phi_deg": PHI_DEG}) for s in sws]
    res = simulate(cfgs, list(seeds))
    v = res.columns["avg_distance_m"].reshape(len(cfgs), len(seeds))
    means = v.mean(axis=1)
    b = int(np.argmin(means[1:])) + 1
    m, lo, hi = paired_ci(v[0] - v[b])
    return {
        "adaptive": float(means[0]),
        "fixed": {s: float(means[i + 1]) for i, s in enumerate(sws)},
        "best_sws": sws[b - 1],
        "best": float(means[b]),
        "diff": m,
        "ci": (lo, hi),
    }


def per_condition(
    sigmas: Sequence[float], speeds: Sequence[float], seeds: Sequence[int], cycles: int
) -> list[dict]:
    out = []
    for v in speeds:
        for s in sigmas:
            base = SimConfig.paper(cycles=cycles, radio={"sigma_db": s}, robot={"speed_kmh": v})
            out.append({"sigma_db": s, "speed_kmh": v, **compare(base, seeds)})
    return out


def nonstationary_scenarios(cycles: int) -> dict[str, SimConfig]:
    """The two non-stationary cases of the evaluation."""
    third = cycles // 3
    schedule = SimConfig.paper(
        cycles=cycles,
        radio={
            "sigma_schedule": [
                {"cycles": third, "sigma_db": 1.0},
                {"cycles": third, "sigma_db": 5.0},
                {"cycles": cycles - 2 * third, "sigma_db": 2.0},
            ]
        },
    )
    zone = SimConfig.paper(
        cycles=cycles,
        radio={
            "sigma_db": 1.0,
            "shadow_zones": [{"x0": -1e4, "y0": -1e4, "x1": 50.0, "y1": 1e4, "sigma_db": 6.0}],
        },
    )
    return {
        "schedule 1 → 5 → 2 dB (thirds of the run)": schedule,
        "zone: σ 6 dB west of x = 50 m, 1 dB east": zone,
    }


def _markdown(rows: list[dict], ns: dict[str, dict]) -> str:
    lines = [
        "| σ [dB] | robot [km/h] | adaptive [m] | best fixed SWS | its distance [m] | "
        "adaptive − best, 95 % CI [m] | verdict |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lo, hi = r["ci"]
        verdict = "better" if hi < 0 else ("within CI" if lo <= 0 else "worse")
        lines.append(
            f"| {r['sigma_db']:g} | {r['speed_kmh']:g} | {r['adaptive']:.2f} | {r['best_sws']} | "
            f"{r['best']:.2f} | {r['diff']:+.2f} [{lo:+.2f}, {hi:+.2f}] | {verdict} |"
        )
    lines.append("")
    avg_a = np.mean([r["adaptive"] for r in rows])
    lines.append("| policy | distance averaged over all conditions [m] |")
    lines.append("|---|---|")
    lines.append(f"| adaptive | {avg_a:.2f} |")
    for s in FIXED_SWS:
        lines.append(f"| SWS {s} | {np.mean([r['fixed'][s] for r in rows]):.2f} |")
    lines.append("")
    for name, r in ns.items():
        lo, hi = r["ci"]
        fixed = ", ".join(f"{s}: {v:.2f}" for s, v in r["fixed"].items())
        lines.append(
            f"- {name}: adaptive {r['adaptive']:.2f} m; fixed SWS {fixed}; best fixed SWS "
            f"{r['best_sws']}; adaptive − best {r['diff']:+.2f} m, 95 % CI [{lo:+.2f}, {hi:+.2f}]"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=40)
    ap.add_argument("--first-seed", type=int, default=1001)
    ap.add_argument("--cycles", type=int, default=2000)
    args = ap.parse_args(argv)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    rows = per_condition(range(7), (3.6, 7.2, 10.8, 14.4, 18.0), seeds, args.cycles)
    ns = {k: compare(c, seeds) for k, c in nonstationary_scenarios(args.cycles).items()}
    print(_markdown(rows, ns))


if __name__ == "__main__":
    main()
