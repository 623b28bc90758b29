"""`hotcold testbed`: the paper's testbed (section 5.2.2) in the simulator."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from hotcold.cli.lists import plural
from hotcold.cli.options import announce_compile, nonempty_path, output_dir
from hotcold.testbed.scenarios import TESTBED_PRESETS

__all__ = ["testbed"]

ScenarioChoice = StrEnum("ScenarioChoice", {"1": "1", "2": "2", "3": "3", "all": "all"})
NoiseChoice = StrEnum("NoiseChoice", {"normal": "normal", "elevated": "elevated", "all": "all"})
Preset = StrEnum("Preset", {n: n for n in TESTBED_PRESETS})


def testbed(
    scenario: Annotated[
        ScenarioChoice,
        typer.Option(help="The paper's scenario: 1 static target, 2 straight line, 3 zigzag."),
    ] = ScenarioChoice.all,
    noise: Annotated[
        NoiseChoice,
        typer.Option(
            help="normal: shadowing only; elevated: plus the paper's two IEEE 802.11n "
            "interferers at (0, 0) and (35, 40)."
        ),
    ] = NoiseChoice.all,
    iterations: Annotated[
        int,
        typer.Option(min=1, max=100, help="Iterations of 60 s kept and plotted (the paper: 4)."),
    ] = 4,
    statistics: Annotated[
        int,
        typer.Option(
            min=0,
            max=1_000_000,
            help="Seeded iterations for the statistics of the time to reach (0: none).",
        ),
    ] = 1000,
    seed: Annotated[
        int, typer.Option(min=0, help="First seed; iterations use seed, seed+1, ...")
    ] = 1,
    out: Annotated[
        Path,
        typer.Option(
            parser=nonempty_path,
            metavar="<path>",
            help="Folder for the figures, samples.csv, summary.json.",
        ),
    ] = Path("out/testbed"),
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the summary as one JSON object.")
    ] = False,
    preset: Annotated[
        Preset,
        typer.Option(
            help="The robot's program: paper (Algorithm 1, the avoidance of section 5.2.1) or "
            "prototype (the authors' published program, PROTOTYPE.md)."
        ),
    ] = Preset.paper,
) -> None:
    """Run the paper's testbed scenarios in the 35 m x 40 m hall: robot-target distance
    against time per iteration, trajectories, every sample, and time-to-reach statistics."""
    out = output_dir(out, "--out")
    scenarios = [1, 2, 3] if scenario.value == "all" else [int(scenario.value)]
    noises = ["normal", "elevated"] if noise.value == "all" else [noise.value]
    import json
    import time

    from hotcold.errors import Interrupted
    from hotcold.provenance import provenance
    from hotcold.testbed import run_scenario
    from hotcold.testbed.outputs import summary, write_outputs

    announce_compile()
    t0 = time.perf_counter()
    try:
        runs = [
            run_scenario(
                n,
                lvl,
                iterations=iterations,
                seed=seed,
                statistics_iterations=statistics,
                preset=preset.value,
            )
            for n in scenarios
            for lvl in noises
        ]
        summary_obj = summary(runs, provenance(seconds=time.perf_counter() - t0))
        written = write_outputs(runs, out, summary_obj)  # all files or none
    except KeyboardInterrupt:
        raise Interrupted(
            f"no file was written to {out} (the outputs are written together once every "
            "scenario has run); run the same command again"
        ) from None
    if as_json:
        typer.echo(json.dumps(summary_obj, allow_nan=False))
        return
    _print(runs, written)


def _print(runs, written: list[Path]) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    t = Table(title="Testbed: time to reach the halt distance (first time within it)")
    for col in ("scenario", "noise", "iteration", "seed", "reached at", "mean dist", "lost"):
        t.add_column(col, justify="right")
    for r in runs:
        for it in r.iterations:
            reach = it["time_to_reach_s"]
            t.add_row(
                str(r.scenario),
                r.noise,
                str(it["iteration"]),
                str(it["seed"]),
                "-" if reach is None else f"{reach:.1f} s",
                f"{it['mean_distance_m']:.1f} m",
                f"{it['packets_lost']}/{it['packets']}",
            )
        t.add_section()
    console.print(t)
    if any(r.statistics for r in runs):
        s = Table(title="Over many seeded iterations")
        for col in ("scenario", "noise", "iterations", "reach ≤ 60 s", "q25", "median", "q75"):
            s.add_column(col, justify="right")
        for r in runs:
            st = r.statistics
            q = st["time_to_reach_s"]

            def fmt(v):
                return "-" if v is None else f"{v:.1f} s"

            s.add_row(
                str(r.scenario),
                r.noise,
                f"{st['iterations']:,}",
                f"{100 * st['fraction_reached']:.1f} %",
                fmt(q["q25"]),
                fmt(q["median"]),
                fmt(q["q75"]),
            )
        console.print(s)
    for note in sorted({r.note for r in runs if r.note}):
        console.print(f"note: scenario 2: {note}")
    console.print(f"wrote {plural(len(written), 'file')} to {written[0].parent}")
