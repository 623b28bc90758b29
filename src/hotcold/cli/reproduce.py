"""`hotcold reproduce`: regenerate every simulation figure of the paper's section 5.1."""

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

__all__ = ["check_scheduler", "reproduce"]


def check_scheduler(address: str | None) -> str | None:
    """``address`` if it is a Dask scheduler address, else a usage error on --scheduler."""
    if address is None:
        return None
    from hotcold.experiments.sweep import check_scheduler_address

    try:
        return check_scheduler_address(address)
    except ValueError as exc:
        raise typer.BadParameter(
            str(exc).removeprefix("scheduler: "), param_hint="--scheduler"
        ) from exc


def _check_figure(names: list[str] | None) -> list[str] | None:
    """``--figure`` values if each names a figure, else a usage error on --figure."""
    from hotcold.experiments.reproduce import check_figures

    try:
        return list(check_figures(names) or []) or None
    except ValueError as exc:
        raise typer.BadParameter(str(exc).removeprefix("figure: "), param_hint="--figure") from exc


def reproduce(
    ctx: typer.Context,
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            parser=nonempty_path,
            metavar="<path>",
            help="Output directory (created if needed).",
        ),
    ] = Path("out/reproduce"),
    seeds: Annotated[
        int, typer.Option("--seeds", min=1, max=100_000, help="Runs per setting: seeds 1..N.")
    ] = 50,
    quick: Annotated[
        bool,
        typer.Option("--quick", help="Small run: the paper's own 5 seeds (not with --seeds)."),
    ] = False,
    max_seeds: Annotated[
        int | None,
        typer.Option(
            "--max-seeds",
            min=1,
            max=100_000,
            metavar="N",
            help="Budget for deciding the claims: a claim not resolved at the first look gets "
            "more seeds (doubling, at most N) in the cells that decide it (default: 8 times "
            "--seeds; with --quick: 5, no further look). At least the first look's seeds.",
        ),
    ] = None,
    scheduler: SchedulerOption = None,
    workers: WorkersOption = 2,
    cycles: CyclesOption = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
    phi_whole_range: Annotated[
        bool | None,
        typer.Option(
            "--phi-whole-range/--phi-grid-only",
            help="Static phi analyses of the phi study at every whole degree 1-359 (about a "
            "minute) or at the simulated phi only (default: whole range unless --quick).",
        ),
    ] = None,
    figure: Annotated[
        list[str] | None,
        typer.Option(
            "--figure",
            callback=_check_figure,
            help="Redraw only this figure (repeatable; e.g. avg_distance_vs_sigma, "
            "kpi_vs_phi, trilateration-scan) and test only its claims; the report goes to "
            "report-figures.md/.html.",
        ),
    ] = None,
) -> None:
    """Run the section 5.1 sweep (both radio models), the analyses of section 4 and the
    testbed of section 5.2 in simulation, and write figures, CSVs and a report.

    Resumable: running it again with the same --out computes only missing runs.
    """
    from hotcold.cli.options import output_dir
    from hotcold.experiments.reproduce import reproduce as run

    if quick and ctx.get_parameter_source("seeds").name != "DEFAULT":
        raise typer.BadParameter(
            "--quick runs the paper's own 5 seeds; give either --quick or --seeds",
            param_hint="--seeds",
        )
    first = 5 if quick else seeds
    if max_seeds is not None and max_seeds < first:
        raise typer.BadParameter(
            f"{max_seeds} is below the first look's {first} seeds"
            + (" (--quick)" if quick else " (--seeds)")
            + f"; give at least {first}",
            param_hint="--max-seeds",
        )
    out = output_dir(out, "--out")
    scheduler = check_scheduler(scheduler)
    cmd = "hotcold reproduce" + (" --quick" if quick else f" --seeds {seeds}")
    if max_seeds is not None:
        cmd += f" --max-seeds {max_seeds}"
    from hotcold.experiments.lock import output_lock

    with output_lock(out, "reproduce folder"):  # a second run on --out stops in one line
        announce_compile()
        result = run(
            out,
            seeds=seeds,
            quick=quick,
            max_seeds=max_seeds,
            scheduler=scheduler,
            workers=workers,
            progress=progress,
            cycles=cycles,
            command=cmd,
            phi_whole_range=phi_whole_range,
            figures=figure,
        )
    from hotcold.experiments.claims import verdict_columns
    from hotcold.experiments.testbed_claims import testbed_columns

    typer.echo(
        f"{plural(result.rows, 'run')}, {plural(len(result.pngs), 'figure')} in "
        f"{out / 'figures'}; report: {result.report_html} (and .md) ({result.seconds:.1f} s)"
    )
    for line in verdict_columns(result.claims):
        typer.echo(line)
    if result.testbed_claims:
        typer.echo(
            f"{len(result.testbed_claims)} testbed readings: "
            + testbed_columns(result.testbed_claims)
        )
