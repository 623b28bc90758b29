"""Regenerate the simulation evaluation of the paper's section 5.1: sweep, figures, report.

:func:`reproduce_grids` lists every setting the figures need, for both presets (the
reference-compatible mode and the paper's equation); :func:`reproduce` runs them as one
resumable Dask sweep into ``DIR/sweep.parquet``, draws every figure for both presets
(PNG + PDF + CSV), tests the paper's claims and writes ``DIR/report.md`` and
``DIR/report.html``. With ``figures`` it redraws only those figures and tests only their
claims, into ``DIR/report-figures.md``/``.html`` (the sweep is still completed, so
``sweep.parquet`` always holds every setting).

Every invocation appends its provenance (version, commit, command, compute time, runs
computed and reused) to ``DIR/provenance.jsonl``; the report says how many runs it computed
and how many it reused from earlier invocations, and which earlier invocations computed them.
"""

from __future__ import annotations

import json
import shlex
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path

import pandas as pd

from hotcold.errors import ConfigError
from hotcold.experiments.cache import cached
from hotcold.experiments.claims import Claim, Verdict, comparisons_table, evaluate_claims
from hotcold.experiments.figures import (
    EKF_SIGMAS,
    EKF_SWS,
    FIGURES,
    KALMAN_RS,
    SIGMAS,
    SPEED_SIGMA,
    SPEEDS,
    SWS_ALL,
    FigureData,
    build_figures,
    render,
)
from hotcold.experiments.grid import PRESETS, Grid, Point, expand
from hotcold.experiments.phi_study import PhiStudy, run_phi_study, study_grids
from hotcold.experiments.report import write_report
from hotcold.experiments.sequential import check_budget, looks
from hotcold.experiments.sweep import run_sweep
from hotcold.experiments.trilateration_study import run_study as run_trilateration_study
from hotcold.provenance import provenance

__all__ = [
    "ALL_FIGURES",
    "QUICK_SEEDS",
    "ReproduceResult",
    "check_figures",
    "default_budget",
    "reproduce",
    "reproduce_grids",
]

#: seeds of ``--quick``: the paper's own five runs per setting
QUICK_SEEDS = 5
#: seeds of the trilateration design-space study in a full run (it scans ~60 settings)
TRILATERATION_SEEDS = 20
#: the radio models of the trilateration study: a full run, ``--quick``
TRILATERATION_MODELS = ("reference", "paper")
QUICK_TRILATERATION_MODELS = ("reference",)
#: the default budget of seeds per deciding cell, as a multiple of the first look's seeds
#: (``--quick``: no further look)
BUDGET_FACTOR = 8
#: every figure ``--figure`` can name: the section 5.1 figures and the two studies
ALL_FIGURES = (*FIGURES, "kpi_vs_phi", "trilateration-scan")
LOG = "provenance.jsonl"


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
    rows_computed: int = 0
    rows_reused: int = 0
    timings: dict[str, float] = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)
    #: the looks at the claims: seeds, claims still open before it, cells given more seeds
    looks: list[dict] = field(default_factory=list)
    #: the testbed's claims (section 5.2; the whole report only)
    testbed_claims: list[Claim] = field(default_factory=list)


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
        # the paper's own baseline: eq. 1 trilateration (the zig-zag design) vs σ
        Grid(
            policy=["trilateration"],
            sigma_db=sig,
            overrides={"policy": {"name": "trilateration", "design": "static_lls"}},
            **common,
        ),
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


def check_figures(names: Sequence[str] | None) -> tuple[str, ...] | None:
    """``names`` (duplicates dropped) if every one is a figure of :data:`ALL_FIGURES`."""
    if not names:
        return None
    bad = [n for n in names if n not in ALL_FIGURES]
    if bad:
        raise ConfigError(
            f"figure: {', '.join(map(repr, bad))} is not a figure; choose from "
            + ", ".join(ALL_FIGURES)
        )
    return tuple(dict.fromkeys(names))


def _command(command: str | Sequence[str] | None) -> list[str] | None:
    """The command line to record: this process's when it runs ``hotcold reproduce``."""
    if command is None or sys.argv[1:2] == ["reproduce"]:
        return None  # provenance() records sys.argv
    return shlex.split(command) if isinstance(command, str) else list(command)


def _earlier(out_dir: Path) -> list[dict]:
    """Earlier invocations (from the log) that computed runs."""
    path = out_dir / LOG
    if not path.exists():
        return []
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            e = json.loads(line)
        except json.JSONDecodeError:
            continue
        if e.get("rows_computed"):
            out.append(e)
    return out


def default_budget(seeds: int, quick: bool) -> int:
    """The seeds a deciding cell may get at most: ``BUDGET_FACTOR`` × the first look's
    (``--quick``: the first look's own, so no further look)."""
    return seeds if quick else BUDGET_FACTOR * seeds


def _decide(
    claims: list[Claim],
    points: list[Point],
    seed_looks: Sequence[int],
    run_more: Callable[[list[Point]], pd.DataFrame],
    names: Sequence[str] | None,
) -> tuple[list[Claim], pd.DataFrame | None, list[dict]]:
    """Look again at the claims not resolved, each time with more seeds in the cells that
    decide them (the settings of their comparisons not resolved), until every claim is
    decided or the looks are spent. Returns the claims, the last table (None if no look was
    needed) and one record per look."""
    by_key = {p.key: p for p in points}
    extended: dict[str, int] = {}
    table = None
    rows_before = sum(len(p.seeds) for p in points)
    record = []
    n_looks = len(seed_looks)
    for j, n in enumerate(seed_looks[1:], start=2):
        open_ = [c for c in claims if c.verdict is Verdict.UNRESOLVED]
        keys = set().union(*(c.deciding_keys for c in open_)) & by_key.keys() if open_ else set()
        if not keys:
            break
        for k in keys:
            extended[k] = n
        more = [
            replace(p, seeds=tuple(range(1, extended[p.key] + 1))) if p.key in extended else p
            for p in points
        ]
        t0 = time.perf_counter()
        table = run_more(more)
        rows_before_look, rows_before = rows_before, len(table)
        redo = {(c.preset, c.id, c.baseline) for c in open_}
        new: dict[tuple[str, str, str], Claim] = {}
        for preset in PRESETS:
            only = {(i, b) for pr, i, b in redo if pr == preset}
            for c in evaluate_claims(
                table, preset, names, n_looks=n_looks, budget_spent=j == n_looks, only=only
            ):
                new[(c.preset, c.id, c.baseline)] = c
        claims = [new.get((c.preset, c.id, c.baseline), c) for c in claims]
        record.append(
            {
                "look": j,
                "seeds": n,
                "claims_open": len(open_),
                "cells": len(keys),
                "runs_computed": int(table.attrs.get("runs_computed", 0)),
                # found in the parts of an earlier invocation (not those of the look before)
                "runs_reused": int(table.attrs.get("runs_reused", 0)) - rows_before_look,
                "seconds": time.perf_counter() - t0,
            }
        )
    # a claim left open because no cell of it can take more seeds has spent its budget too
    claims = [
        replace(c, budget_spent=True) if c.verdict is Verdict.UNRESOLVED else c for c in claims
    ]
    return claims, table, record


def reproduce(
    out_dir: str | Path,
    *,
    seeds: int = 50,
    quick: bool = False,
    max_seeds: int | None = None,
    scheduler: str | None = None,
    workers: int = 2,
    progress: bool = True,
    cycles: int | None = None,
    command: str | Sequence[str] | None = "hotcold reproduce",
    phi_whole_range: bool | None = None,
    figures: Sequence[str] | None = None,
    testbed_iterations: int | None = None,
) -> ReproduceResult:
    """Run the sweep (resumable) and write the figures, their CSVs and the report.

    ``max_seeds``: the budget of seeds per cell for deciding the claims not resolved at the
    first look (default :func:`default_budget`); see :mod:`hotcold.experiments.sequential`.
    ``phi_whole_range``: run the static φ analyses of the φ study at every whole degree
    (default: unless ``quick``), see :mod:`hotcold.experiments.phi_study`. ``figures``:
    redraw only these (names of :data:`ALL_FIGURES`) and test only their claims; the report
    is then ``report-figures.md``. ``testbed_iterations``: seeded iterations per testbed
    scenario, noise level and program (default 1,000, ``--quick`` 100; the whole report
    only, see :mod:`hotcold.experiments.testbed_claims`). ``command``: the command line to
    record when the process is not ``hotcold reproduce`` itself (whose own command line is
    recorded).
    """
    names = check_figures(figures)
    if testbed_iterations is not None and (
        isinstance(testbed_iterations, bool)
        or not isinstance(testbed_iterations, int)
        or not 1 <= testbed_iterations <= 1_000_000
    ):
        raise ConfigError(
            f"testbed iterations: must be a whole number in 1..1000000, got {testbed_iterations!r}"
        )
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    out_dir = Path(out_dir)
    n = QUICK_SEEDS if quick else seeds
    try:
        budget = check_budget(n, default_budget(n, quick) if max_seeds is None else max_seeds)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    seed_looks = looks(n, budget)
    seed_list = list(range(1, n + 1))
    grids = reproduce_grids(seed_list, cycles=cycles) + study_grids(seed_list, quick, cycles)
    points = expand(grids)
    sweep_out = out_dir / "sweep.parquet"

    def sweep(pts: Sequence[Point], description: str = "reproduce") -> pd.DataFrame:
        return run_sweep(
            pts,
            sweep_out,
            scheduler=scheduler,
            workers=workers,
            seed_block=max(1, -(-n // 4)),
            progress=progress,
            description=description,
        )

    full = sweep(points)
    timings["sweep"] = time.perf_counter() - t0
    reused = full.attrs["runs_reused"]
    computed = full.attrs["runs_computed"]

    t1 = time.perf_counter()
    wanted = [f for f in FIGURES if names is None or f in names]
    figs: list[FigureData] = []
    pngs: list[Path] = []
    claims: list[Claim] = []
    fig_dir = out_dir / "figures"
    for preset in PRESETS:
        these = build_figures(full, preset, wanted)
        for f in these:
            pngs.append(render(f, fig_dir)[0])
        figs.extend(these)
        if wanted:
            claims.extend(
                evaluate_claims(
                    full, preset, wanted, n_looks=len(seed_looks), budget_spent=len(seed_looks) == 1
                )
            )
    timings["figures and claims"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    claims, _, look_record = _decide(
        claims, points, seed_looks, lambda pts: sweep(pts, "more seeds"), wanted
    )
    if look_record:
        timings["more seeds"] = time.perf_counter() - t1
        computed += sum(r["runs_computed"] for r in look_record)
        reused += sum(r["runs_reused"] for r in look_record)
    appendix: list[str] = []
    phi = None
    cache_dir = out_dir / ".cache"
    if names is None or "kpi_vs_phi" in names:
        t1 = time.perf_counter()
        phi, phi_files, phi_md, _ = run_phi_study(
            full, fig_dir, quick, phi_whole_range, cache_dir=cache_dir
        )
        pngs += [p for p in phi_files if p.suffix == ".png"]
        appendix.append(phi_md)
        timings["φ study"] = time.perf_counter() - t1
    if names is None or "trilateration-scan" in names:
        t1 = time.perf_counter()
        tri_seeds = seed_list[: QUICK_SEEDS if quick else TRILATERATION_SEEDS]
        scan_files = [fig_dir / f"trilateration-{x}" for x in ("scan.png", "scan.csv", "sigma.csv")]
        if not all(f.exists() for f in scan_files):
            (cache_dir / "trilateration-study.pkl").unlink(missing_ok=True)
        # --quick: the reference model only (the design space's shape is the same in both)
        tri_models = QUICK_TRILATERATION_MODELS if quick else TRILATERATION_MODELS
        tri_md, tri_reused = cached(
            cache_dir,
            "trilateration-study",
            {"seeds": tri_seeds, "cycles": cycles or 2000, "models": list(tri_models)},
            lambda: run_trilateration_study(
                fig_dir,
                tri_seeds,
                cycles or 2000,
                models=tri_models,
                figure_href="figures/trilateration-scan.png",
            ),
        )
        if tri_reused:
            tri_md += (
                "\n\n(The study was reused from an earlier run of the same code with the "
                "same seeds and cycles.)\n"
            )
        appendix.append(tri_md)
        pngs.append(fig_dir / "trilateration-scan.png")
        timings["trilateration study"] = time.perf_counter() - t1
    summary_extra: list[str] = []
    tb_claims: list[Claim] = []
    if names is None:
        from hotcold.experiments.analyses_table import (
            analyses_md,
            analyses_rows,
            analyses_summary,
        )
        from hotcold.experiments.testbed_claims import (
            FULL_ITERATIONS,
            QUICK_ITERATIONS,
            testbed_claims,
            testbed_md,
            testbed_results,
            testbed_summary,
        )

        t1 = time.perf_counter()
        iterations = testbed_iterations or (QUICK_ITERATIONS if quick else FULL_ITERATIONS)
        tb, tb_reused = cached(
            cache_dir, "testbed", {"iterations": iterations}, lambda: testbed_results(iterations)
        )
        tb_claims = testbed_claims(tb)
        appendix.append(
            testbed_md(tb_claims, tb)
            + (
                "\n(The testbed's iterations were reused from an earlier run of the same code "
                "with the same iterations.)\n"
                if tb_reused
                else ""
            )
        )
        summary_extra.append(testbed_summary(tb_claims, tb))
        timings["testbed"] = time.perf_counter() - t1

        t1 = time.perf_counter()
        rows, _ = cached(cache_dir, "analyses", {}, analyses_rows)
        appendix.append(analyses_md(rows))
        summary_extra.append(analyses_summary(rows))
        timings["analyses"] = time.perf_counter() - t1
    stem = "report" if names is None else "report-figures"
    claims_csv = f"{stem}-claims.csv" if names else "claims.csv"
    comparisons_table(claims + tb_claims).to_csv(out_dir / claims_csv, index=False)
    earlier = _earlier(out_dir)
    seconds = time.perf_counter() - t0
    prov = provenance(seconds=seconds, command=_command(command))
    md, html = write_report(
        out_dir,
        figs,
        claims,
        full,
        stem=stem,
        claims_csv=claims_csv,
        seeds=seed_list,
        provenance=prov,
        rows_computed=computed,
        rows_reused=reused,
        timings=timings,
        earlier=earlier,
        appendix=appendix,
        partial=names,
        seed_looks=seed_looks,
        look_record=look_record,
        summary_extra=summary_extra,
    )
    entry = {
        "time": datetime.now(UTC).isoformat(timespec="seconds"),
        **prov,
        "rows_computed": computed,
        "rows_reused": reused,
        "figures": list(names) if names else "all",
        "looks": list(seed_looks),
    }
    with open(out_dir / LOG, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(entry, ensure_ascii=False) + "\n")
    return ReproduceResult(
        out_dir,
        figs,
        pngs,
        claims,
        md,
        html,
        len(full),
        seconds,
        phi,
        computed,
        reused,
        timings,
        prov,
        look_record,
        tb_claims,
    )
