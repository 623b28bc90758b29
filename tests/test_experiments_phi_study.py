"""The φ study of the reproduction report: static versus dynamic optimum of the rotation angle."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from hotcold.experiments.phi_study import (
    MARKED_PHIS,
    PHI_SIGMAS,
    PHI_SWS,
    QUICK_STEP,
    dynamic_optima,
    phi_grids,
    phi_values,
)
from hotcold.experiments.reproduce import reproduce


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("phi")
    return reproduce(out, quick=True, cycles=200, workers=0, progress=False)


def test_grid_values_and_settings() -> None:
    assert phi_values(30) == (
        30.0,
        60.0,
        90.0,
        120.0,
        135.0,
        137.0,
        150.0,
        180.0,
        210.0,
        240.0,
        270.0,
        300.0,
        330.0,
    )
    full = phi_values(10)
    assert len(full) == 37 and set(MARKED_PHIS) <= set(full)
    points = [p for g in phi_grids([1, 2], [90.0, 137.0]) for p in g.points()]
    assert len(points) == 2 * len(PHI_SIGMAS) * 2  # phi x sigma x preset
    assert {p.config.policy.phi_deg for p in points} == {90.0, 137.0}
    assert {p.config.policy.sws for p in points} == {PHI_SWS}
    with pytest.raises(ValueError, match="phi step"):
        phi_values(0)


def test_section_and_figures_exist(run) -> None:
    md = run.report_md.read_text()
    page = run.report_html.read_text()
    assert "## φ over its whole range: static versus dynamic optimum" in md
    assert 'id="kpi_vs_phi"' in page and "What it means for 137°" in page
    for preset in ("reference", "paper"):
        png = run.out_dir / "figures" / f"kpi_vs_phi-{preset}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"(figures/kpi_vs_phi-{preset}.png)" in md
        assert f'src="figures/kpi_vs_phi-{preset}.png"' in page
    assert "What it means for 137°" in md
    assert '<a href="figures/kpi_vs_phi-reference.csv">CSV</a>' in page and "](" not in page


def test_csv_has_the_right_series(run) -> None:
    d = pd.read_csv(run.out_dir / "figures" / "kpi_vs_phi-reference.csv")
    assert list(d.columns) == ["kpi", "series", "x", "y", "yerr", "plausible"]
    assert set(d.kpi) == {"avg_distance_m", "cycles_in_range"}
    assert set(d.series) == {f"σ = {s:g} dB" for s in PHI_SIGMAS}
    assert sorted(d.x.unique()) == list(phi_values(QUICK_STEP))
    # the plotted values are the seed means of the sweep table
    table = pd.read_parquet(run.out_dir / "sweep.parquet")
    runs = table[
        (table.preset == "reference")
        & (table.policy == "hotcold")
        & (table.sws == PHI_SWS)
        & (table.estimator == "mean")
        & (table.robot_speed_kmh == 7.2)
        & (table.sigma_db == 2.0)
        & (table.phi_deg == 90.0)
    ]
    assert len(runs) == 5
    v = d[(d.kpi == "avg_distance_m") & (d.series == "σ = 2 dB") & (d.x == 90.0)].y.item()
    assert v == pytest.approx(runs.avg_distance_m.mean())
    static = pd.read_csv(run.out_dir / "figures" / "phi_static.csv")
    assert sorted(static.phi) == sorted({int(p) for p in phi_values(QUICK_STEP)})


def test_dynamic_optimum_is_what_the_data_says(run) -> None:
    d = pd.read_csv(run.out_dir / "figures" / "kpi_vs_phi-reference.csv")
    opt = run.phi_study.optima
    md = run.report_md.read_text()
    for sigma in PHI_SIGMAS:
        dist = d[(d.kpi == "avg_distance_m") & (d.series == f"σ = {sigma:g} dB")]
        row = opt[
            (opt.preset == "reference") & (opt.kpi == "avg_distance_m") & (opt.sigma_db == sigma)
        ].iloc[0]
        assert row.best_phi == dist.loc[dist.y.idxmin(), "x"]
        assert row.best == pytest.approx(dist.y.min())
        line = f"| simulation, reference model, σ = {sigma:g} dB | average distance [m]"
        assert f"{line} (lower is better) | grid | {row.best_phi:g}°" in md
        inr = d[(d.kpi == "cycles_in_range") & (d.series == f"σ = {sigma:g} dB")]
        row = opt[
            (opt.preset == "reference") & (opt.kpi == "cycles_in_range") & (opt.sigma_db == sigma)
        ].iloc[0]
        assert row.best == pytest.approx(inr.y.max())
    ex = run.phi_study.static[0]
    finite = np.isfinite(ex.values)
    assert ex.best_phi == int(ex.phis[finite][np.argmin(ex.values[finite])])


def test_dynamic_optima_follow_the_data() -> None:
    """Moving the minimum moves the optimum; the verdict inputs are computed, not fixed."""
    rows = []
    for best in (90.0, 137.0):
        for phi in MARKED_PHIS + (200.0,):
            y = 10.0 + abs(phi - best)
            rows += [
                ("reference", "avg_distance_m", "σ = 2 dB", 2.0, phi, y, 0.1),
                ("reference", "cycles_in_range", "σ = 2 dB", 2.0, phi, 100 - y, 0.1),
            ]
        kpis = pd.DataFrame(rows, columns=["preset", "kpi", "series", "sigma_db", "x", "y", "yerr"])
        opt = dynamic_optima(kpis).set_index("kpi")
        assert opt.loc["avg_distance_m", "best_phi"] == best
        assert opt.loc["cycles_in_range", "best_phi"] == best
        assert bool(opt.loc["avg_distance_m", "better_137_than_90"]) is (best == 137.0)
        rows = []


def test_the_marked_set_is_the_phi_indistinguishable_from_the_best(run) -> None:
    """A plain recomputation: per σ, the paired per-seed difference of each φ from the
    observed best, a scipy Student-t interval at 1 − 0.05/(grid − 1); marked iff it reaches
    the best's side of zero. The best itself is always marked."""
    from scipy import stats

    d = pd.read_csv(run.out_dir / "figures" / "kpi_vs_phi-reference.csv")
    table = pd.read_parquet(run.out_dir / "sweep.parquet")
    t = table[
        (table.preset == "reference") & (table.policy == "hotcold") & (table.sws == PHI_SWS)
        & (table.estimator == "mean") & (table.robot_speed_kmh == 7.2)
    ]  # fmt: skip
    for (kpi, series), g in d.groupby(["kpi", "series"]):
        sigma = float(series.split(" ")[2])
        sign = 1.0 if kpi == "avg_distance_m" else -1.0
        best = g.loc[(sign * g.y).idxmin(), "x"]
        runs = t[t.sigma_db == sigma].pivot_table(index="seed", columns="phi_deg", values=kpi)
        level = 1 - 0.05 / (len(g) - 1)
        for _, r in g.iterrows():
            diff = sign * (runs[r.x] - runs[best]).to_numpy()
            if r.x == best:
                expected = True
            elif diff.std(ddof=1) == 0:
                expected = diff.mean() <= 0
            else:
                lo = stats.t.interval(level, len(diff) - 1, diff.mean(), stats.sem(diff))[0]
                expected = lo <= 0
            assert bool(r.plausible) == bool(expected), (kpi, series, r.x)
