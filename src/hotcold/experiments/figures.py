"""The simulation figures of the paper's section 5.1, computed from a sweep's results table.

Each figure is first reduced to its plotted series (:class:`FigureData`: a long table of
``series, x, y, yerr``, where ``yerr`` is NaN unless error bars are drawn), then drawn with
matplotlib (Agg). :func:`render` writes ``<name>-<preset>.png`` and, beside it,
``<name>-<preset>.csv`` holding exactly the plotted series. Every title names the radio
model. A KPI value of a setting is its mean over the seeds.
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
    "FigureData",
    "build_figures",
    "model_label",
    "render",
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

KPI_LABELS = {
    "avg_distance_m": "average distance [m]",
    "cycles_in_range": "cycles in range",
    "cycles_in_halt": "cycles in halt",
}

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
    """One figure's plotted series and labels."""

    name: str
    preset: str
    title: str
    xlabel: str
    ylabel: str
    data: pd.DataFrame  # series, x, y, yerr
    dashed: set[str] = field(default_factory=set)
    logx: bool = False
    caption: str = ""

    @property
    def stem(self) -> str:
        return f"{self.name}-{self.preset}"


def model_label(preset: str, table: pd.DataFrame) -> str:
    """A plain-words name of a preset's radio model, with its communication range."""
    rng = float(table["range_m"].iloc[0]) if len(table) else float("nan")
    if preset == "reference":
        return f"reference model (published simulator's link budget, R = {rng:.1f} m)"
    return f"paper's equation (eq. 2, Algorithm 1, 2-cycle turns, R = {rng:.1f} m)"


def _isclose(col: pd.Series, value: float) -> pd.Series:
    return pd.Series(np.isclose(col.to_numpy(dtype=float), value), index=col.index)


def _select(t: pd.DataFrame, **eq: object) -> pd.DataFrame:
    mask = pd.Series(True, index=t.index)
    for col, v in eq.items():
        mask &= _isclose(t[col], float(v)) if isinstance(v, float) else t[col] == v
    return t[mask]


def _hotcold(t: pd.DataFrame, speed: float = DEFAULT_SPEED) -> pd.DataFrame:
    return _select(t, policy="hotcold", estimator="mean", robot_speed_kmh=speed)


def _mean(t: pd.DataFrame, by: list[str], kpi: str) -> pd.Series:
    return t.groupby(by)[kpi].mean()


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
            rows.append((f"σ = {sigma:g}", int(sws), float(v), np.nan))
    for sws in diff.columns:
        col = diff[sws]
        rows.append(("mean ± std over σ", int(sws), float(col.mean()), float(col.std(ddof=0))))
    return pd.DataFrame(rows, columns=["series", "x", "y", "yerr"])


def _vs(t: pd.DataFrame, kpi: str, axis: str, sws_list: Sequence[int], fixed: dict) -> pd.DataFrame:
    rows = []
    hc = _select(t, policy="hotcold", estimator="mean", **fixed)
    m = _mean(hc, ["sws", axis], kpi)
    for sws in sws_list:
        if sws in m.index.get_level_values(0):
            for x, v in m.loc[sws].items():
                rows.append((f"Hot-Cold SWS {sws}", float(x), float(v), np.nan))
    for policy, label in (("trilateration", "trilateration"), ("static", "control (static)")):
        m = _mean(_select(t, policy=policy, **fixed), [axis], kpi)
        rows.extend((label, float(x), float(v), np.nan) for x, v in m.items())
    return pd.DataFrame(rows, columns=["series", "x", "y", "yerr"])


def _ekf(t: pd.DataFrame) -> pd.DataFrame:
    rows = []
    base = _select(t, policy="hotcold", sws=EKF_SWS, robot_speed_kmh=DEFAULT_SPEED)
    for sigma in EKF_SIGMAS:
        at = _select(base, sigma_db=sigma)
        k = (
            at[at["estimator"] == "kalman"]
            .groupby("kalman_r")[["correct_decisions", "decisions"]]
            .sum()
        )
        for r, v in k.iterrows():
            rows.append((f"EKF σ = {sigma:g}", float(r), _pct(v), np.nan))
        mean = at[at["estimator"] == "mean"][["correct_decisions", "decisions"]].sum()
        if len(k) and mean["decisions"] > 0:
            for r in k.index:  # a flat dashed reference line across the R axis
                rows.append((f"window mean σ = {sigma:g}", float(r), _pct(mean), np.nan))
    return pd.DataFrame(rows, columns=["series", "x", "y", "yerr"])


def _pct(v: pd.Series) -> float:
    return (
        100.0 * float(v["correct_decisions"]) / float(v["decisions"]) if v["decisions"] else np.nan
    )


def build_figures(table: pd.DataFrame, preset: str) -> list[FigureData]:
    """Every figure of section 5.1 for one preset's rows of the sweep table."""
    t = table[table["preset"] == preset]
    label = model_label(preset, t)
    figs: list[FigureData] = []
    for kpi, cap in (
        ("avg_distance_m", "difference from the minimum average distance"),
        ("cycles_in_range", "difference from the maximum cycles in range"),
        ("cycles_in_halt", "difference from the maximum cycles in halt"),
    ):
        figs.append(
            FigureData(
                name=f"diff_{kpi.removesuffix('_m')}",
                preset=preset,
                title=f"Hot-Cold: {cap} vs SWS\n{label}",
                xlabel="SWS (samples window size)",
                ylabel=f"{cap} ({KPI_LABELS[kpi].split(' [')[0]})",
                data=_diff_vs_sws(t, kpi),
                caption=f"{cap.capitalize()} (over SWS 1–10, per σ) versus SWS, for σ = 0–6 dB; "
                "the black line is the mean over σ with its standard deviation.",
            )
        )
    for kpi in ("avg_distance_m", "cycles_in_range", "cycles_in_halt"):
        figs.append(
            FigureData(
                name=f"{kpi.removesuffix('_m')}_vs_sigma",
                preset=preset,
                title=f"{KPI_LABELS[kpi].split(' [')[0].capitalize()} vs σ\n{label}",
                xlabel="σ of shadowing [dB]",
                ylabel=KPI_LABELS[kpi],
                data=_vs(t, kpi, "sigma_db", SWS_COMPARE, {"robot_speed_kmh": DEFAULT_SPEED}),
                caption=f"{KPI_LABELS[kpi].capitalize()} versus σ, Hot-Cold with SWS 3–7, "
                "trilateration and the static control (robot speed 7.2 km/h).",
            )
        )
    figs.append(
        FigureData(
            name="avg_distance_vs_speed",
            preset=preset,
            title=f"Average distance vs robot speed, σ = {SPEED_SIGMA:g} dB\n{label}",
            xlabel="robot speed [km/h]",
            ylabel=KPI_LABELS["avg_distance_m"],
            data=_vs(t, "avg_distance_m", "robot_speed_kmh", SWS_ALL, {"sigma_db": SPEED_SIGMA}),
            caption="Average distance versus robot speed (target 3.6 km/h, σ = 2 dB), "
            "Hot-Cold with SWS 1–10, trilateration and the static control.",
        )
    )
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


def render(fig: FigureData, out_dir: str | Path) -> tuple[Path, Path]:
    """Draw ``fig`` to ``<stem>.png`` and write its series to ``<stem>.csv``."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    png = out_dir / f"{fig.stem}.png"
    csv = out_dir / f"{fig.stem}.csv"
    fig.data.to_csv(csv, index=False)
    series = list(dict.fromkeys(fig.data["series"]))

    def color_key(name: str) -> str:  # a dashed reference shares its solid series' colour
        return name.replace("window mean ", "EKF ")

    generic = list(
        dict.fromkeys(
            color_key(s)
            for s in series
            if s != "trilateration" and not s.startswith(("mean", "control"))
        )
    )
    if len(generic) > 8:  # many ordered series (SWS 1-10): a sequential map, no clashes
        cmap = plt.get_cmap("viridis")
        palette = {s: cmap(i / (len(generic) - 1) * 0.9) for i, s in enumerate(generic)}
    else:
        cmap = plt.get_cmap("tab10")
        palette = {s: cmap(i % 10) for i, s in enumerate(generic)}
    f, ax = plt.subplots(figsize=(8, 5), dpi=110)
    for name in series:
        d = fig.data[fig.data["series"] == name]
        style = {"color": palette.get(color_key(name)), "marker": "o", "markersize": 3, "lw": 1.2}
        if name in fig.dashed:
            style.update(ls="--", marker=None)
        if name.startswith("mean"):
            style.update(color="black", lw=2.2)
        if name.startswith("control"):
            style.update(color="dimgray", ls=":", lw=2)
        if name == "trilateration":
            style.update(color="crimson", lw=2, marker="s")
        if d["yerr"].notna().any():
            ax.errorbar(d["x"], d["y"], yerr=d["yerr"], capsize=3, label=name, **style)
        else:
            ax.plot(d["x"], d["y"], label=name, **style)
    if fig.logx:
        ax.set_xscale("log")
    ax.set_title(fig.title, fontsize=10)
    ax.set_xlabel(fig.xlabel)
    ax.set_ylabel(fig.ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2 if len(series) > 6 else 1, loc="best")
    f.tight_layout()
    tmp = png.with_name(png.name + ".tmp.png")
    f.savefig(tmp)
    plt.close(f)
    tmp.replace(png)
    return png, csv
