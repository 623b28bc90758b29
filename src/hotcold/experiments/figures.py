"""The simulation figures of the paper's section 5.1, computed from a sweep's results table.

Each figure is first reduced to its plotted series (:class:`FigureData`: a long table of
``series, x, y, ylo, yhi``, where ``ylo``/``yhi`` bound the drawn spread and are NaN where
none is drawn), then drawn with matplotlib (Agg). :func:`render` writes
``<name>-<preset>.png``, a PDF of it and ``<name>-<preset>.csv`` holding exactly the plotted
series. Every title names the radio model. A KPI value of a setting is its mean over the seeds,
with a 95 % bootstrap interval of that mean as error bars; the φ study's runs at other
angles than the paper's φ = 137° are not part of these figures.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = [
    "EKF_SIGMAS",
    "EKF_SWS",
    "FIGURES",
    "KALMAN_RS",
    "SIGMAS",
    "SPEEDS",
    "SPEED_SIGMA",
    "SWS_ALL",
    "SWS_COMPARE",
    "DEFAULT_PHI",
    "DEFAULT_SPEED",
    "FigureData",
    "build_figures",
    "default_rows",
    "model_details",
    "model_label",
    "render",
    "save_figure",
    "series_styles",
]

SIGMAS = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
SWS_ALL = tuple(range(1, 11))
SWS_COMPARE = (3, 4, 5, 6, 7)
SPEEDS = (3.6, 7.2, 10.8, 14.4, 18.0)
SPEED_SIGMA = 2.0
KALMAN_RS = (0.1, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
EKF_SIGMAS = (1.0, 2.0, 4.0)
EKF_SWS = 4
DEFAULT_SPEED = 7.2
#: the paper's rotation angle; the φ study's runs at other angles are not part of the figures
DEFAULT_PHI = 137.0
#: confidence level of the error bars (over seeds) of the KPI figures
BAR_LEVEL = 0.95
BOOTSTRAP_RESAMPLES = 4000
BOOTSTRAP_SEED = 20240501

#: the trilateration designs of the figures: the default (the project's strongest) and the
#: paper's eq. 1 (the zig-zag design)
DEFAULT_DESIGN = "moving_lsq"
TRILATERATION = "trilateration"
TRILATERATION_EQ1 = "trilateration, eq. 1"

KPI_LABELS = {
    "avg_distance_m": "average distance [m]",
    "cycles_in_range": "cycles in range [cycles]",
    "cycles_in_halt": "cycles in halt [cycles]",
}
KPI_UNITS = {"avg_distance_m": "m", "cycles_in_range": "cycles", "cycles_in_halt": "cycles"}
MEAN_OVER_SIGMA = "mean over σ (band: quartiles over σ)"
COLUMNS = ["series", "x", "y", "ylo", "yhi"]

#: figure names in report order
FIGURES = (
    "diff_avg_distance",
    "diff_cycles_in_range",
    "diff_cycles_in_halt",
    "avg_distance_vs_sigma",
    "cycles_in_range_vs_sigma",
    "cycles_in_halt_vs_sigma",
    "avg_distance_vs_speed",
    "ekf_correct_vs_r",
)


@dataclass
class FigureData:
    """One figure's plotted series and labels.

    ``data`` has the columns ``series, x, y, ylo, yhi``; ``ylo``/``yhi`` bound the drawn
    spread (an error bar or a band; NaN where none is drawn).
    """

    name: str
    preset: str
    title: str
    xlabel: str
    ylabel: str
    data: pd.DataFrame  # series, x, y, ylo, yhi
    dashed: set[str] = field(default_factory=set)
    logx: bool = False
    caption: str = ""

    @property
    def stem(self) -> str:
        return f"{self.name}-{self.preset}"


def model_details(preset: str, table: pd.DataFrame) -> str:
    """What a preset's radio model is, with its communication range (no model name)."""
    rng = float(table["range_m"].iloc[0]) if len(table) else float("nan")
    if preset == "reference":
        return f"published simulator's link budget, R = {rng:.1f} m"
    return f"eq. 2, Algorithm 1, 2-cycle turns, R = {rng:.1f} m"


def model_label(preset: str, table: pd.DataFrame) -> str:
    """A plain-words name of a preset's radio model, with its communication range."""
    name = "reference model" if preset == "reference" else "paper's equation"
    return f"{name} ({model_details(preset, table)})"


def _isclose(col: pd.Series, value: float) -> pd.Series:
    return pd.Series(np.isclose(col.to_numpy(dtype=float), value), index=col.index)


def _select(t: pd.DataFrame, **eq: object) -> pd.DataFrame:
    mask = pd.Series(True, index=t.index)
    for col, v in eq.items():
        mask &= _isclose(t[col], float(v)) if isinstance(v, float) else t[col] == v
    return t[mask]


def default_rows(t: pd.DataFrame, vary: Sequence[str] = (), **eq: object) -> pd.DataFrame:
    """The rows ``eq`` selects, at the default robot speed and φ unless given or in ``vary``
    (the default φ only among the rows of followers that have a φ: each follower's options
    are its own columns, empty in the rows of the others)."""
    t = _select(t, **eq)
    if "robot_speed_kmh" not in vary and "robot_speed_kmh" not in eq:
        t = _select(t, robot_speed_kmh=DEFAULT_SPEED)
    if "phi_deg" not in vary and "phi_deg" not in eq and "phi_deg" in t:
        phi = t["phi_deg"]
        t = t[phi.isna() | _isclose(phi, DEFAULT_PHI)]
    return t


def _hotcold(t: pd.DataFrame, speed: float = DEFAULT_SPEED) -> pd.DataFrame:
    return default_rows(t, policy="hotcold", estimator="mean", robot_speed_kmh=speed)


def _mean(t: pd.DataFrame, by: list[str], kpi: str) -> pd.Series:
    return t.groupby(by)[kpi].mean()


def _mean_ci(t: pd.DataFrame, by: list[str], kpi: str) -> pd.DataFrame:
    """Mean over seeds and its bootstrap percentile interval (BAR_LEVEL) per group.

    A percentile interval stays within the range of the data, so the bars of a KPI that
    cannot be negative do not reach below zero (a t-interval over five seeds would). The
    resampling generator is seeded: a figure is a function of its table."""
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    rows = []
    for key, g in t.groupby(by)[kpi]:
        v = g.to_numpy(dtype=float)
        if v.size > 1:
            idx = rng.integers(0, v.size, size=(BOOTSTRAP_RESAMPLES, v.size))
            lo, hi = np.quantile(v[idx].mean(axis=1), [0.5 - BAR_LEVEL / 2, 0.5 + BAR_LEVEL / 2])
        else:
            lo = hi = np.nan
        rows.append((*(key if isinstance(key, tuple) else (key,)), v.mean(), lo, hi))
    out = pd.DataFrame(rows, columns=[*by, "mean", "lo", "hi"])
    return out.set_index(by)


def _diff_vs_sws(t: pd.DataFrame, kpi: str) -> pd.DataFrame:
    """Per σ, each SWS's distance from the best SWS (min for distance, max otherwise)."""
    m = _mean(_hotcold(t), ["sigma_db", "sws"], kpi).unstack("sws")
    m = m.loc[[s for s in SIGMAS if s in m.index], [w for w in SWS_ALL if w in m.columns]]
    diff = (
        m.sub(m.min(axis=1), axis=0) if kpi == "avg_distance_m" else (-m.sub(m.max(axis=1), axis=0))
    )
    rows = []
    for sigma, r in diff.iterrows():
        for sws, v in r.items():
            rows.append((f"σ = {sigma:g} dB", int(sws), float(v), np.nan, np.nan))
    for sws in diff.columns:
        col = diff[sws]
        q1, q3 = (float(col.quantile(q)) for q in (0.25, 0.75))
        rows.append((MEAN_OVER_SIGMA, int(sws), float(col.mean()), q1, q3))
    return pd.DataFrame(rows, columns=COLUMNS)


def _vs(t: pd.DataFrame, kpi: str, axis: str, sws_list: Sequence[int], fixed: dict) -> pd.DataFrame:
    rows = []
    hc = default_rows(t, vary=(axis,), policy="hotcold", estimator="mean", **fixed)
    m = _mean_ci(hc, ["sws", axis], kpi)
    for sws in sws_list:
        if sws in m.index.get_level_values(0):
            for x, v in m.loc[sws].iterrows():
                rows.append((f"Hot-Cold SWS {sws}", float(x), v["mean"], v["lo"], v["hi"]))
    baselines: list[tuple[str, dict]] = [
        (TRILATERATION, {"policy": "trilateration", "design": DEFAULT_DESIGN}),
        (TRILATERATION_EQ1, {"policy": "trilateration", "design": "static_lls"}),
        ("control (static)", {"policy": "static"}),
    ]
    for label, eq in baselines:
        if "design" in eq and "design" not in t:
            continue
        sel = default_rows(t, vary=(axis,), **eq, **fixed)
        if sel.empty:  # the eq.-1 design is run at the σ figures' settings only
            continue
        m = _mean_ci(sel, [axis], kpi)
        rows.extend((label, float(x), v["mean"], v["lo"], v["hi"]) for x, v in m.iterrows())
    return pd.DataFrame(rows, columns=COLUMNS)


def _ekf(t: pd.DataFrame) -> pd.DataFrame:
    rows = []
    base = default_rows(t, policy="hotcold", sws=EKF_SWS)
    for sigma in EKF_SIGMAS:
        at = _select(base, sigma_db=sigma)
        k = (
            at[at["estimator"] == "kalman"]
            .groupby("kalman_r")[["correct_decisions", "decisions"]]
            .sum()
        )
        for r, v in k.iterrows():
            rows.append((f"EKF σ = {sigma:g} dB", float(r), _pct(v), np.nan, np.nan))
        mean = at[at["estimator"] == "mean"][["correct_decisions", "decisions"]].sum()
        if len(k) and mean["decisions"] > 0:
            for r in k.index:  # a flat dashed reference line across the R axis
                rows.append((f"window mean σ = {sigma:g} dB", float(r), _pct(mean), np.nan, np.nan))
    return pd.DataFrame(rows, columns=COLUMNS)


def _pct(v: pd.Series) -> float:
    return (
        100.0 * float(v["correct_decisions"]) / float(v["decisions"]) if v["decisions"] else np.nan
    )


def build_figures(
    table: pd.DataFrame, preset: str, names: Sequence[str] | None = None
) -> list[FigureData]:
    """The figures of section 5.1 (all, or those in ``names``) for one preset's rows."""
    t = table[table["preset"] == preset]
    label = model_label(preset, t)
    want = set(FIGURES if names is None else names)
    figs: list[FigureData] = []
    for kpi, cap in (
        ("avg_distance_m", "difference from the minimum average distance"),
        ("cycles_in_range", "difference from the maximum cycles in range"),
        ("cycles_in_halt", "difference from the maximum cycles in halt"),
    ):
        name = f"diff_{kpi.removesuffix('_m')}"
        if name not in want:
            continue
        figs.append(
            FigureData(
                name=name,
                preset=preset,
                title=f"Hot-Cold: {cap} vs SWS\n{label}",
                xlabel="SWS, samples window size [samples]",
                ylabel=f"{cap} [{KPI_UNITS[kpi]}]",
                data=_diff_vs_sws(t, kpi),
                caption=f"{cap.capitalize()} (over SWS 1–10, per σ) versus SWS, for σ = 0–6 dB; "
                "the black line is the mean over σ, the grey band its first to third quartile "
                "over σ.",
            )
        )
    for kpi in ("avg_distance_m", "cycles_in_range", "cycles_in_halt"):
        name = f"{kpi.removesuffix('_m')}_vs_sigma"
        if name not in want:
            continue
        what = KPI_LABELS[kpi].split(" [")[0]
        figs.append(
            FigureData(
                name=name,
                preset=preset,
                title=f"{what.capitalize()} vs σ\n{label}",
                xlabel="σ of shadowing [dB]",
                ylabel=KPI_LABELS[kpi],
                data=_vs(t, kpi, "sigma_db", SWS_COMPARE, {"robot_speed_kmh": DEFAULT_SPEED}),
                caption=f"{what.capitalize()} versus σ, Hot-Cold with SWS 3–7, "
                "trilateration (the project's strongest, moving_lsq; dashed orange: the "
                "paper's eq. 1, static_lls) and the static control (robot speed 7.2 km/h); bars: "
                f"{100 * BAR_LEVEL:g} % bootstrap interval of the mean over seeds (points "
                "shifted sideways so that the bars do not overlap).",
            )
        )
    if "avg_distance_vs_speed" in want:
        figs.append(
            FigureData(
                name="avg_distance_vs_speed",
                preset=preset,
                title=f"Average distance vs robot speed, σ = {SPEED_SIGMA:g} dB\n{label}",
                xlabel="robot speed [km/h]",
                ylabel=KPI_LABELS["avg_distance_m"],
                data=_vs(
                    t, "avg_distance_m", "robot_speed_kmh", SWS_ALL, {"sigma_db": SPEED_SIGMA}
                ),
                caption="Average distance versus robot speed (target 3.6 km/h, σ = 2 dB), "
                "Hot-Cold with SWS 1–10, trilateration and the static control; bars: "
                f"{100 * BAR_LEVEL:g} % bootstrap interval of the mean over seeds (points "
                "shifted sideways so that the bars do not overlap).",
            )
        )
    if "ekf_correct_vs_r" in want:
        ekf = _ekf(t)
        figs.append(
            FigureData(
                name="ekf_correct_vs_r",
                preset=preset,
                title=f"Correct Hot/Cold indications: EKF vs window mean (SWS {EKF_SWS})\n{label}",
                xlabel="EKF observation-noise covariance R [dB²]",
                ylabel="correct Hot/Cold indications [%]",
                data=ekf,
                dashed={s for s in ekf["series"].unique() if s.startswith("window mean")},
                logx=True,
                caption="Percentage of Hot/Cold indications that agree with the sign of the true "
                "change of the mean distance over the same pair of windows, EKF (Q = 1) versus "
                f"observation-noise covariance R; dashed: the window mean. SWS {EKF_SWS}.",
            )
        )
    return figs


#: markers of the Hot-Cold (or σ) series, in order; the baselines have their own
MARKERS = ("o", "v", "^", "<", ">", "p", "h", "P", "X", "d")
TRILATERATION_STYLE = {"color": "tab:red", "marker": "s", "ls": "-", "lw": 2.0, "markersize": 5}
TRILATERATION_EQ1_STYLE = {
    "color": "tab:orange", "marker": "X", "ls": "--", "lw": 1.8, "markersize": 5,
}  # fmt: skip
CONTROL_STYLE = {"color": "black", "marker": "D", "ls": ":", "lw": 1.8, "markersize": 4}


def series_styles(series: Sequence[str]) -> dict[str, dict]:
    """Matplotlib styles: the ordered series (SWS, σ) along viridis, each with its own
    marker; trilateration red squares, the control black diamonds, dotted; a dashed
    reference series shares its solid partner's colour."""
    import matplotlib

    def key(name: str) -> str:
        return name.replace("window mean ", "EKF ")

    special = (TRILATERATION, TRILATERATION_EQ1, "control (static)", MEAN_OVER_SIGMA)
    ordered = list(dict.fromkeys(key(s) for s in series if s not in special))
    cmap = matplotlib.colormaps["viridis"]
    colours = {
        s: cmap(0.85 * i / max(1, len(ordered) - 1)) if len(ordered) > 1 else cmap(0.3)
        for i, s in enumerate(ordered)
    }
    styles = {}
    for name in series:
        if name == TRILATERATION:
            styles[name] = dict(TRILATERATION_STYLE)
        elif name == TRILATERATION_EQ1:
            styles[name] = dict(TRILATERATION_EQ1_STYLE)
        elif name == "control (static)":
            styles[name] = dict(CONTROL_STYLE)
        elif name == MEAN_OVER_SIGMA:
            styles[name] = {"color": "black", "marker": "o", "ls": "-", "lw": 2.4, "markersize": 4}
        else:
            i = ordered.index(key(name))
            styles[name] = {
                "color": colours[key(name)],
                "marker": MARKERS[i % len(MARKERS)],
                "ls": "-",
                "lw": 1.2,
                "markersize": 4,
            }
    return styles


def save_figure(f, png: Path) -> list[Path]:
    """Save a matplotlib figure as ``png`` and, beside it, as PDF (atomically)."""
    out = []
    for path in (png, png.with_suffix(".pdf")):
        tmp = path.with_name(path.stem + ".tmp" + path.suffix)
        f.savefig(tmp, dpi=150 if path.suffix == ".png" else None)
        tmp.replace(path)
        out.append(path)
    return out


def render(fig: FigureData, out_dir: str | Path) -> tuple[Path, Path, Path]:
    """Draw ``fig`` to ``<stem>.png`` and ``<stem>.pdf``; write its series to ``<stem>.csv``."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    png = out_dir / f"{fig.stem}.png"
    csv = out_dir / f"{fig.stem}.csv"
    fig.data.to_csv(csv, index=False)
    series = list(dict.fromkeys(fig.data["series"]))
    styles = series_styles(series)
    f, ax = plt.subplots(figsize=(8.6, 4.8))
    barred = [
        n
        for n in series
        if n != MEAN_OVER_SIGMA and fig.data.loc[fig.data["series"] == n, "ylo"].notna().any()
    ]
    xs = np.sort(fig.data["x"].unique())
    step = float(np.min(np.diff(xs))) if xs.size > 1 and not fig.logx else 0.0
    for name in series:
        d = fig.data[fig.data["series"] == name].sort_values("x")
        if name in barred and step:  # shift sideways so that the error bars do not overlap
            k = len(barred)
            d = d.assign(x=d["x"] + 0.4 * step * (barred.index(name) - (k - 1) / 2) / k)
        style = styles[name]
        if name in fig.dashed:
            style.update(ls="--", marker=None)
        spread = d["ylo"].notna().any()
        if spread and name == MEAN_OVER_SIGMA:
            ax.fill_between(d["x"], d["ylo"], d["yhi"], color="0.6", alpha=0.35, lw=0, zorder=1)
            ax.plot(d["x"], d["y"], label=name, zorder=4, **style)
        elif spread:
            err = np.vstack([d["y"] - d["ylo"], d["yhi"] - d["y"]])
            ax.errorbar(d["x"], d["y"], yerr=err, capsize=2, elinewidth=0.7, label=name, **style)
        else:
            ax.plot(d["x"], d["y"], label=name, **style)
    if fig.logx:
        ax.set_xscale("log")
    if fig.name.startswith("diff_"):
        ax.set_ylim(bottom=0)
    if not fig.logx:
        ax.set_xticks(xs)
        ax.set_xticklabels([f"{x:g}" for x in xs])
    ax.set_title(fig.title, fontsize=10)
    ax.set_xlabel(fig.xlabel)
    ax.set_ylabel(fig.ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    f.tight_layout()
    save_figure(f, png)
    plt.close(f)
    return png, png.with_suffix(".pdf"), csv
