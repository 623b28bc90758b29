"""`hotcold compare`: every follower side by side, with confidence intervals and costs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hotcold.cli.lists import plural
from hotcold.cli.options import (
    CyclesOption,
    SchedulerOption,
    WorkersOption,
    announce_compile,
    nonempty_path,
)
from hotcold.cli.reproduce import check_scheduler

__all__ = ["compare"]


def compare(
    ctx: typer.Context,
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            parser=nonempty_path,
            metavar="<path>",
            help="Output directory (created if needed).",
        ),
    ] = Path("out/compare"),
    seeds: Annotated[
        int,
        typer.Option(
            "--seeds",
            min=2,
            max=100_000,
            help="Runs per setting: seeds 1001..1000+N (apart from the tuning seeds).",
        ),
    ] = 30,
    quick: Annotated[
        bool, typer.Option("--quick", help="Small run: 5 seeds (not with --seeds).")
    ] = False,
    particles: Annotated[
        int | None,
        typer.Option(
            "--particles",
            min=10,
            max=100_000,
            help="Particles of the particle filter (default: its configuration's, 1000).",
        ),
    ] = None,
    scheduler: SchedulerOption = None,
    workers: WorkersOption = 2,
    cycles: CyclesOption = None,
    costs: Annotated[
        bool,
        typer.Option(help="Measure each follower's compute time through the engine."),
    ] = True,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
) -> None:
    """Every follower (Hot-Cold at its best fixed SWS, tuned and adaptive, trilateration,
    particle filter, RSS gradient, optimised, static) over σ 0-6 dB and robot speeds 3.6-18
    km/h in both radio models, under non-stationary fading and in the testbed's hall, paired
    on common random numbers, with what each decision costs; report, figures and CSVs.
    Resumable: running it again with the same --out computes only missing runs."""
    from hotcold.cli.options import output_dir
    from hotcold.experiments.compare import compare as run

    if quick and ctx.get_parameter_source("seeds").name != "DEFAULT":
        raise typer.BadParameter(
            "--quick runs 5 seeds; give either --quick or --seeds", param_hint="--seeds"
        )
    out = output_dir(out, "--out")
    scheduler = check_scheduler(scheduler)
    cmd = "hotcold compare" + (" --quick" if quick else f" --seeds {seeds}")
    announce_compile()
    result = run(
        out,
        seeds=seeds,
        quick=quick,
        cycles=cycles,
        particles=particles,
        scheduler=scheduler,
        workers=workers,
        progress=progress,
        measure_costs=costs,
        command=cmd,
    )
    best = ", ".join(f"{k} SWS {v}" for k, v in result.best_sws.items())
    typer.echo(
        f"{plural(result.rows, 'run')}; Hot-Cold's best fixed SWS: {best}; "
        f"report: {result.report_html} (and .md), {plural(len(result.pngs), 'figure')} in "
        f"{out / 'figures'} ({result.seconds:.1f} s)"
    )
