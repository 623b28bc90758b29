"""`hotcold reproduce` on a tiny run: every figure (valid PNG + its CSV), every claim, report."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from hotcold.cli import app
from hotcold.experiments.claims import CLAIMS, evaluate_claims
from hotcold.experiments.figures import (
    EKF_SIGMAS,
    FIGURES,
    KALMAN_RS,
    SIGMAS,
    SPEEDS,
    SWS_ALL,
    SWS_COMPARE,
    FigureData,
)
from hotcold.experiments.grid import PRESETS
from hotcold.experiments.reproduce import reproduce

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("repro")
    # the static phi analyses at the simulated phi only: the whole range takes about a minute
    return reproduce(out, seeds=2, cycles=300, workers=0, progress=False, phi_whole_range=False)


def test_every_figure_is_a_png_with_its_csv(run) -> None:
    fig_dir = run.out_dir / "figures"
    for name in FIGURES:
        for preset in PRESETS:
            png = fig_dir / f"{name}-{preset}.png"
            csv = fig_dir / f"{name}-{preset}.csv"
            assert png.read_bytes()[:8] == PNG_MAGIC
            img = mpimg.imread(png)
            assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
            data = pd.read_csv(csv)
            assert list(data.columns) == ["series", "x", "y", "yerr"] and len(data)


def _series(run, name: str, preset: str = "reference") -> pd.DataFrame:
    return pd.read_csv(run.out_dir / "figures" / f"{name}-{preset}.csv")


def test_figures_have_the_expected_series(run) -> None:
    d = _series(run, "diff_avg_distance")
    assert set(d.series) == {f"σ = {s:g}" for s in SIGMAS} | {"mean ± std over σ"}
    assert sorted(d.x.unique()) == list(SWS_ALL)
    assert (d.y >= 0).all() and (
        d.groupby("series").y.min()[lambda s: s.index != "mean ± std over σ"] == 0
    ).all()
    assert d[d.series == "mean ± std over σ"].yerr.notna().all()
    for name in ("avg_distance_vs_sigma", "cycles_in_range_vs_sigma", "cycles_in_halt_vs_sigma"):
        d = _series(run, name)
        expected = {f"Hot-Cold SWS {w}" for w in SWS_COMPARE} | {
            "trilateration",
            "control (static)",
        }
        assert set(d.series) == expected
        assert sorted(d.x.unique()) == list(SIGMAS)
    d = _series(run, "avg_distance_vs_speed")
    assert sorted(d.x.unique()) == list(SPEEDS)
    assert {"trilateration", "control (static)"} <= set(d.series)
    assert {f"Hot-Cold SWS {w}" for w in SWS_ALL} <= set(d.series)
    d = _series(run, "ekf_correct_vs_r")
    assert set(d.series) == {f"EKF σ = {s:g}" for s in EKF_SIGMAS} | {
        f"window mean σ = {s:g}" for s in EKF_SIGMAS
    }
    assert sorted(d.x.unique()) == list(KALMAN_RS)
    assert ((d.y >= 0) & (d.y <= 100)).all()
    # the plotted values are the mean over seeds of the sweep table
    table = pd.read_parquet(run.out_dir / "sweep.parquet")
    ctrl = table[
        (table.preset == "reference")
        & (table.policy == "static")
        & (table.sigma_db == 2.0)
        & (table.robot_speed_kmh == 7.2)
    ]
    d = _series(run, "avg_distance_vs_sigma")
    v = d[(d.series == "control (static)") & (d.x == 2.0)].y.item()
    assert v == pytest.approx(ctrl.avg_distance_m.mean())


def test_figures_name_their_radio_model(run) -> None:
    for f in run.figures:
        assert ("reference model" if f.preset == "reference" else "paper's equation") in f.title


def test_report_lists_every_figure_and_claim(run) -> None:
    md = run.report_md.read_text()
    page = run.report_html.read_text()
    for name in FIGURES:
        for preset in PRESETS:
            assert f"(figures/{name}-{preset}.png)" in md
            assert f'src="figures/{name}-{preset}.png"' in page
            assert f"figures/{name}-{preset}.csv" in md
    for cid, _figure, paper, _criterion, _check in CLAIMS:
        assert cid in md and paper in md
        assert cid in page
    assert {c.id for c in run.claims if c.preset == "reference"} == {c[0] for c in CLAIMS}
    assert all(c.holds is not None for c in run.claims)
    assert "| holds |" in md and "<table>" in page
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>")


def test_report_has_the_trilateration_design_space(run) -> None:
    md = run.report_md.read_text()
    page = run.report_html.read_text()
    png = run.out_dir / "figures" / "trilateration-scan.png"
    assert png.read_bytes()[:8] == PNG_MAGIC and png in run.pngs
    assert "## Trilateration: design space and comparison" in md
    assert "(figures/trilateration-scan.png)" in md
    # the section says which design the figures use; its Markdown is rendered, not quoted
    assert "use the default design, `moving_lsq`" in md
    assert "<code>moving_lsq</code>" in page and 'src="figures/trilateration-scan.png"' in page
    assert "<h2>Trilateration: design space and comparison</h2>" in page


def test_claims_follow_the_data() -> None:
    """A claim's verdict is computed, not fixed: flipping the data flips it."""

    def diff_fig(best: int) -> FigureData:
        rows = [("mean ± std over σ", w, abs(w - best) + 1.0, 0.5) for w in SWS_ALL]
        data = pd.DataFrame(rows, columns=["series", "x", "y", "yerr"])
        return FigureData("diff_avg_distance", "reference", "t", "x", "y", data)

    for best, holds in ((5, True), (9, False), (2, False)):
        claim = next(
            c for c in evaluate_claims([diff_fig(best)], "reference") if c.id == "sws-distance"
        )
        assert claim.holds is holds and f"best SWS {best}" in claim.measured
    missing = next(c for c in evaluate_claims([], "reference") if c.id == "control-30m")
    assert missing.holds is None


def test_cli_quick_shape(tmp_path: Path) -> None:
    r = CliRunner().invoke(
        app,
        [
            "reproduce",
            "--out",
            str(tmp_path),
            "--seeds",
            "1",
            "--cycles",
            "100",
            "--workers",
            "0",
            "--no-progress",
            "--phi-grid-only",
        ],
    )
    assert r.exit_code == 0, r.output
    assert "claims hold" in r.output and (tmp_path / "report.html").exists()
    assert np.isfinite(pd.read_parquet(tmp_path / "sweep.parquet").avg_distance_m).all()
