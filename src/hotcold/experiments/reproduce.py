"""Regenerate the simulation evaluation of the paper's section 5.1: sweep, figures, report.

:func:`reproduce_grids` lists every setting the figures need, for both presets (the
reference-compatible mode and the paper's equation); :func:`reproduce` runs them as one
resumable Dask sweep into ``DIR/sweep.parquet``, draws every figure for both presets
(PNG + CSV), checks the paper's claims and writes ``DIR/report.md`` and ``DIR/report.html``.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from hotcold.experiments.claims import Claim, evaluate_claims
from hotcold.experiments.figures import (
    EKF_SIGMAS,
    EKF_SWS,
    KALMAN_RS,
    SIGMAS,
    SPEED_SIGMA,
    SPEEDS,
    SWS_ALL,
    FigureData,
    build_figures,
    render,
)
from hotcold.experiments.grid import PRESETS, Grid
from hotcold.experiments.phi_study import PhiStudy, run_phi_study, study_grids
from hotcold.experiments.report import markdown_html, write_report
from hotcold.experiments.sweep import run_sweep
from hotcold.experiments.trilateration_study import run_study as run_trilateration_study

__all__ = ["QUICK_SEEDS", "ReproduceResult", "reproduce", "reproduce_grids"]

#: seeds of ``--quick``: the paper's own five runs per setting
QUICK_SEEDS = 5
#: seeds of the trilateration design-space study in a full run (it scans ~60 settings)
TRILATERATION_SEEDS = 20


@dataclass
class ReproduceResult:
    """What :func:`reproduce` produced."""

    out_dir: Path
    figures: list[FigureData]
    pngs: list[Path]
    claims: list[Claim]
    report_md: Path
    report_html: Path
    rows: int
    seconds: float
    phi_study: PhiStudy | None = None


def reproduce_grids(
    seeds: Sequence[int], presets: Sequence[str] = PRESETS, cycles: int | None = None
) -> list[Grid]:
    """Every setting the section 5.1 figures need."""
    common = {"preset": list(presets), "seeds": list(seeds), "cycles": cycles}
    sig = list(SIGMAS)
    return [
        # SWS study and the σ figures (Hot-Cold part)
        Grid(policy=["hotcold"], sws=list(SWS_ALL), sigma_db=sig, **common),
        # trilateration and the static control vs σ
        Grid(policy=["trilateration", "static"], sigma_db=sig, **common),
        # robot speed at σ = 2
        Grid(
            policy=["hotcold", "trilateration", "static"],
            sws=list(SWS_ALL),
            sigma_db=[SPEED_SIGMA],
            robot_speed_kmh=list(SPEEDS),
            **common,
        ),
        # EKF versus the window mean
        Grid(
            policy=["hotcold"],
            sws=[EKF_SWS],
            sigma_db=list(EKF_SIGMAS),
            estimator=["kalman"],
            kalman_r=list(KALMAN_RS),
            **common,
        ),
    ]


def reproduce(
    out_dir: str | Path,
    *,
    seeds: int = 50,
    quick: bool = False,
    scheduler: str | None = None,
    workers: int = 2,
    progress: bool = True,
    cycles: int | None = None,
    command: str = "hotcold reproduce",
    phi_whole_range: bool | None = None,
) -> ReproduceResult:
    """Run the sweep (resumable) and write every figure, its CSV and the report.

    ``phi_whole_range``: run the static φ analyses of the φ study at every whole degree
    (default: unless ``quick``), see :mod:`hotcold.experiments.phi_study`.
    """
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    n = QUICK_SEEDS if quick else seeds
    seed_list = list(range(1, n + 1))
    grids = reproduce_grids(seed_list, cycles=cycles) + study_grids(seed_list, quick, cycles)
    table = run_sweep(
        grids,
        out_dir / "sweep.parquet",
        scheduler=scheduler,
        workers=workers,
        seed_block=max(1, -(-n // 4)),
        progress=progress,
        description="reproduce",
    )
    figs: list[FigureData] = []
    pngs: list[Path] = []
    claims: list[Claim] = []
    fig_dir = out_dir / "figures"
    for preset in PRESETS:
        these = build_figures(table, preset)
        for f in these:
            pngs.append(render(f, fig_dir)[0])
        figs.extend(these)
        claims.extend(evaluate_claims(these, preset))
    phi, phi_files, phi_md, phi_html = run_phi_study(table, fig_dir, quick, phi_whole_range)
    pngs += [p for p in phi_files if p.suffix == ".png"]
    tri_seeds = seed_list[: QUICK_SEEDS if quick else TRILATERATION_SEEDS]
    tri_md = run_trilateration_study(
        fig_dir, tri_seeds, cycles or 2000, figure_href="figures/trilateration-scan.png"
    )
    pngs.append(fig_dir / "trilateration-scan.png")
    seconds = time.perf_counter() - t0
    md, html = write_report(
        out_dir,
        figs,
        claims,
        table,
        seeds=seed_list,
        command=command,
        seconds=seconds,
        appendix=[(phi_md, phi_html), (tri_md, markdown_html(tri_md))],
    )
    return ReproduceResult(out_dir, figs, pngs, claims, md, html, len(table), seconds, phi)
