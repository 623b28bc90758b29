"""φ over its whole range: the static optimum of section 4 beside the dynamic optimum of 5.1.

The paper searches the rotation angle φ only in 121°–143°, after its geometric argument. This
study sets side by side, over the whole range:

* the exhaustive analysis (4.3: fading-free walks to a static target; mean steps, lower is
  better; only the φ whose walks all halt compete),
* the numerical analysis (4.2: mean rotations, eq. 9; only the φ that reach every target angle
  compete),
* the batch simulation (5.1: moving target, shadowing σ; Hot-Cold SWS 4; average distance,
  lower is better, and cycles in range, higher is better), on a grid of φ, for σ = 0, 2, 4, 6 dB
  and both radio models.

The simulated settings are ordinary sweep grids (:func:`phi_grids`), run in the reproduction's
own sweep, so they are resumable and every run is in ``sweep.parquet`` with its ``phi_deg``.
:func:`build_phi_study` reduces the table and the static analyses to a :class:`PhiStudy`;
:func:`write_phi_study` draws ``kpi_vs_phi-<preset>.png`` with its CSV (``kpi, series, x, y,
yerr``; ``yerr`` is the standard error over seeds), writes ``phi_static.csv`` and returns the
report section as Markdown and HTML.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from hotcold.experiments.grid import PRESETS, Grid

__all__ = [
    "MARKED_PHIS",
    "NEAR_BEST",
    "PHI_SIGMAS",
    "PHI_SWS",
    "PhiStudy",
    "StaticOptimum",
    "build_phi_study",
    "dynamic_optima",
    "phi_grids",
    "phi_values",
    "run_phi_study",
    "study_grids",
    "write_phi_study",
]

PHI_SWS = 4
#: φ grid steps of the simulated side (degrees): full run and ``--quick``
FULL_STEP = 10
QUICK_STEP = 30
PHI_SIGMAS = (0.0, 2.0, 4.0, 6.0)
#: the angles always simulated: the static whole-range optimum, the paper's 4.3 and its choice
MARKED_PHIS = (90.0, 135.0, 137.0)
#: a φ is "near the best" if its KPI is within this share of the best φ's value
NEAR_BEST = 0.05
KPIS = {"avg_distance_m": "average distance [m]", "cycles_in_range": "cycles in range [cycles]"}
#: error of the simultaneous intervals of the set of φ indistinguishable from the best
PLAUSIBLE_ERROR = 0.05
#: per KPI: True if lower is better
LOWER_IS_BETTER = {"avg_distance_m": True, "cycles_in_range": False}
PRESET_NAMES = {"reference": "reference model", "paper": "paper's equation"}


def phi_values(step: int) -> tuple[float, ...]:
    """The simulated φ: ``step``, 2·``step``, ... below 360°, plus :data:`MARKED_PHIS`."""
    if not 1 <= step <= 180:
        raise ValueError(f"phi step: must be in [1, 180] degrees, got {step}")
    return tuple(sorted({float(p) for p in range(step, 360, step)} | set(MARKED_PHIS)))


def phi_grids(
    seeds: Sequence[int],
    phis: Sequence[float],
    presets: Sequence[str] = PRESETS,
    cycles: int | None = None,
) -> list[Grid]:
    """Hot-Cold SWS 4 at every σ of :data:`PHI_SIGMAS`, one grid per φ."""
    return [
        Grid(
            preset=list(presets),
            policy=["hotcold"],
            sws=[PHI_SWS],
            sigma_db=list(PHI_SIGMAS),
            seeds=list(seeds),
            cycles=cycles,
            overrides={"policy": {"phi_deg": float(p)}},
        )
        for p in phis
    ]


@dataclass(frozen=True)
class StaticOptimum:
    """One static analysis over a set of φ: per-φ values and the best φ."""

    analysis: str
    measure: str
    phis: np.ndarray
    values: np.ndarray  # NaN where the φ does not compete
    excluded: str  # which φ do not compete, in words
    best_phi: int | None
    best_value: float | None
    seconds: float
    extra: dict[str, np.ndarray]

    def at(self, phi: float) -> float:
        """The value at ``phi`` (NaN if it was not analysed or does not compete)."""
        hit = np.flatnonzero(self.phis == int(round(phi)))
        return float(self.values[hit[0]]) if hit.size and float(phi).is_integer() else np.nan


def _static_optima(phis: Sequence[int]) -> list[StaticOptimum]:
    from hotcold.analysis.exhaustive import exhaustive_at
    from hotcold.analysis.numerical import run_numerical

    t0 = time.perf_counter()
    ex = exhaustive_at(list(phis))
    ex_s = time.perf_counter() - t0
    halts = (ex.non_converging == 0) & (ex.capped == 0)
    exhaustive = StaticOptimum(
        "exhaustive (4.3)",
        "mean steps to halt (fading-free, static target)",
        ex.phis,
        np.where(halts, ex.per_phi_mean, np.nan),
        "φ with walks that never halt or stop at the cap",
        ex.best_phi,
        ex.best_mean,
        ex_s,
        {"non_converging_runs": ex.non_converging, "capped_runs": ex.capped},
    )
    t0 = time.perf_counter()
    values = []
    for p in ex.phis:  # the paper's epsilon 0-30 and theta 0-359, one phi at a time
        num = run_numerical(int(p), int(p))
        values.append(num.best_mean if num.best_mean is not None else np.nan)
    values = np.array(values, dtype=float)
    num_s = time.perf_counter() - t0
    ok = np.isfinite(values)
    best = int(np.flatnonzero(ok)[np.argmin(values[ok])]) if ok.any() else None
    numerical = StaticOptimum(
        "numerical (4.2)",
        "mean rotations, eq. 9 (every target angle reachable)",
        ex.phis,
        values,
        "φ that leave some target angle unreachable",
        None if best is None else int(ex.phis[best]),
        None if best is None else float(values[best]),
        num_s,
        {},
    )
    return [exhaustive, numerical]


def _kpi_table(table: pd.DataFrame, phis: Sequence[float]) -> pd.DataFrame:
    """Mean and standard error over seeds per (preset, kpi, σ, φ) of the study's settings."""
    t = table[
        (table["policy"] == "hotcold")
        & (table["estimator"] == "mean")
        & (table["sws"] == PHI_SWS)
        & np.isclose(table["robot_speed_kmh"].astype(float), 7.2)
    ]
    t = t[np.isin(t["phi_deg"].astype(float), list(phis))]
    t = t[np.isin(t["sigma_db"].astype(float), list(PHI_SIGMAS))]
    rows = []
    for (preset, sigma, phi), g in t.groupby(["preset", "sigma_db", "phi_deg"]):
        for kpi in KPIS:
            v = g[kpi].to_numpy(dtype=float)
            sem = float(v.std(ddof=1) / np.sqrt(v.size)) if v.size > 1 else np.nan
            rows.append((preset, kpi, f"σ = {sigma:g} dB", float(sigma), float(phi), v.mean(), sem))
    out = pd.DataFrame(rows, columns=["preset", "kpi", "series", "sigma_db", "x", "y", "yerr"])
    out["plausible"] = _plausible_best(t, out)
    return out


def _plausible_best(t: pd.DataFrame, kpis: pd.DataFrame) -> np.ndarray:
    """Per (preset, KPI, σ), the φ statistically indistinguishable from the best simulated
    φ: those whose paired per-seed difference from the best (the runs of one seed share
    their random numbers across φ) has a Student-t interval reaching the best's side of
    zero, the intervals simultaneous at 95 % over the grid (Bonferroni over its other φ)."""
    from hotcold.experiments.sequential import indistinguishable_from_best

    flags = np.zeros(len(kpis), dtype=bool)
    for (preset, kpi, sigma), g in kpis.groupby(["preset", "kpi", "sigma_db"]):
        runs = t[(t["preset"] == preset) & np.isclose(t["sigma_db"].astype(float), sigma)]
        per_seed = runs.pivot_table(index="seed", columns="phi_deg", values=kpi, aggfunc="first")
        level = 1 - PLAUSIBLE_ERROR / max(1, len(g) - 1)
        near = indistinguishable_from_best(
            {x: per_seed[x] for x in g["x"]}, LOWER_IS_BETTER[kpi], level
        )
        for i, row in g.iterrows():
            flags[kpis.index.get_loc(i)] = row["x"] in near
    return flags


def dynamic_optima(kpis: pd.DataFrame) -> pd.DataFrame:
    """Per (preset, kpi, σ): the best simulated φ, its value, and the values at 90° and 137°."""
    rows = []
    for (preset, kpi, sigma), g in kpis.groupby(["preset", "kpi", "sigma_db"]):
        g = g.sort_values("x")
        i = g["y"].idxmin() if LOWER_IS_BETTER[kpi] else g["y"].idxmax()
        best = float(g.loc[i, "y"])
        at = {p: float(g.loc[np.isclose(g["x"], p), "y"].iloc[0]) for p in MARKED_PHIS}
        gap137 = abs(at[137.0] - best) / abs(best) if best else 0.0
        tied = int(np.isclose(g["y"], best, rtol=0, atol=1e-9).sum()) - 1
        near = g[g["plausible"]]["x"] if "plausible" in g else g.loc[[i], "x"]
        rows.append(
            {
                "preset": preset,
                "kpi": kpi,
                "sigma_db": sigma,
                "best_phi": float(g.loc[i, "x"]),
                "tied": tied,
                "indistinguishable": tuple(float(x) for x in near),
                "137_indistinguishable": bool(np.isclose(near, 137.0).any()),
                "best": best,
                "at_90": at[90.0],
                "at_135": at[135.0],
                "at_137": at[137.0],
                "gap_137": gap137,
                "better_137_than_90": (at[137.0] < at[90.0])
                if LOWER_IS_BETTER[kpi]
                else (at[137.0] > at[90.0]),
            }
        )
    out = pd.DataFrame(rows)
    order = {p: i for i, p in enumerate(PRESETS)}
    return out.sort_values(
        ["preset", "kpi", "sigma_db"], key=lambda c: c.map(order) if c.name == "preset" else c
    ).reset_index(drop=True)


@dataclass(frozen=True)
class PhiStudy:
    """Static optima over the analysed φ, simulated KPIs over the φ grid, dynamic optima."""

    static: list[StaticOptimum]
    static_phis: str  # the analysed φ, in words
    kpis: pd.DataFrame
    optima: pd.DataFrame
    seeds: int
    #: the static analyses were reused from an earlier run of the same code
    static_reused: bool = False


def build_phi_study(
    table: pd.DataFrame,
    phis: Sequence[float],
    static_phis: Sequence[int],
    static_label: str,
    cache_dir: str | Path | None = None,
) -> PhiStudy:
    """Reduce the sweep table (simulated side); run the static analyses at ``static_phis``
    (or, with ``cache_dir``, reuse those a run of the same code stored there)."""
    kpis = _kpi_table(table, phis)
    missing = {float(p) for p in phis} - set(kpis["x"])
    if kpis.empty or missing:
        raise ValueError(f"phi study: the sweep table has no runs for phi {sorted(missing)}")
    seeds = int(table["seed"].nunique())
    if cache_dir is None:
        static, reused = _static_optima(static_phis), False
    else:
        from hotcold.experiments.cache import cached

        static, reused = cached(
            cache_dir, "phi-static", [int(p) for p in static_phis],
            lambda: _static_optima(static_phis),
        )  # fmt: skip
    return PhiStudy(static, static_label, kpis, dynamic_optima(kpis), seeds, reused)


def _draw(study: PhiStudy, preset: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    ex = study.static[0]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), dpi=110)
    cmap = plt.get_cmap("viridis")
    for ax, kpi in zip(axes, KPIS, strict=True):
        d = study.kpis[(study.kpis["preset"] == preset) & (study.kpis["kpi"] == kpi)]
        for j, (series, g) in enumerate(d.groupby("sigma_db")):
            g = g.sort_values("x")
            color = cmap(j / max(1, len(PHI_SIGMAS) - 1) * 0.9)
            ax.errorbar(
                g["x"],
                g["y"],
                yerr=g["yerr"],
                color=color,
                marker="o",
                ms=3,
                lw=1.2,
                capsize=2,
                label=f"σ = {series:g} dB",
            )
            near = g[g["plausible"]]
            ax.plot(
                near["x"], near["y"], "o", ms=9, mfc="none", mec=color, mew=1.6, zorder=5,
                label=None if j else "φ indistinguishable from the best (95 %)",
            )  # fmt: skip
        for phi, style, label in (
            (ex.best_phi, ":", f"static optimum (exhaustive, {ex.best_phi}°)"),
            (137, "--", "paper's choice (137°)"),
        ):
            if phi is not None:
                ax.axvline(
                    phi, color="black" if phi == 137 else "crimson", ls=style, lw=1, label=label
                )
        ax.axvspan(121, 143, color="gray", alpha=0.12, lw=0, label="paper's search, 121°–143°")
        ax.set_xlabel("rotation angle φ [deg]")
        ax.set_ylabel(KPIS[kpi])
        ax.set_xlim(0, 360)
        ax.set_xticks(range(0, 361, 45))
        ax.grid(True, alpha=0.3)
        better = "lower" if LOWER_IS_BETTER[kpi] else "higher"
        ax.set_title(
            f"{KPIS[kpi].split(' [')[0].capitalize()} vs φ ({better} is better)", fontsize=10
        )
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=4, frameon=False)
    fig.suptitle(
        f"Hot-Cold SWS {PHI_SWS}, moving target: simulated KPIs vs rotation angle "
        f"(mean ± s.e. over {study.seeds} seeds; rings: the φ not significantly worse "
        f"than the best, per σ)\n{PRESET_NAMES[preset]}",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    from hotcold.experiments.figures import save_figure

    save_figure(fig, path)
    plt.close(fig)


def _fmt(v: float, nd: int = 2) -> str:
    return "–" if v is None or not np.isfinite(v) else f"{v:.{nd}f}"


def _static_rows(study: PhiStudy) -> list[str]:
    rows = []
    for s in study.static:
        rows.append(
            f"| {s.analysis} | {s.measure} (lower is better; {s.excluded} excluded) | "
            f"{study.static_phis} | **{s.best_phi}°** | {_fmt(s.best_value, 4)} | "
            f"{_fmt(s.at(90), 4)} | {_fmt(s.at(135), 4)} | {_fmt(s.at(137), 4)} |"
        )
    return rows


def _dynamic_rows(study: PhiStudy) -> list[str]:
    rows = []
    for r in study.optima.itertuples():
        better = "lower" if LOWER_IS_BETTER[r.kpi] else "higher"
        nd = 2 if r.kpi == "avg_distance_m" else 1
        rows.append(
            f"| simulation, {PRESET_NAMES[r.preset]}, σ = {r.sigma_db:g} dB | "
            f"{KPIS[r.kpi]} ({better} is better) | grid | {r.best_phi:g}°"
            f"{f' (tied with {r.tied} more)' if r.tied else ''}; indistinguishable: "
            f"{_phi_set(r.indistinguishable)} | "
            f"{_fmt(r.best, nd)} | {_fmt(r.at_90, nd)} | {_fmt(r.at_135, nd)} | "
            f"{_fmt(r.at_137, nd)} |"
        )
    return rows


def _phi_set(phis: Sequence[float]) -> str:
    """A set of φ in words: ``"120°–150° (4 φ)"`` when it is a run of the grid, else listed."""
    vals = sorted(phis)
    if len(vals) > 4:
        return f"{len(vals)} φ, {vals[0]:g}°–{vals[-1]:g}°"
    return ", ".join(f"{v:g}°" for v in vals)


def _verdict(study: PhiStudy) -> list[str]:
    ex, num = study.static
    opt = study.optima
    n = len(opt)
    near = int((opt["gap_137"] <= NEAR_BEST).sum())
    over_90 = int(opt["better_137_than_90"].sum())
    dist = opt[opt["kpi"] == "avg_distance_m"]
    best_phis = ", ".join(
        f"{r.best_phi:g}° (σ = {r.sigma_db:g}, {PRESET_NAMES[r.preset]})" for r in dist.itertuples()
    )
    example = dist[(dist["preset"] == "reference") & np.isclose(dist["sigma_db"], 2.0)]
    ex_line = ""
    if len(example):
        e = example.iloc[0]
        ex_line = (
            f" For example, reference model at σ = 2 dB: {e['at_137']:.2f} m at 137° against "
            f"{e['at_90']:.2f} m at 90° (best on the grid: {e['best_phi']:g}°, {e['best']:.2f} m)."
        )
    static_line = (
        f"Over {study.static_phis}, the exhaustive analysis is best at **{ex.best_phi}°** "
        f"({_fmt(ex.best_value, 4)} mean steps, against {_fmt(ex.at(135), 4)} at 135° and "
        f"{_fmt(ex.at(137), 4)} at 137°), and the numerical analysis at **{num.best_phi}°** "
        f"({_fmt(num.best_value, 4)} rotations; 137°: {_fmt(num.at(137), 4)}). "
    )
    static_picks = {s.best_phi for s in study.static} - {None}
    supported = near >= n / 2 and over_90 >= n / 2
    if 137 in static_picks:
        static_words = "one of the static analyses picks 137° on these φ"
    else:
        static_words = (
            f"the static analyses do not pick 137° once φ is free (they pick "
            f"{' and '.join(f'{p}°' for p in sorted(static_picks))}); the paper's own "
            "searches stop at its 121°–143° window, drawn from the geometric argument"
        )
    dynamic_words = (
        "the simulation with a moving target supports the choice: 137° is within "
        f"{100 * NEAR_BEST:.0f}% of the best simulated φ in at least half of the cases and "
        "better than 90° in at least half"
        if supported
        else "the simulation with a moving target does not single 137° out (the counts above "
        "fall short of half the cases), so on this evidence 137° is one reasonable choice "
        "among several rather than an optimum"
    )
    rests = (
        " The case for 137° therefore rests on the dynamic evaluation, not on the static "
        "analyses the paper gives for it."
        if supported and 137 not in static_picks
        else ""
    )
    meaning = f"**What it means for 137°:** {static_words}; {dynamic_words}.{rests}"
    return [
        static_line
        + f"In the simulation (moving target, shadowing), the best φ on the grid for the "
        f"average distance is {best_phis}.{ex_line}",
        "",
        f"Over the {n} simulated (model, σ, KPI) cases, 137° is within {100 * NEAR_BEST:.0f}% "
        f"of the best simulated φ in {near}, statistically indistinguishable from the best "
        f"(its paired interval against the best φ reaches zero; 95 % simultaneous over the "
        f"grid) in {int(opt['137_indistinguishable'].sum())}, and better than 90° in "
        f"{over_90}. The observed best φ of a case is one of the indistinguishable set; "
        "among overlapping intervals it is a winner of noise, not an optimum.",
        "",
        meaning,
    ]


def _section_md(study: PhiStudy) -> str:
    ex = study.static[0]
    never = ex.phis[ex.extra["non_converging_runs"] > 0]
    capped = ex.phis[ex.extra["capped_runs"] > 0]
    from hotcold.analysis.exhaustive_outputs import angle_ranges

    lines = [
        '<a id="kpi_vs_phi"></a>',
        "",
        "## φ over its whole range: static versus dynamic optimum",
        "",
        "The paper searches φ only in 121°–143°. Here the static analyses of section 4 and "
        "the simulation of section 5.1 are run over the whole range and set side by side. "
        f"Simulation: Hot-Cold SWS {PHI_SWS}, robot 7.2 km/h, σ = "
        f"{', '.join(f'{s:g}' for s in PHI_SIGMAS)} dB, {study.seeds} seeds per setting, φ "
        f"grid {', '.join(f'{p:g}' for p in sorted(study.kpis['x'].unique()))}°. Static "
        f"analyses at φ {study.static_phis} (exhaustive {ex.seconds:.1f} s, numerical "
        f"{study.static[1].seconds:.1f} s"
        + ("; reused from an earlier run of the same code" if study.static_reused else "")
        + "; data in [phi_static.csv](figures/phi_static.csv)).",
        "",
        "| analysis | measure | φ | optimum | value | at 90° | at 135° | at 137° |",
        "|---|---|---|---|---|---|---|---|",
        *_static_rows(study),
        *_dynamic_rows(study),
        "",
        f"Exhaustive walks proven never to halt occur at φ {angle_ranges(never)}; walks "
        f"stopped at the 10,000-step cap at φ {angle_ranges(capped)} (see docs/analysis.md).",
        "",
        *_verdict(study),
        "",
    ]
    for preset in PRESETS:
        if (study.kpis["preset"] == preset).any():
            lines += [
                f"**{PRESET_NAMES[preset]}** ([CSV](figures/kpi_vs_phi-{preset}.csv))",
                "",
                f"![KPIs vs φ ({PRESET_NAMES[preset]})](figures/kpi_vs_phi-{preset}.png)",
                "",
            ]
    return "\n".join(lines)


def study_grids(seeds: Sequence[int], quick: bool, cycles: int | None = None) -> list[Grid]:
    """The sweep grids of the study: φ every 30° with ``quick``, else every 10°."""
    return phi_grids(seeds, phi_values(QUICK_STEP if quick else FULL_STEP), cycles=cycles)


def run_phi_study(
    table: pd.DataFrame,
    fig_dir: str | Path,
    quick: bool,
    whole_range: bool | None = None,
    cache_dir: str | Path | None = None,
) -> tuple[PhiStudy, list[Path], str, str]:
    """Build and write the study from a sweep table that holds :func:`study_grids`' runs.

    ``whole_range`` (default: not ``quick``): the static analyses at every whole degree
    1-359 (about a minute of exhaustive walks on two cores), else at the simulated φ only.
    """
    phis = phi_values(QUICK_STEP if quick else FULL_STEP)
    whole = (not quick) if whole_range is None else whole_range
    static = list(range(1, 360)) if whole else sorted({int(p) for p in phis if p.is_integer()})
    label = "1–359 (every whole degree)" if whole else "the simulated grid"
    study = build_phi_study(table, phis, static, label, cache_dir)
    paths, md, page = write_phi_study(study, fig_dir)
    return study, paths, md, page


def write_phi_study(study: PhiStudy, fig_dir: str | Path) -> tuple[list[Path], str, str]:
    """Draw the figures, write their CSVs; return the paths and the section (Markdown, HTML)."""
    fig_dir = Path(fig_dir)
    fig_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for preset in PRESETS:
        d = study.kpis[study.kpis["preset"] == preset]
        if d.empty:
            continue
        csv = fig_dir / f"kpi_vs_phi-{preset}.csv"
        d[["kpi", "series", "x", "y", "yerr", "plausible"]].sort_values(
            ["kpi", "series", "x"]
        ).to_csv(csv, index=False)
        png = fig_dir / f"kpi_vs_phi-{preset}.png"
        _draw(study, preset, png)
        paths += [png, png.with_suffix(".pdf"), csv]
    static = pd.DataFrame({"phi": study.static[0].phis})
    for s in study.static:
        static[s.analysis.split(" ")[0] + "_value"] = s.values
        for k, v in s.extra.items():
            static[f"{s.analysis.split(' ')[0]}_{k}"] = v
    static_csv = fig_dir / "phi_static.csv"
    static.to_csv(static_csv, index=False)
    paths.append(static_csv)
    md = _section_md(study)
    from hotcold.experiments.report import markdown_html

    return paths, md, markdown_html(md, allow_html=True)
