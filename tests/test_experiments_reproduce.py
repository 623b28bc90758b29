"""`hotcold reproduce` on a tiny run: every figure (PNG + PDF + CSV), every claim, the report."""

from __future__ import annotations

import json
import re
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from hotcold import __version__
from hotcold.cli import app
from hotcold.experiments.claims import BASELINES, CLAIMS, Verdict
from hotcold.experiments.figures import (
    EKF_SIGMAS,
    FIGURES,
    KALMAN_RS,
    MEAN_OVER_SIGMA,
    SIGMAS,
    SPEEDS,
    SWS_ALL,
    SWS_COMPARE,
    series_styles,
)
from hotcold.experiments.grid import PRESETS
from hotcold.experiments.reproduce import reproduce
from hotcold.experiments.sweep import parts_dir, read_parts

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
VERDICT_WORDS = re.compile(
    r"holds|does not hold|equivalent within ±[\d.]+ \w+|not resolved at [24] seeds \(budget spent\)"
)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("repro")
    # the static phi analyses at the simulated phi only: the whole range takes about a minute
    return reproduce(
        out,
        seeds=2,
        max_seeds=4,
        cycles=300,
        workers=0,
        progress=False,
        phi_whole_range=False,
        command="hotcold reproduce --seeds 2",
        testbed_iterations=20,
    )


@pytest.fixture(scope="module")
def rerun(run):
    """The same sweep again, redrawing one figure: nothing computed, everything reused."""
    before = run.report_md.read_text()
    again = reproduce(
        run.out_dir,
        seeds=2,
        max_seeds=4,
        cycles=300,
        workers=0,
        progress=False,
        figures=["avg_distance_vs_sigma", "avg_distance_vs_sigma"],
        command="hotcold reproduce --seeds 2 --figure avg_distance_vs_sigma",
    )
    return again, before


def test_every_figure_is_a_png_and_a_pdf_with_its_csv(run) -> None:
    fig_dir = run.out_dir / "figures"
    stems = [f"{n}-{p}" for n in FIGURES for p in PRESETS]
    stems += [f"kpi_vs_phi-{p}" for p in PRESETS] + ["trilateration-scan"]
    for stem in stems:
        png = fig_dir / f"{stem}.png"
        assert png.read_bytes()[:8] == PNG_MAGIC
        img = mpimg.imread(png)
        assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
        assert (fig_dir / f"{stem}.pdf").read_bytes()[:5] == b"%PDF-"
    for name in FIGURES:
        for preset in PRESETS:
            data = pd.read_csv(fig_dir / f"{name}-{preset}.csv")
            assert list(data.columns) == ["series", "x", "y", "ylo", "yhi"] and len(data)


def _series(run, name: str, preset: str = "reference") -> pd.DataFrame:
    return pd.read_csv(run.out_dir / "figures" / f"{name}-{preset}.csv")


def test_figures_have_the_expected_series(run) -> None:
    d = _series(run, "diff_avg_distance")
    assert set(d.series) == {f"σ = {s:g} dB" for s in SIGMAS} | {MEAN_OVER_SIGMA}
    assert sorted(d.x.unique()) == list(SWS_ALL)
    per_sigma = d[d.series != MEAN_OVER_SIGMA]
    assert (per_sigma.y >= 0).all() and (per_sigma.groupby("series").y.min() == 0).all()
    for name in ("avg_distance_vs_sigma", "cycles_in_range_vs_sigma", "cycles_in_halt_vs_sigma"):
        d = _series(run, name)
        expected = {f"Hot-Cold SWS {w}" for w in SWS_COMPARE} | {
            "trilateration",
            "trilateration, eq. 1",
            "control (static)",
        }
        assert set(d.series) == expected
        assert sorted(d.x.unique()) == list(SIGMAS)
    d = _series(run, "avg_distance_vs_speed")
    assert sorted(d.x.unique()) == list(SPEEDS)
    assert {"trilateration", "control (static)"} <= set(d.series)
    assert {f"Hot-Cold SWS {w}" for w in SWS_ALL} <= set(d.series)
    d = _series(run, "ekf_correct_vs_r")
    assert set(d.series) == {f"EKF σ = {s:g} dB" for s in EKF_SIGMAS} | {
        f"window mean σ = {s:g} dB" for s in EKF_SIGMAS
    }
    assert sorted(d.x.unique()) == list(KALMAN_RS)
    assert ((d.y >= 0) & (d.y <= 100)).all()


def test_plotted_values_are_seed_means_at_the_papers_phi(run) -> None:
    """The φ study's runs (SWS 4 at other φ) must not leak into the SWS figures."""
    table = pd.read_parquet(run.out_dir / "sweep.parquet")
    # the figures are the first look's: seeds 1 and 2, whatever the looks added
    ref = table[(table.preset == "reference") & (table.robot_speed_kmh == 7.2) & (table.seed <= 2)]
    assert (ref.phi_deg != 137.0).any()  # the φ study is in the same table
    d = _series(run, "avg_distance_vs_sigma")
    for series, rows in (
        ("control (static)", ref[ref.policy == "static"]),
        ("Hot-Cold SWS 4", ref[(ref.policy == "hotcold") & (ref.sws == 4) & (ref.phi_deg == 137)]),
    ):
        # the static control has no estimator (a Hot-Cold option: empty in its rows)
        rows = rows[(rows.sigma_db == 2.0) & (rows.estimator.isna() | (rows.estimator == "mean"))]
        v = d[(d.series == series) & (d.x == 2.0)].y.item()
        assert v == pytest.approx(rows.avg_distance_m.mean())
        assert len(rows) == 2


def test_spread_is_honest(run) -> None:
    """Diff figures: quartiles over σ, never below zero; KPI figures: a bootstrap interval
    of the mean, inside the range of the seeds' values (so never below zero either)."""
    for kpi in ("avg_distance", "cycles_in_range", "cycles_in_halt"):
        d = _series(run, f"diff_{kpi}")
        m = d[d.series == MEAN_OVER_SIGMA]
        per = d[d.series != MEAN_OVER_SIGMA]
        assert (m.ylo >= 0).all() and (m.ylo <= m.yhi).all()
        for _, r in m.iterrows():
            vals = per[per.x == r.x].y
            assert r.ylo == pytest.approx(vals.quantile(0.25))
            assert r.yhi == pytest.approx(vals.quantile(0.75))
    table = pd.read_parquet(run.out_dir / "sweep.parquet")
    d = _series(run, "cycles_in_halt_vs_sigma")
    tri = table[
        (table.preset == "reference") & (table.policy == "trilateration") & (table.sigma_db == 3.0)
    ]
    r = d[(d.series == "trilateration") & (d.x == 3.0)].iloc[0]
    lo, hi = tri.cycles_in_halt.min(), tri.cycles_in_halt.max()
    assert lo - 1e-9 <= r.ylo <= r.y <= r.yhi <= hi + 1e-9
    assert (d.ylo.dropna() >= 0).all()


def test_baselines_have_their_own_colours_and_markers() -> None:
    series = [f"Hot-Cold SWS {w}" for w in SWS_ALL] + ["trilateration", "control (static)"]
    styles = series_styles(series)
    pairs = [(str(s["color"]), s["marker"]) for s in styles.values()]
    colours = [c for c, _ in pairs]
    markers = [m for _, m in pairs]
    assert len(set(colours)) == len(series) and len(set(markers)) == len(series)
    # the EKF's dashed reference shares its partner's colour
    s = series_styles(["EKF σ = 1 dB", "window mean σ = 1 dB"])
    assert s["EKF σ = 1 dB"]["color"] == s["window mean σ = 1 dB"]["color"]


def test_figures_name_their_radio_model(run) -> None:
    for f in run.figures:
        assert ("reference model" if f.preset == "reference" else "paper's equation") in f.title
        assert "[" in f.ylabel and "[" in f.xlabel  # units on every axis


def test_report_lists_every_figure_and_claim(run) -> None:
    md = run.report_md.read_text()
    page = run.report_html.read_text()
    for name in FIGURES:
        for preset in PRESETS:
            assert f"(figures/{name}-{preset}.png)" in md
            assert f'src="figures/{name}-{preset}.png"' in page
            assert f"figures/{name}-{preset}.csv" in md and f"figures/{name}-{preset}.pdf" in md
    for spec in CLAIMS:
        assert spec.id in md and spec.paper in md
        assert f'id="claim-{spec.id}"' in page
    assert {c.id for c in run.claims if c.preset == "reference"} == {s.id for s in CLAIMS}
    # a claim about trilateration is judged against both designs, in both models
    for spec in CLAIMS:
        got = {(c.preset, c.baseline) for c in run.claims if c.id == spec.id}
        bases = set(BASELINES) if spec.comparative else {""}
        assert got == {(p, b) for p in PRESETS for b in bases}
    assert all(c.verdict is not None for c in run.claims)
    # few seeds cannot resolve much; every verdict is one of the four, spelled out
    assert all(VERDICT_WORDS.fullmatch(c.verdict_text) for c in run.claims)
    assert (
        "| claim | the paper says | figure | criterion | reference model | paper's equation "
        "| estimate, reference model |" in md
    )
    assert md.index("## In short") < md.index("## Claims")
    assert "## The analyses of φ (section 4): the paper's numbers beside ours" in md
    assert "numbers of the paper's analyses of φ" in md.split("## Claims")[0]
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>")


def test_report_reads_cleanly(run) -> None:
    md = run.report_md.read_text()
    page = run.report_html.read_text()
    assert "**reference model**: reference model" not in md
    assert "— reference model (" not in md
    assert "σ = none" not in md
    # every verdict in the claims' sentences is a verb: "... below trilateration is not resolved"
    assert not re.search(r"(trilateration|control|SWS 3–7) not resolved", md)
    # the HTML is the Markdown rendered: no literal markup left, tables and emphasis rendered
    assert "**" not in page and "*reference model*" not in page and "](" not in page
    assert "<table>" in page and "<strong>" in page and "<em>not resolved" in page
    # the claims table has short verdict cells; the measurements are in the prose below it
    table = md.split("## Claims", 1)[1].split("\n\n", 3)[2]
    for row in table.splitlines()[2:]:
        cells = [c.strip() for c in row.strip("|").split("|")]
        for cell in cells[4:6]:  # the two models' verdicts, one per baseline where compared
            for part in cell.split("<br>"):
                word = part.split(": ", 1)[-1].split(" (N = ")[0].strip("*_")
                assert VERDICT_WORDS.fullmatch(word), cell
    comparisons = pd.read_csv(run.out_dir / "claims.csv")
    assert set(comparisons.claim) == {s.id for s in CLAIMS} | {c.id for c in run.testbed_claims}
    assert (comparisons.lo <= comparisons["mean"]).all()
    assert (comparisons["mean"] <= comparisons.hi).all()


def test_report_records_provenance(run) -> None:
    md = run.report_md.read_text()
    assert "## Provenance" in md and f"| hotcold | {__version__} |" in md
    for key in ("git commit", "Python, numpy, numba", "command", "compute time"):
        assert f"| {key} |" in md
    assert "`hotcold reproduce --seeds 2`" in md
    assert f"{run.rows_computed} runs simulated in the sweep" in md
    more = sum(r["runs_computed"] for r in run.looks)
    assert run.rows_computed == run.rows + more and run.rows_reused == 0
    assert set(run.timings) == {
        "sweep", "figures and claims", "more seeds", "φ study", "trilateration study",
        "testbed", "analyses",
    }  # fmt: skip
    log = [json.loads(x) for x in (run.out_dir / "provenance.jsonl").read_text().splitlines()]
    assert log[0]["rows_computed"] == run.rows_computed and log[0]["hotcold"] == __version__
    assert log[0]["compute_seconds"] == pytest.approx(run.seconds, abs=0.01)


def test_rerun_with_figure_reuses_and_says_so(run, rerun) -> None:
    again, before = rerun
    assert again.rows_computed == 0 and again.rows_reused >= run.rows
    assert again.report_md.name == "report-figures.md"
    assert run.report_md.read_text() == before  # the whole report is left alone
    assert {f.name for f in again.figures} == {"avg_distance_vs_sigma"}
    assert {c.figure for c in again.claims} == {"avg_distance_vs_sigma"}
    assert set(again.timings) <= {"sweep", "figures and claims", "more seeds"}
    md = again.report_md.read_text()
    assert "Partial report" in md and "`avg_distance_vs_sigma`" in md
    assert "0 runs simulated in the sweep" in md and f"{again.rows_reused} runs were reused" in md
    # which earlier invocation computed the reused runs
    assert f"{run.rows_computed} runs by hotcold {__version__}" in md
    assert "diff_avg_distance" not in md.split("## Figures", 1)[1].split("## Provenance")[0]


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
            "--max-seeds",
            "1",
            "--figure",
            "ekf_correct_vs_r",
        ],
    )
    assert r.exit_code == 0, r.output
    assert (tmp_path / "report-figures.html").exists()
    # one line per radio model, the counts per trilateration baseline over every claim
    for model in ("reference model", "paper's equation"):
        m = re.search(rf"^(\d+) claims, {model}: against (.*)$", r.output, re.M)
        assert m, r.output
        columns = m.group(2).split("; against ")
        assert len(columns) == 2 and columns[0].startswith("the paper's eq.-1 trilateration ")
        assert columns[1].startswith("the strongest ")
        for column in columns:
            counts = column.removeprefix("the paper's eq.-1 trilateration ")
            parts = [p.split(" ", 1) for p in counts.removeprefix("the strongest ").split(", ")]
            assert sum(int(n) for n, _ in parts) == int(m.group(1)), column
            for n, verdict in parts:  # "1 holds", "2 hold", "1 does not hold", "3 do not hold"
                singular = {"holds", "does not hold", "equivalent", "not resolved", "not evaluated"}
                plural = {"hold", "do not hold", "equivalent", "not resolved", "not evaluated"}
                assert verdict in (singular if n == "1" else plural), m.group(0)
    assert "testbed readings" not in r.output  # --figure: no testbed
    assert not (tmp_path / "report.md").exists()
    assert (tmp_path / "figures" / "ekf_correct_vs_r-paper.pdf").exists()
    assert not (tmp_path / "figures" / "diff_avg_distance-paper.png").exists()
    assert np.isfinite(pd.read_parquet(tmp_path / "sweep.parquet").avg_distance_m).all()
    md = (tmp_path / "report-figures.md").read_text()
    # one seed gives no interval: the EKF claim cannot be resolved, in either model
    assert md.count("not resolved at 1 seed (budget spent)*") >= 2


def test_cli_rejects_an_unknown_figure(tmp_path: Path) -> None:
    r = CliRunner().invoke(app, ["reproduce", "--out", str(tmp_path), "--figure", "no_such_figure"])
    assert r.exit_code == 2
    assert "--figure" in r.output and "no_such_figure" in r.output
    assert not (tmp_path / "sweep.parquet").exists()


def test_verdict_counts_agree_in_number_and_keep_their_order() -> None:
    from hotcold.experiments.claims import verdict_counts

    H, F, U = Verdict.HOLDS, Verdict.FAILS, Verdict.UNRESOLVED
    assert verdict_counts([U, H, F, H, None]) == (
        "2 hold, 1 does not hold, 1 not resolved, 1 not evaluated"
    )
    assert verdict_counts([F, H, F, F]) == "1 holds, 3 do not hold"
    assert verdict_counts([U, U]) == "2 not resolved"
    assert verdict_counts([]) == ""


def test_verdict_enum_is_the_report_vocabulary() -> None:
    assert [v.value for v in Verdict] == ["holds", "does not hold", "equivalent", "not resolved"]


def test_cli_rejects_a_budget_below_the_first_look(tmp_path: Path) -> None:
    r = CliRunner().invoke(app, ["reproduce", "--out", str(tmp_path), "--seeds", "10",
                                 "--max-seeds", "4"])  # fmt: skip
    assert r.exit_code == 2
    assert "--max-seeds" in r.output and "below the first look's 10 seeds" in r.output
    assert not (tmp_path / "sweep.parquet").exists()


def test_looks_add_seeds_only_in_deciding_cells(run) -> None:
    """The looks at 2 and 4 seeds: the cells given more seeds are those of open claims,
    the figures keep the first look's seeds, the claims say how many they used."""
    # every run computed so far (a later --figure run rewrites sweep.parquet with its own)
    table = read_parts(parts_dir(run.out_dir / "sweep.parquet"))
    per_cell = table.groupby("point_key").seed.nunique()
    assert set(per_cell) <= {2, 4}
    assert len(run.looks) == 1 and (per_cell == 4).sum() == run.looks[0]["cells"]
    assert (per_cell == 2).any()  # not every cell: only the deciding ones
    assert all(c.seeds in (2, 4) for c in run.claims)
    assert any(c.seeds == 4 for c in run.claims)
    log = [json.loads(x) for x in (run.out_dir / "provenance.jsonl").read_text().splitlines()]
    assert log[0]["looks"] == [2, 4]


def test_resume_reuses_the_studies(run, rerun) -> None:
    """A second run of the same code and options recomputes neither study."""
    again = reproduce(
        run.out_dir,
        seeds=2,
        max_seeds=4,
        cycles=300,
        workers=0,
        progress=False,
        phi_whole_range=False,
        figures=["kpi_vs_phi", "trilateration-scan"],
        command="hotcold reproduce --seeds 2 --figure kpi_vs_phi --figure trilateration-scan",
    )
    assert again.phi_study is not None and again.phi_study.static_reused
    md = again.report_md.read_text()
    assert "reused from an earlier run of the same code" in md
    assert "(The study was reused from an earlier run of the same code" in md


def test_report_has_the_testbed(run) -> None:
    """The testbed's claims: both programs, both readings of "reached", in the report's own
    section and its opening, with scenario 1's ideal time computed from the configuration."""
    from hotcold.experiments.testbed_claims import TESTBED_CLAIMS, scenario1_bound

    md = run.report_md.read_text()
    section = md.split("## The testbed (section 5.2)", 1)[1]
    ids = {c.id for c in run.testbed_claims}
    assert len(ids) == sum(2 if s.per_reach else 1 for s in TESTBED_CLAIMS)
    assert {c.preset for c in run.testbed_claims} == {"testbed-paper", "testbed-prototype"}
    assert all(c.seeds == 20 and c.verdict is not None for c in run.testbed_claims)
    for cid in ids:
        assert f"| {cid} |" in section
    b = scenario1_bound()
    assert f"≈ **{b['ideal_s']:.1f} s**" in section
    assert f"≈ {b['ideal_s']:.1f} s" in md.split("## Claims")[0]
    assert "starting facing the target" in section
