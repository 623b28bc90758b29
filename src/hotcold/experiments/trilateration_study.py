"""Design-space study of the trilateration baselines (issue 7, item 3).

:func:`run_study` simulates, in both radio models and with common random numbers:

* the scan: the default single-antenna design (``moving_lsq``) over its main parameters,
  the fit window W and the probing leg L (ψ = 30°, probing threshold 1 m), then the probe
  angle ψ and the probing threshold at the default W and L, at σ = 0 and σ = 2 dB; beside
  it the three-antenna design (``three_probe``) over its antenna spacing, the previous
  zig-zag design (``static_lls``, K = 3 anchors, legs of 2) and Hot-Cold SWS 1-7;
* the comparison: the defaults of ``moving_lsq`` and ``three_probe``, ``static_lls`` and
  Hot-Cold SWS 3-5 at σ = 0..6 dB.

It writes ``trilateration-scan.png`` and its PDF (distance against W, one line per L, one panel per
model and σ, with the other designs and Hot-Cold's best SWS as reference lines, the SWS
statistically indistinguishable from it named beside),
``trilateration-scan.csv`` and ``trilateration-sigma.csv`` (one row per setting: mean,
standard error over the seeds, cycles in range), and returns a markdown section.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from hotcold.sim import SimConfig, simulate

__all__ = [
    "SCAN_LEGS",
    "SCAN_PROBE_DEG",
    "SCAN_PROBE_STD",
    "SCAN_SIGMAS",
    "SCAN_SPACINGS",
    "SCAN_WINDOWS",
    "run_study",
]

SCAN_WINDOWS = (4, 8, 16, 24, 32)
SCAN_LEGS = (2, 4, 6)
SCAN_SPACINGS = (0.5, 1.0, 2.0)
SCAN_PROBE_DEG = (20.0, 40.0, 45.0)  # at the default W and L (the default ψ is 30°)
SCAN_PROBE_STD = (3.0, 10.0, 1e4)  # at the default W and L (default 1 m; 1e4: never probe)
SCAN_SIGMAS = (0.0, 2.0)
HOTCOLD_SWS = tuple(range(1, 8))
COMPARE_SIGMAS = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
COMPARE_SWS = (3, 4, 5)
MODELS = ("reference", "paper")
PLOT_TICKS = (3, 4, 5, 7, 10, 15, 20, 30, 50, 70, 100, 200, 500)
#: error of the simultaneous intervals of the set of SWS indistinguishable from the best
PLAUSIBLE_ERROR = 0.05


def _base(model: str, cycles: int) -> SimConfig:
    return getattr(SimConfig, model)(cycles=cycles)


def _tri(**kw: object) -> dict:
    return {"name": "trilateration", **kw}


def _scan_settings() -> list[tuple[dict, dict]]:
    """``(labels, policy overrides)`` of every scanned setting (σ and model apart)."""
    out: list[tuple[dict, dict]] = []
    for w in SCAN_WINDOWS:
        for leg in SCAN_LEGS:
            out.append(
                (
                    {"design": "moving_lsq", "window": w, "probe_leg": leg},
                    _tri(window=w, probe_leg=leg),
                )
            )
    for deg in SCAN_PROBE_DEG:
        out.append(({"design": "moving_lsq", "probe_deg": deg}, _tri(probe_deg=deg)))
    for std in SCAN_PROBE_STD:
        out.append(({"design": "moving_lsq", "probe_std_m": std}, _tri(probe_std_m=std)))
    for s in SCAN_SPACINGS:
        out.append(
            (
                {"design": "three_probe", "spacing_m": s},
                _tri(design="three_probe", antenna_spacing_m=s),
            )
        )
    out.append(({"design": "static_lls"}, _tri(design="static_lls")))
    for sws in HOTCOLD_SWS:
        out.append(({"design": "hotcold", "sws": sws}, {"name": "hotcold", "sws": sws}))
    return out


def _compare_settings() -> list[tuple[dict, dict]]:
    out = [
        ({"design": "moving_lsq"}, _tri()),
        ({"design": "three_probe"}, _tri(design="three_probe")),
        ({"design": "static_lls"}, _tri(design="static_lls")),
    ]
    out += [({"design": "hotcold", "sws": s}, {"name": "hotcold", "sws": s}) for s in COMPARE_SWS]
    return out


def _run(
    settings: list[tuple[dict, dict]],
    sigmas: Sequence[float],
    seeds: list[int],
    cycles: int,
    models: Sequence[str],
) -> pd.DataFrame:
    rows = []
    for model in models:
        base = _base(model, cycles)
        cfgs, labels = [], []
        for sigma in sigmas:
            for lab, pol in settings:
                cfgs.append(base.with_(radio={"sigma_db": sigma}, policy=pol))
                labels.append({"model": model, "sigma_db": sigma, **lab})
        runs = simulate(cfgs, seeds).runs
        per_seed = runs.pivot_table(
            index="seed", columns="config", values="avg_distance_m", aggfunc="first"
        )
        g = runs.groupby("config")
        mean = g.avg_distance_m.mean()
        sem = g.avg_distance_m.std(ddof=1) / np.sqrt(len(seeds))
        in_range = g.cycles_in_range.mean() / cycles * 100.0
        every = g.cycles_in_range.min() == cycles
        for i, lab in enumerate(labels):
            rows.append(
                {
                    **lab,
                    "avg_distance_m": mean[i],
                    "sem_m": sem[i],
                    "in_range_pct": in_range[i],
                    "all_cycles_in_range": bool(every[i]),
                    "seeds": len(seeds),
                    "per_seed": per_seed[i],
                }
            )
    out = pd.DataFrame(rows)
    out["plausible_best_sws"] = _plausible_sws(out)
    return out.drop(columns="per_seed")


def _plausible_sws(rows: pd.DataFrame) -> np.ndarray:
    """Per model and σ, the Hot-Cold SWS statistically indistinguishable from the best SWS
    in average distance (paired over the seeds; 95 % simultaneous over the other SWS);
    False in the rows of other designs."""
    from hotcold.experiments.sequential import indistinguishable_from_best

    flags = np.zeros(len(rows), dtype=bool)
    hc = rows[rows.design == "hotcold"]
    for _, g in hc.groupby(["model", "sigma_db"]):
        level = 1 - PLAUSIBLE_ERROR / max(1, len(g) - 1)
        near = indistinguishable_from_best(dict(zip(g.index, g.per_seed, strict=True)), True, level)
        flags[rows.index.get_indexer(near)] = True
    return flags


def _plot(scan: pd.DataFrame, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    models = list(dict.fromkeys(scan.model))
    fig, axes = plt.subplots(
        len(models), len(SCAN_SIGMAS), figsize=(11, 4.2 * len(models)), squeeze=False
    )
    for r, model in enumerate(models):
        for c, sigma in enumerate(SCAN_SIGMAS):
            ax = axes[r, c]
            t = scan[(scan.model == model) & np.isclose(scan.sigma_db, sigma)]
            mv = t[(t.design == "moving_lsq") & t.window.notna()]
            for leg, colour in zip(SCAN_LEGS, ("tab:blue", "tab:orange", "tab:green"), strict=True):
                s = mv[mv.probe_leg == leg].sort_values("window")
                ax.errorbar(
                    s.window,
                    s.avg_distance_m,
                    yerr=s.sem_m,
                    marker="o",
                    capsize=3,
                    color=colour,
                    label=f"one antenna, fit in (p, v): leg L = {leg}",
                )
            tp = t[(t.design == "three_probe") & np.isclose(t.spacing_m, 1.0)]
            st = t[t.design == "static_lls"]
            hc = t[t.design == "hotcold"]
            best = hc.loc[hc.avg_distance_m.idxmin()]
            near = hc[hc.plausible_best_sws].sort_values("sws")
            ax.axhline(
                float(tp.avg_distance_m.iloc[0]),
                color="tab:purple",
                ls="--",
                label="three antennas, 1 m apart (three_probe)",
            )
            ax.axhline(
                float(st.avg_distance_m.iloc[0]),
                color="tab:gray",
                ls=":",
                label="previous design: eq. 1, K = 3, zig-zag (static_lls)",
            )
            ax.axhline(
                float(best.avg_distance_m),
                color="tab:red",
                ls="-.",
                label="Hot-Cold, the panel's best SWS (1-7)",
            )
            others = [int(w) for w in near.sws if int(w) != int(best.sws)]
            tied = (
                f"; not significantly worse: SWS {', '.join(map(str, others))}"
                if others
                else "; every other SWS significantly worse"
            )
            ax.annotate(
                f"best SWS {int(best.sws)}{tied}",
                (1.0, float(best.avg_distance_m)),
                xycoords=("axes fraction", "data"),
                xytext=(-4, 3),
                textcoords="offset points",
                ha="right",
                color="tab:red",
                fontsize=8,
            )
            default = mv[(mv.window == 24) & (mv.probe_leg == 6)]
            ax.plot(
                default.window,
                default.avg_distance_m,
                marker="*",
                ms=16,
                mfc="none",
                mec="black",
                ls="none",
                label="default (W = 24, L = 6)",
            )
            ax.axhline(3.0, color="black", lw=0.6, alpha=0.4)
            ax.set_yscale("log")
            ax.yaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
            ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            lo, hi = ax.get_ylim()
            ax.set_yticks([v for v in PLOT_TICKS if lo <= v <= hi])
            ax.set_xticks(list(SCAN_WINDOWS))
            ax.set_xlabel("fit window W [readings]  (ψ = 30°, probing threshold 1 m)")
            ax.set_ylabel("average distance [m] (log)")
            ax.set_title(f"{model} radio model, σ = {sigma:g} dB")
            ax.grid(True, which="both", alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=3, frameon=False)
    fig.suptitle(
        "Trilateration design space: average robot-target distance "
        f"(mean ± s.e. over {int(scan.seeds.iloc[0])} seeds; thin line: halt distance 3 m)",
        fontsize=10,
    )
    # the legend's two rows below the panels take about 0.6 inch, whatever the figure's height
    fig.tight_layout(rect=(0, 0.6 / fig.get_figheight(), 1, 1))
    from hotcold.experiments.figures import save_figure

    save_figure(fig, path)
    plt.close(fig)


def _fmt(row: pd.Series) -> str:
    mark = "" if row.all_cycles_in_range else f" ({row.in_range_pct:.1f} %)"
    return f"{row.avg_distance_m:.2f} ± {row.sem_m:.2f}{mark}"


def _markdown(scan: pd.DataFrame, comp: pd.DataFrame, seeds: int, cycles: int, figure: str) -> str:
    lines = [
        "## Trilateration: design space and comparison",
        "",
        "The trilateration curves of the figures above use the default design, `moving_lsq`: "
        "one antenna and one reading per broadcast, like Hot-Cold, fitting the target's "
        "position and velocity by least squares in dB. `static_lls` is the zig-zag eq. 1 "
        "design of earlier releases; `three_probe` is a robot with three antennas (three "
        "readings per broadcast), the variant the published simulator's source hints at. "
        "Neither variant is used by the figures above.",
        "",
        f"![Trilateration design space]({figure})",
        "",
        f"Average distance [m], mean ± standard error over {seeds} seeds of {cycles} cycles; "
        "in parentheses the share of cycles in range where it is below 100 %.",
        "",
        "### Scan (σ = 0 / σ = 2 dB)",
        "",
        "| model | setting | σ = 0 | σ = 2 |",
        "|---|---|---|---|",
    ]
    for model in dict.fromkeys(scan.model):
        t = scan[scan.model == model]
        cols = ["window", "probe_leg", "probe_deg", "probe_std_m", "spacing_m", "sws"]
        keys = t.drop_duplicates(["design", *cols])
        for _, k in keys.iterrows():
            sel = t[(t.design == k.design)]
            name = k.design
            for col in cols:
                if pd.notna(k[col]):
                    sel = sel[sel[col] == k[col]]
                    name += f", {col} {k[col]:g}"
                else:
                    sel = sel[sel[col].isna()]
            cells = [_fmt(sel[np.isclose(sel.sigma_db, s)].iloc[0]) for s in SCAN_SIGMAS]
            lines.append(f"| {model} | {name} | {' | '.join(cells)} |")
    lines += ["", "### Defaults against Hot-Cold, σ = 0..6 dB", ""]
    for model in dict.fromkeys(comp.model):
        t = comp[comp.model == model]
        names = list(
            dict.fromkeys(
                r.design + (f" SWS {int(r.sws)}" if r.design == "hotcold" else "")
                for _, r in t.iterrows()
            )
        )
        lines.append(f"{model} model:")
        lines.append("")
        lines.append("| σ [dB] | " + " | ".join(names) + " |")
        lines.append("|---" * (len(names) + 1) + "|")
        for s in COMPARE_SIGMAS:
            ts = t[np.isclose(t.sigma_db, s)]
            lines.append(f"| {s:g} | " + " | ".join(_fmt(r) for _, r in ts.iterrows()) + " |")
        lines.append("")
    return "\n".join(lines)


def run_study(
    out_dir: str | Path,
    seeds: Iterable[int] = range(1, 21),
    cycles: int = 2000,
    models: Sequence[str] = MODELS,
    figure_href: str = "trilateration-scan.png",
) -> str:
    """Run the scan and the σ comparison; write the figure and CSVs to ``out_dir``;
    return the markdown section for the report (``figure_href``: the figure's link)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    seeds = list(seeds)
    scan = _run(_scan_settings(), SCAN_SIGMAS, seeds, cycles, models)
    comp = _run(_compare_settings(), COMPARE_SIGMAS, seeds, cycles, models)
    scan.to_csv(out / "trilateration-scan.csv", index=False)
    comp.to_csv(out / "trilateration-sigma.csv", index=False)
    _plot(scan, out / "trilateration-scan.png")
    return _markdown(scan, comp, len(seeds), cycles, figure_href)
