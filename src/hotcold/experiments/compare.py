"""Every follower side by side: Hot-Cold, trilateration, the particle filter, the RSS-gradient
follower, the optimised follower and the static control, under identical conditions, with what
each decision costs.

:func:`compare` runs one resumable sweep (``hotcold.experiments.sweep``) into
``DIR/compare.parquet``: in both radio models (the presets ``reference`` and ``paper``), every
follower over the fading σ = 0..6 dB at the default robot speed (7.2 km/h) and over the robot
speeds 3.6..18 km/h at σ = 2 dB, under two non-stationary fading cases and in the testbed's
hall (``SCENARIOS``), each over the same seeds. Runs of the same seed share the
target's path and the fading (common random numbers; the particle filter draws from a stream
of its own), so every follower is compared with Hot-Cold on the *paired* per-seed differences
of its KPI, with a Student-t 95 % interval over the seeds (``claims.paired_interval``; one
interval per cell, not simultaneous over the table).

Hot-Cold enters at its *best fixed SWS*: SWS 1..7 are all run, and per radio model the one
with the smallest average distance over the σ sweep is kept for every condition. It is
chosen on the same runs it is then scored on, which favours Hot-Cold slightly (a selection
effect the report states).

Costs, measured in this process through the compiled engine: per follower, the wall time of
``simulate`` per robot-cycle on one thread (target mobility, radio and metrics included; the
static control's value is that floor, and *net* is the follower's time above it), and the
memory per robot: the policy records (one union record for every policy) and the follower's
scratch buffer.

Outputs in ``DIR``: ``compare.md`` and ``compare.html`` (the report), ``figures/`` (PNG + PDF
of every figure, and the CSV of exactly its plotted series), ``compare-summary.csv`` (mean and
interval per follower and condition), ``compare-paired.csv`` (the paired differences),
``compare-costs.csv``, and the per-run table ``compare.parquet``.
"""

from __future__ import annotations

import json
import math
import shlex
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd

from hotcold.experiments.claims import paired_interval
from hotcold.experiments.grid import Grid, expand
from hotcold.experiments.sweep import run_sweep
from hotcold.provenance import provenance

__all__ = [
    "FOLLOWERS",
    "MODELS",
    "QUICK_SEEDS",
    "SCENARIOS",
    "SIGMAS",
    "SPEEDS",
    "CompareResult",
    "compare",
    "compare_grids",
    "follower_costs",
    "paired_table",
    "summary_table",
]

SIGMAS = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
SPEEDS = (3.6, 7.2, 10.8, 14.4, 18.0)
DEFAULT_SPEED = 7.2
SPEED_SIGMA = 2.0
HOTCOLD_SWS = tuple(range(1, 8))
MODELS = ("reference", "paper")
MODEL_NAMES = {"reference": "reference model", "paper": "paper's equation"}
QUICK_SEEDS = 5
DEFAULT_SEEDS = 30
LEVEL = 0.95
LOG = "provenance.jsonl"

HOTCOLD_BEST = "Hot-Cold (best fixed SWS)"
HOTCOLD_TUNED = "Hot-Cold tuned (per condition)"
HOTCOLD_ADAPTIVE = "adaptive Hot-Cold"
PHI_DEG = 137.0
#: the seeds start here: apart from the seeds adaptive Hot-Cold's table was tuned on
FIRST_SEED = 1001
#: non-stationary fading scenarios (``hotcold.experiments.adaptive_eval``), by short name
NONSTATIONARY = ("schedule", "zone")
#: the scenarios beside the stationary sweeps: those, and the testbed's hall (a world of
#: walls, the paper's avoidance rule, a target on random waypoints inside; ``HALL_SIGMA``)
SCENARIOS = (*NONSTATIONARY, "hall")
HALL_SIGMA = 3.0
#: the followers besides Hot-Cold: label -> policy overrides (their defaults otherwise)
FOLLOWERS = {
    "trilateration": {"name": "trilateration"},
    "particle filter": {"name": "particle_filter"},
    "gradient": {"name": "gradient"},
    # its shipped trained parameters (examples/06_learn_a_follower.py, trained on seeds
    # 1..40: apart from the comparison's, which start at FIRST_SEED)
    "optimised": {"name": "optimised"},
    "static": {"name": "static"},
}
_LABEL = {v["name"]: k for k, v in FOLLOWERS.items()} | {"adaptive": HOTCOLD_ADAPTIVE}
#: report and figure order
ORDER = (HOTCOLD_BEST, HOTCOLD_TUNED, HOTCOLD_ADAPTIVE, *FOLLOWERS)
STYLES = {
    HOTCOLD_BEST: {"color": "tab:blue", "marker": "o"},
    HOTCOLD_TUNED: {"color": "tab:cyan", "marker": "P", "ls": "--"},
    HOTCOLD_ADAPTIVE: {"color": "tab:orange", "marker": "X"},
    "trilateration": {"color": "tab:red", "marker": "s"},
    "particle filter": {"color": "tab:green", "marker": "^"},
    "gradient": {"color": "tab:purple", "marker": "v"},
    "optimised": {"color": "tab:brown", "marker": "*"},
    "static": {"color": "black", "marker": "D", "ls": ":"},
}
KPIS = {"avg_distance_m": ("average distance", "m"), "in_range_pct": ("cycles in range", "%")}


@dataclass
class CompareResult:
    """What :func:`compare` produced."""

    out_dir: Path
    report_md: Path
    report_html: Path
    pngs: list[Path]
    summary: pd.DataFrame
    paired: pd.DataFrame
    costs: pd.DataFrame
    best_sws: dict[str, int]
    rows: int
    seconds: float
    timings: dict[str, float] = field(default_factory=dict)


def has_adaptive() -> bool:
    """Whether this build has adaptive Hot-Cold (and with it the tuned table)."""
    from hotcold.policies.follower import follower_names

    return "adaptive" in follower_names()


def tuned_entries() -> dict[tuple[float, float], tuple[int, float]]:
    """Adaptive Hot-Cold's table as ``(σ, robot speed [km/h]) -> (SWS, φ)`` (0.5 s cycles)."""
    from hotcold.policies.adaptive_table import default_table

    return {
        (e.sigma_db, round(e.robot_step_m / 0.5 * 3.6, 6)): (e.sws, e.phi_deg)
        for e in default_table()
    }


def nonstationary_radio(cycles: int) -> dict[str, dict]:
    """The radio overrides of the non-stationary scenarios, by short name."""
    from hotcold.experiments.adaptive_eval import nonstationary_scenarios

    cfgs = list(nonstationary_scenarios(cycles).values())
    keep = ("sigma_db", "sigma_schedule", "shadow_zones")
    return {
        name: {k: v for k, v in c.radio.model_dump(mode="json").items() if k in keep}
        for name, c in zip(NONSTATIONARY, cfgs, strict=True)
    }


def compare_grids(
    seeds: Sequence[int], cycles: int | None = None, particles: int | None = None
) -> list[Grid]:
    """Every setting of the comparison (both radio models)."""
    common = {"preset": list(MODELS), "seeds": list(seeds), "cycles": cycles}
    others = [v["name"] for v in FOLLOWERS.values()]
    sig, spd = list(SIGMAS), list(SPEEDS)
    adaptive = has_adaptive()
    if adaptive:
        others = ["adaptive", *others]
    grids = [
        Grid(policy=["hotcold"], sws=list(HOTCOLD_SWS), sigma_db=sig, **common),
        Grid(
            policy=["hotcold"],
            sws=list(HOTCOLD_SWS),
            sigma_db=[SPEED_SIGMA],
            robot_speed_kmh=spd,
            **common,
        ),
    ]
    # the particle count is the particle filter's own option: its grids apart
    rest = [n for n in others if n != "particle_filter"]
    pf = {"policy": {"particles": particles}} if particles else {}
    for names, over in ((rest, {}), ([n for n in others if n not in rest], pf)):
        if names:
            grids.append(Grid(policy=names, sigma_db=sig, overrides=over, **common))
            grids.append(
                Grid(
                    policy=names,
                    sigma_db=[SPEED_SIGMA],
                    robot_speed_kmh=spd,
                    overrides=over,
                    **common,
                )
            )
    from hotcold.testbed.scenarios import hall_overrides

    hall = hall_overrides()
    grids.append(
        Grid(
            policy=["hotcold"],
            sws=list(HOTCOLD_SWS),
            sigma_db=[HALL_SIGMA],
            overrides=hall,
            **common,
        )  # fmt: skip
    )
    for names, over in ((rest, {}), ([n for n in others if n not in rest], pf)):
        if names:
            grids.append(
                Grid(policy=names, sigma_db=[HALL_SIGMA], overrides={**hall, **over}, **common)
            )
    if not adaptive:
        return grids
    conditions = [(s, DEFAULT_SPEED) for s in SIGMAS] + [(SPEED_SIGMA, v) for v in SPEEDS]
    table = tuned_entries()
    for s, v in dict.fromkeys(conditions):
        k, phi = table[(s, v)]
        grids.append(
            Grid(
                policy=["hotcold"],
                sws=[k],
                sigma_db=[s],
                robot_speed_kmh=[v],
                overrides={"policy": {"phi_deg": phi}},
                **common,
            )
        )
    for radio in nonstationary_radio(cycles or 2000).values():
        grids.append(
            Grid(policy=["hotcold"], sws=list(HOTCOLD_SWS), overrides={"radio": radio}, **common)
        )
        for names, over in ((rest, {}), ([n for n in others if n not in rest], pf)):
            if names:
                policy = over.get("policy", {})
                overrides = {"radio": radio, **({"policy": policy} if policy else {})}
                grids.append(Grid(policy=names, overrides=overrides, **common))
    return grids


def _scenario(t: pd.DataFrame) -> pd.Series:
    """``stationary``, or the scenario of each run (``SCENARIOS``)."""
    out = pd.Series("stationary", index=t.index)
    if "radio_sigma_schedule" in t:
        out[t["radio_sigma_schedule"] != "[]"] = "schedule"
        out[t["radio_shadow_zones"] != "[]"] = "zone"
    from hotcold.testbed.scenarios import HALL_HEIGHT_M, HALL_WIDTH_M

    # the hall's runs are the ones in its arena (the table keeps no column of the walls)
    hall = np.isclose(t["arena_width_m"], HALL_WIDTH_M) & np.isclose(
        t["arena_height_m"], HALL_HEIGHT_M
    )
    out[hall] = "hall"
    return out


def _prepare(table: pd.DataFrame) -> tuple[pd.DataFrame, dict[str, int]]:
    """Label every run with its follower: Hot-Cold at its best fixed SWS per model (φ = 137°,
    chosen on the stationary σ sweep), tuned Hot-Cold (the table's SWS and φ of the run's
    condition), and the others by policy. A run may serve two labels (a tuned setting that
    is also a fixed one)."""
    t = table.copy()
    t["in_range_pct"] = 100.0 * t["cycles_in_range"] / t["cycles"]
    t["scenario"] = _scenario(t)
    table_entries = tuned_entries() if has_adaptive() else {}
    best: dict[str, int] = {}
    keep = []
    for preset, g in t.groupby("preset", sort=False):
        hc = g[g["policy"] == "hotcold"]
        fixed = hc[np.isclose(hc["phi_deg"], PHI_DEG)]
        sweep = fixed[
            np.isclose(fixed["robot_speed_kmh"], DEFAULT_SPEED)
            & (fixed["scenario"] == "stationary")
        ]
        means = sweep.groupby("sws")["avg_distance_m"].mean()
        k = int(means.idxmin())
        best[str(preset)] = k
        keep.append(fixed[fixed["sws"] == k].assign(follower=HOTCOLD_BEST))
        if table_entries:
            stat = hc[hc["scenario"] == "stationary"]
            want = [
                table_entries.get((float(r.sigma_db), round(float(r.robot_speed_kmh), 6)))
                for r in stat.itertuples()
            ]
            hit = [
                w is not None and w[0] == r.sws and math.isclose(w[1], r.phi_deg)
                for w, r in zip(want, stat.itertuples(), strict=True)
            ]
            keep.append(stat[hit].assign(follower=HOTCOLD_TUNED))
        rest = g[g["policy"] != "hotcold"]
        keep.append(rest.assign(follower=rest["policy"].map(_LABEL)))
    return pd.concat(keep, ignore_index=True), best


def _conditions(t: pd.DataFrame) -> pd.DataFrame:
    """The runs of each axis: ``sigma_db`` (at the default speed), ``robot_speed_kmh`` (at
    σ = 2 dB), both with stationary fading, and ``fading`` (the non-stationary scenarios and
    the hall, ``x`` their index in ``SCENARIOS``)."""
    stat = t[t["scenario"] == "stationary"]
    on_sigma = stat[np.isclose(stat["robot_speed_kmh"], DEFAULT_SPEED)].assign(
        axis="sigma_db", x=lambda d: d["sigma_db"]
    )
    on_speed = stat[np.isclose(stat["sigma_db"], SPEED_SIGMA)].assign(
        axis="robot_speed_kmh", x=lambda d: d["robot_speed_kmh"]
    )
    moving = t[t["scenario"] != "stationary"]
    on_fading = moving.assign(
        axis="fading", x=moving["scenario"].map({n: float(i) for i, n in enumerate(SCENARIOS)})
    )
    return pd.concat([on_sigma, on_speed, on_fading], ignore_index=True)


def summary_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Mean and 95 % interval over the seeds per model, axis, condition and follower."""
    rows = []
    for (preset, axis, x, fol), g in runs.groupby(["preset", "axis", "x", "follower"]):
        row = {"preset": preset, "axis": axis, "x": x, "follower": fol, "seeds": len(g)}
        for kpi in KPIS:
            mean, lo, hi, _ = paired_interval(g[kpi].to_numpy(), LEVEL)
            row |= {kpi: mean, f"{kpi}_lo": lo, f"{kpi}_hi": hi}
        rows.append(row)
    return pd.DataFrame(rows)


def paired_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per-seed differences follower − Hot-Cold (best fixed SWS), same model and condition."""
    rows = []
    for (preset, axis, x), g in runs.groupby(["preset", "axis", "x"]):
        base = g[g["follower"] == HOTCOLD_BEST].set_index("seed")
        for fol, h in g[g["follower"] != HOTCOLD_BEST].groupby("follower"):
            h = h.set_index("seed")
            common = base.index.intersection(h.index)
            row = {"preset": preset, "axis": axis, "x": x, "follower": fol}
            for kpi in KPIS:
                d = h.loc[common, kpi].to_numpy() - base.loc[common, kpi].to_numpy()
                mean, lo, hi, n = paired_interval(d, LEVEL)
                row |= {f"{kpi}_diff": mean, f"{kpi}_lo": lo, f"{kpi}_hi": hi, "seeds": n}
            lo, hi = row["avg_distance_m_lo"], row["avg_distance_m_hi"]
            row["verdict"] = "closer" if hi < 0 else "farther" if lo > 0 else "not resolved"
            rows.append(row)
    return pd.DataFrame(rows)


def follower_costs(
    particles: int | None = None, cycles: int = 2000, repeats: int = 5
) -> pd.DataFrame:
    """Compute per reading through the engine (one thread) and memory per robot, per follower
    (Hot-Cold at SWS 4; the paper's preset, σ = 2 dB)."""
    import numba

    from hotcold.policies import gradient as gr
    from hotcold.policies import hotcold as hc
    from hotcold.policies import optimised as op
    from hotcold.policies import particle as pf
    from hotcold.policies import trilateration as tri
    from hotcold.sim import SimConfig, simulate

    own = {
        "hotcold": hc.PARAM_FIELDS + hc.STATE_FIELDS,
        "trilateration": tri.PARAM_FIELDS + tri.STATE_FIELDS,
        "particle_filter": pf.PARAM_FIELDS + pf.STATE_FIELDS,
        "gradient": gr.PARAM_FIELDS + gr.STATE_FIELDS,
        "optimised": op.PARAM_FIELDS + op.STATE_FIELDS,
        "static": [],
    }
    if has_adaptive():
        from hotcold.policies import adaptive as ad

        own["adaptive"] = hc.PARAM_FIELDS + hc.STATE_FIELDS + ad.PARAM_FIELDS + ad.STATE_FIELDS
    policies = {"Hot-Cold (SWS 4)": {"name": "hotcold", "sws": 4}}
    if has_adaptive():
        policies[HOTCOLD_ADAPTIVE] = {"name": "adaptive"}
    policies |= {k: dict(v) for k, v in FOLLOWERS.items()}
    if particles:
        policies["particle filter"]["particles"] = particles
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        cfgs = {
            label: SimConfig.paper(cycles=cycles, radio={"sigma_db": SPEED_SIGMA}, policy=pol)
            for label, pol in policies.items()
        }
        for cfg in cfgs.values():
            simulate(cfg.with_(cycles=10), [1])  # compile or load
        best = dict.fromkeys(cfgs, math.inf)
        for rep in range(repeats):  # the followers interleaved: they share the machine's load
            for label, cfg in cfgs.items():
                t0 = time.perf_counter()
                simulate(cfg, [1 + 2 * rep, 2 + 2 * rep])
                best[label] = min(best[label], (time.perf_counter() - t0) / (2 * cycles))
        rows = []
        for label, cfg in cfgs.items():
            fields = own[policies[label]["name"]]
            rows.append(
                {
                    "follower": label,
                    "us_per_reading": best[label] * 1e6,
                    "record_bytes": cfg.policy.spec().params_dtype().itemsize
                    + cfg.policy.spec().state_dtype().itemsize,
                    "own_field_bytes": np.dtype(fields).itemsize if fields else 0,
                    "buffer_bytes": 8 * cfg.policy.buffer_size(),
                }
            )
    finally:
        numba.set_num_threads(threads)
    df = pd.DataFrame(rows)
    floor = float(df.loc[df["follower"] == "static", "us_per_reading"].iloc[0])
    df["net_us_per_reading"] = (df["us_per_reading"] - floor).clip(lower=0.0)
    ref = float(df.loc[df["follower"] == "Hot-Cold (SWS 4)", "us_per_reading"].iloc[0])
    df["vs_hotcold"] = df["us_per_reading"] / ref
    df["bytes_per_robot"] = df["record_bytes"] + df["buffer_bytes"]
    return df


# --- figures -------------------------------------------------------------------------------


def _plot(summary: pd.DataFrame, axis: str, kpi: str, fig_dir: Path, stem: str) -> Path:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig_dir.mkdir(parents=True, exist_ok=True)
    data = summary[summary["axis"] == axis]
    label, unit = KPIS[kpi]
    xlabel = "fading σ [dB]" if axis == "sigma_db" else "robot speed [km/h]"
    fixed = f"robot {DEFAULT_SPEED:g} km/h" if axis == "sigma_db" else f"σ = {SPEED_SIGMA:g} dB"
    f, axes = plt.subplots(1, len(MODELS), figsize=(12, 4.6), sharey=True)
    xs = np.sort(data["x"].unique())
    step = float(np.min(np.diff(xs))) if xs.size > 1 else 1.0
    csv_rows = []
    for ax, preset in zip(np.atleast_1d(axes), MODELS, strict=False):
        d = data[data["preset"] == preset]
        present = [o for o in ORDER if o in set(d["follower"])]
        for i, fol in enumerate(present):
            s = d[d["follower"] == fol].sort_values("x")
            shift = 0.5 * step * (i - (len(present) - 1) / 2) / len(present)
            err = np.vstack([s[kpi] - s[f"{kpi}_lo"], s[f"{kpi}_hi"] - s[kpi]])
            err = np.where(np.isfinite(err), err, 0.0)
            style = {"ls": "-", "lw": 1.4, "markersize": 4} | STYLES.get(fol, {})
            ax.errorbar(
                s["x"] + shift, s[kpi], yerr=err, capsize=2, elinewidth=0.7, label=fol, **style
            )
            for _, r in s.iterrows():
                csv_rows.append(
                    {
                        "model": preset,
                        "series": fol,
                        "x": r["x"],
                        "y": r[kpi],
                        "ylo": r[f"{kpi}_lo"],
                        "yhi": r[f"{kpi}_hi"],
                    }
                )
        ax.set_title(f"{MODEL_NAMES[preset]}, {fixed}", fontsize=10)
        ax.set_xlabel(xlabel)
        ax.set_xticks(xs)
        ax.set_xticklabels([f"{x:g}" for x in xs])
        ax.grid(True, alpha=0.3)
    # after every panel is drawn: the panels share the y axis
    np.atleast_1d(axes)[0].set_ylim(bottom=0.0, top=101.0 if kpi == "in_range_pct" else None)
    np.atleast_1d(axes)[0].set_ylabel(f"{label} [{unit}]")
    return _finish_figure(
        f,
        axes,
        f"{label.capitalize()} per follower (mean over seeds, 95 % t-interval)",
        fig_dir / f"{stem}.png",
        csv_rows,
    )


def _plot_paired(paired: pd.DataFrame, fig_dir: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    data = paired[paired["axis"] == "sigma_db"]
    f, axes = plt.subplots(1, len(MODELS), figsize=(12, 4.6), sharey=True)
    csv_rows = []
    xs = np.sort(data["x"].unique())
    for ax, preset in zip(np.atleast_1d(axes), MODELS, strict=False):
        d = data[data["preset"] == preset]
        present = [o for o in ORDER if o in set(d["follower"])]
        for i, fol in enumerate(present):
            s = d[d["follower"] == fol].sort_values("x")
            shift = 0.5 * (i - (len(present) - 1) / 2) / len(present)
            y = s["avg_distance_m_diff"]
            err = np.vstack([y - s["avg_distance_m_lo"], s["avg_distance_m_hi"] - y])
            err = np.where(np.isfinite(err), err, 0.0)
            style = {"ls": "-", "lw": 1.4, "markersize": 4} | STYLES.get(fol, {})
            ax.errorbar(s["x"] + shift, y, yerr=err, capsize=2, elinewidth=0.7, label=fol, **style)
            for _, r in s.iterrows():
                csv_rows.append(
                    {
                        "model": preset,
                        "series": fol,
                        "x": r["x"],
                        "y": r["avg_distance_m_diff"],
                        "ylo": r["avg_distance_m_lo"],
                        "yhi": r["avg_distance_m_hi"],
                    }
                )
        ax.axhline(0.0, color="tab:blue", lw=1.2)
        ax.set_title(f"{MODEL_NAMES[preset]}, robot {DEFAULT_SPEED:g} km/h", fontsize=10)
        ax.set_xlabel("fading σ [dB]")
        ax.set_xticks(xs)
        ax.set_xticklabels([f"{x:g}" for x in xs])
        ax.grid(True, alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("follower − Hot-Cold, average distance [m]")
    return _finish_figure(
        f,
        axes,
        "Paired difference from Hot-Cold at its best fixed SWS (same seeds; below 0: closer)",
        fig_dir / "compare-paired-sigma.png",
        csv_rows,
    )


def _finish_figure(f, axes, title: str, png: Path, csv_rows: list) -> Path:
    """The panels' shared legend above them and the title; save the figure as ``png`` (and
    PDF) and what it plots as the CSV beside it."""
    import matplotlib.pyplot as plt

    from hotcold.experiments.figures import save_figure

    handles, labels = np.atleast_1d(axes)[0].get_legend_handles_labels()
    f.legend(
        handles,
        labels,
        loc="upper center",
        ncol=len(labels),
        fontsize=8,
        bbox_to_anchor=(0.5, 0.95),
    )
    f.suptitle(title, fontsize=11, y=0.995)
    f.tight_layout(rect=(0, 0, 1, 0.9))
    save_figure(f, png)
    plt.close(f)
    pd.DataFrame(csv_rows).to_csv(png.with_suffix(".csv"), index=False)
    return png


# --- report --------------------------------------------------------------------------------


def _num(v: float) -> str:
    if not math.isfinite(v):
        return "–"
    a = abs(v)
    s = f"{v:.0f}" if a >= 100 else f"{v:.1f}" if a >= 10 else f"{v:.2f}"
    return s.replace("-", "−")


def _cell(mean: float, lo: float, hi: float) -> str:
    if not math.isfinite(lo):
        return _num(mean)
    return f"{_num(mean)} [{_num(lo)}, {_num(hi)}]"


def _summary_md(summary: pd.DataFrame, paired: pd.DataFrame, axis: str, kpi: str) -> list[str]:
    lines = []
    unit = KPIS[kpi][1]
    for preset in MODELS:
        d = summary[(summary["preset"] == preset) & (summary["axis"] == axis)]
        if d.empty:
            continue
        p = paired[(paired["preset"] == preset) & (paired["axis"] == axis)]
        xs = sorted(d["x"].unique())
        head = {"sigma_db": "σ [dB]", "robot_speed_kmh": "speed [km/h]"}.get(axis, "fading")
        lines += [
            f"**{MODEL_NAMES[preset]}** — {KPIS[kpi][0]} [{unit}], mean [95 % interval]"
            + (
                "; each follower's paired difference from Hot-Cold at its best fixed SWS is "
                "marked ▼ (significantly closer), ▲ (significantly farther) or · (not resolved)."
                if kpi == "avg_distance_m"
                else "."
            ),
            "",
            f"| follower \\ {head} | " + " | ".join(_xlabel(axis, x) for x in xs) + " |",
            "|---|" + "---|" * len(xs),
        ]
        for fol in ORDER:
            r = d[d["follower"] == fol].set_index("x")
            if r.empty:
                continue
            cells = []
            for x in xs:
                if x not in r.index:
                    cells.append("–")
                    continue
                c = _cell(r.at[x, kpi], r.at[x, f"{kpi}_lo"], r.at[x, f"{kpi}_hi"])
                if fol != HOTCOLD_BEST and kpi == "avg_distance_m":
                    v = p[(p["follower"] == fol) & np.isclose(p["x"], x)]["verdict"]
                    mark = {"closer": " ▼", "farther": " ▲"}.get(v.iloc[0] if len(v) else "", " ·")
                    c += mark
                cells.append(c)
            lines.append(f"| {fol} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def _nonstationary_md(summary: pd.DataFrame, paired: pd.DataFrame) -> list[str]:
    if not (summary["axis"] == "fading").any():
        return []
    return [
        "## Non-stationary fading and the testbed's hall (robot 7.2 km/h)",
        "",
        "Hot-Cold's fixed SWS is the one chosen on the stationary σ sweep.",
        "",
        *_summary_md(summary, paired, "fading", "avg_distance_m"),
    ]


def _xlabel(axis: str, x: float) -> str:
    return SCENARIOS[int(x)] if axis == "fading" else f"{x:g}"


def _headline(summary: pd.DataFrame, paired: pd.DataFrame, best: dict[str, int]) -> list[str]:
    lines = [
        "| model | follower | mean average distance over σ 0–6 [m] | σ where closer than "
        "Hot-Cold | farther | not resolved | speeds where closer | farther | not resolved |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for preset in MODELS:
        s = summary[(summary["preset"] == preset) & (summary["axis"] == "sigma_db")]
        if s.empty:
            continue
        for fol in ORDER:
            m = s[s["follower"] == fol]["avg_distance_m"].mean()
            if fol == HOTCOLD_BEST:
                lines.append(
                    f"| {MODEL_NAMES[preset]} | Hot-Cold, SWS {best[preset]} | {_num(m)} | "
                    "– | – | – | – | – | – |"
                )
                continue
            counts = []
            for axis in ("sigma_db", "robot_speed_kmh"):
                v = paired[
                    (paired["preset"] == preset)
                    & (paired["axis"] == axis)
                    & (paired["follower"] == fol)
                ]["verdict"]
                counts += [
                    int((v == "closer").sum()),
                    int((v == "farther").sum()),
                    int((v == "not resolved").sum()),
                ]
            lines.append(
                f"| {MODEL_NAMES[preset]} | {fol} | {_num(m)} | "
                + " | ".join(str(c) for c in counts)
                + " |"
            )
    return lines + [""]


def _costs_md(costs: pd.DataFrame) -> list[str]:
    lines = [
        "| follower | engine time per reading [µs] | above the static floor [µs] | × Hot-Cold "
        "| policy records [B] | own fields [B] | scratch buffer [B] | per robot [B] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for _, r in costs.iterrows():
        lines.append(
            f"| {r['follower']} | {r['us_per_reading']:.3f} | {r['net_us_per_reading']:.3f} | "
            f"{r['vs_hotcold']:.1f} | {r['record_bytes']} | {r['own_field_bytes']} | "
            f"{r['buffer_bytes']:,} | {r['bytes_per_robot']:,} |"
        )
    return lines + [""]


def _followers_md(particles: int | None, cycles: int) -> list[str]:
    from hotcold.policies import PolicyConfig

    pf = PolicyConfig(name="particle_filter")
    gr = PolicyConfig(name="gradient")
    tri = PolicyConfig(name="trilateration")
    op = PolicyConfig(name="optimised")
    n = particles or pf.particles
    lines = [
        f"- **{HOTCOLD_BEST}**: φ = 137°, window mean, Algorithm 1 in the paper's-equation "
        "preset and the published simulator's per-cycle logic in the reference preset; SWS "
        f"{HOTCOLD_SWS[0]}–{HOTCOLD_SWS[-1]} run, the best per model kept.",
    ]
    if has_adaptive():
        lines += [
            f"- **{HOTCOLD_TUNED}**: Hot-Cold with the SWS and φ that `hotcold tune` found "
            "best for the run's own σ and robot speed (the package's adaptive table, tuned on "
            "the paper's equation with 100 seeds of their own): an oracle that knows the "
            "true σ; in the reference model the same table is used, tuned for the other "
            "model. It has no entry for non-stationary fading.",
            f"- **{HOTCOLD_ADAPTIVE}**: Hot-Cold choosing SWS and φ from that table by the σ "
            "it estimates online (`hotcold.policies.adaptive`, its defaults).",
        ]
    lines += [
        f"- **trilateration**: the one-antenna moving-target fit `{tri.design}` "
        f"(W = {tri.window}, assumed σ {tri.fit_sigma_db:g} dB), the project's default.",
        f"- **particle filter**: {n} particles, velocity noise {pf.accel:g} m/cycle², "
        f"position noise {pf.jitter:g} m, assumed σ {pf.sigma_db:g} dB, top speed "
        f"{pf.max_speed:g} m/cycle, resampling below N_eff = {pf.resample:g}·N, "
        f"roughening K = {pf.roughen:g}, collapse at {pf.collapse:g} σ "
        "(`hotcold.policies.particle`).",
        f"- **gradient**: plane fit over the last {gr.window} readings, dither "
        f"±{gr.dither_deg:g}° in legs of {gr.dither_leg} cycles, fits accepted from "
        f"{gr.min_spread_m:g} m of cross-track spread (`hotcold.policies.gradient`).",
        f"- **optimised**: Hot-Cold's window comparison with a graded turn, its options "
        f"learned by CMA-ES on the engine (window {op.window}, cold turn "
        f"{op.turn_cold_deg:.0f}°, hot turn {op.turn_hot_deg:.0f}°, threshold "
        f"{op.threshold_db:.2f} dB, softness {op.softness_db:.2f} dB, halt margin "
        f"{op.halt_margin_db:.2f} dB; `hotcold.policies.optimised`, "
        "`examples/06_learn_a_follower.py`, trained on seeds 1–40 of the paper's equation).",
        "- **static**: the control robot that never moves.",
        "",
        "Every follower halts by its own rule at the same halt distance (3 m): a reading at "
        "or above the threshold for Hot-Cold, trilateration and gradient; the posterior mean "
        "within 3 m (and a posterior spread under 3 m) for the particle filter. The assumed "
        "σ of trilateration and the particle filter is fixed, not told the true σ.",
        "",
        f"The testbed's hall (robot 7.2 km/h, σ {HALL_SIGMA:g} dB): **hall**, the 35 m × 40 m "
        "hall of walls as the arena, the target on random waypoints inside it, the paper's "
        "ultrasonic avoidance rule, the robot starting 10 m from the target "
        "(`hotcold.testbed.scenarios.hall_overrides`).",
        "",
    ]
    if has_adaptive():
        radio = nonstationary_radio(cycles)
        sched = ", ".join(
            f"{seg['sigma_db']:g} dB for {seg['cycles']} cycles"
            for seg in radio["schedule"]["sigma_schedule"]
        )
        z = radio["zone"]["shadow_zones"][0]
        lines += [
            "Non-stationary fading (robot 7.2 km/h): **schedule**, σ over time: "
            f"{sched}; **zone**, σ {radio['zone']['sigma_db']:g} dB except "
            f"{z['sigma_db']:g} dB where the robot is west of x = {z['x1']:g} m.",
            "",
        ]
    else:
        lines += [
            "**Not included**: tuned and adaptive Hot-Cold and the non-stationary fading "
            "scenarios; this build has no adaptive Hot-Cold.",
            "",
        ]
    return lines


def report_markdown(
    runs: pd.DataFrame,
    summary: pd.DataFrame,
    paired: pd.DataFrame,
    costs: pd.DataFrame,
    best: dict[str, int],
    *,
    seeds: Sequence[int],
    cycles: int,
    particles: int | None,
    prov: dict,
    timings: dict[str, float],
    rows_computed: int,
    rows_reused: int,
    notes: Sequence[str] = (),
) -> str:
    """The comparison report as Markdown."""
    from hotcold.experiments.report import provenance_lines

    lines = [
        "# Followers compared: Hot-Cold, trilateration, particle filter, RSS gradient, "
        "optimised, static",
        "",
        f"{len(runs['point_key'].unique())} settings × seeds {seeds[0]}..{seeds[-1]} "
        f"({len(seeds)} runs per setting, {cycles} cycles of 0.5 s each) in both radio "
        f"models; {rows_computed} runs computed by this invocation, {rows_reused} reused. "
        "Runs of one seed share the target's path and the fading (common random numbers), so "
        "each follower is compared with Hot-Cold on the per-seed differences, with a "
        "Student-t 95 % interval over the seeds (one per cell, not simultaneous).",
        "",
        "## The followers",
        "",
        *_followers_md(particles, cycles),
        "Hot-Cold's best fixed SWS (smallest average distance over the σ sweep): "
        + ", ".join(f"{MODEL_NAMES[p]} SWS {k}" for p, k in best.items())
        + ". It is picked on the same runs it is scored on, which favours Hot-Cold slightly.",
        "",
        *notes,
        "## Headline",
        "",
        *_headline(summary, paired, best),
        "## Average distance over the fading σ",
        "",
        "![average distance vs σ](figures/compare-distance-vs-sigma.png)",
        "",
        "![paired differences vs σ](figures/compare-paired-sigma.png)",
        "",
        *_summary_md(summary, paired, "sigma_db", "avg_distance_m"),
        "## Average distance over the robot's speed (σ = 2 dB)",
        "",
        "![average distance vs speed](figures/compare-distance-vs-speed.png)",
        "",
        *_summary_md(summary, paired, "robot_speed_kmh", "avg_distance_m"),
        "## Cycles in range over the fading σ",
        "",
        "![cycles in range vs σ](figures/compare-in-range-vs-sigma.png)",
        "",
        *_summary_md(summary, paired, "sigma_db", "in_range_pct"),
        *_nonstationary_md(summary, paired),
        "## What a decision costs",
        "",
        "Measured in this process through the compiled engine on one thread: the wall time of "
        "`simulate` per robot-cycle (two 2,000-cycle runs, paper's preset, σ = 2 dB, the "
        "followers interleaved, best of five), which includes the target's mobility, the "
        "radio and the metrics; the static "
        "control's time is that floor. Memory per robot: the policy parameter and state "
        "records (one union record for every policy; the follower's own fields in it "
        "separately) and its scratch buffer. Hot-Cold is shown at SWS 4.",
        "",
        *_costs_md(costs),
        "## Files",
        "",
        "`compare.parquet` (one row per run), `compare-summary.csv`, `compare-paired.csv`, "
        "`compare-costs.csv`; `figures/` holds every figure as PNG and PDF with the CSV of "
        "its plotted series.",
        "",
        *provenance_lines(prov, rows_computed, rows_reused, timings, earlier=()),
    ]
    return "\n".join(lines).rstrip() + "\n"


def _command(command: str | Sequence[str] | None) -> list[str] | None:
    if command is None or sys.argv[1:2] == ["compare"]:
        return None
    return shlex.split(command) if isinstance(command, str) else list(command)


def compare(
    out_dir: str | Path,
    *,
    seeds: int = DEFAULT_SEEDS,
    quick: bool = False,
    cycles: int | None = None,
    particles: int | None = None,
    scheduler: str | None = None,
    workers: int = 2,
    progress: bool = True,
    measure_costs: bool = True,
    command: str | Sequence[str] | None = "hotcold compare",
) -> CompareResult:
    """Run the comparison (resumable) and write its report, figures and tables.

    ``quick``: :data:`QUICK_SEEDS` seeds; ``particles``: the particle filter's N (default
    its configuration's); ``measure_costs``: time each follower through the engine.
    """
    from hotcold.experiments.report import html_page

    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    out_dir = Path(out_dir)
    n = QUICK_SEEDS if quick else seeds
    seed_list = list(range(FIRST_SEED, FIRST_SEED + n))
    points = expand(compare_grids(seed_list, cycles, particles))
    table = run_sweep(
        points,
        out_dir / "compare.parquet",
        scheduler=scheduler,
        workers=workers,
        seed_block=max(1, -(-n // 4)),
        max_configs=16,
        progress=progress,
        description="compare",
    )
    timings["sweep"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    labelled, best = _prepare(table)
    runs = _conditions(labelled)
    summary = summary_table(runs)
    paired = paired_table(runs)
    summary.to_csv(out_dir / "compare-summary.csv", index=False)
    paired.to_csv(out_dir / "compare-paired.csv", index=False)
    fig_dir = out_dir / "figures"
    pngs = [
        _plot(summary, "sigma_db", "avg_distance_m", fig_dir, "compare-distance-vs-sigma"),
        _plot_paired(paired, fig_dir),
        _plot(summary, "robot_speed_kmh", "avg_distance_m", fig_dir, "compare-distance-vs-speed"),
        _plot(summary, "sigma_db", "in_range_pct", fig_dir, "compare-in-range-vs-sigma"),
    ]
    timings["tables and figures"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    if measure_costs:
        costs = follower_costs(particles)
    else:
        costs = pd.DataFrame(
            columns=[
                "follower",
                "us_per_reading",
                "net_us_per_reading",
                "vs_hotcold",
                "record_bytes",
                "own_field_bytes",
                "buffer_bytes",
                "bytes_per_robot",
            ]
        )
    costs.to_csv(out_dir / "compare-costs.csv", index=False)
    timings["costs"] = time.perf_counter() - t1
    seconds = time.perf_counter() - t0
    prov = provenance(seconds=seconds, command=_command(command))
    md = report_markdown(
        table,
        summary,
        paired,
        costs,
        best,
        seeds=seed_list,
        cycles=int(table["cycles"].iloc[0]),
        particles=particles,
        prov=prov,
        timings=timings,
        rows_computed=table.attrs["runs_computed"],
        rows_reused=table.attrs["runs_reused"],
    )
    md_path, html_path = out_dir / "compare.md", out_dir / "compare.html"
    md_path.write_text(md, encoding="utf-8")
    html_path.write_text(html_page(md, "Followers compared"), encoding="utf-8")
    entry = {
        "time": datetime.now(UTC).isoformat(timespec="seconds"),
        **prov,
        "rows_computed": table.attrs["runs_computed"],
        "rows_reused": table.attrs["runs_reused"],
        "report": "compare",
    }
    with open(out_dir / LOG, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(entry, ensure_ascii=False) + "\n")
    return CompareResult(
        out_dir,
        md_path,
        html_path,
        pngs,
        summary,
        paired,
        costs,
        best,
        len(table),
        seconds,
        timings,
    )
