"""`hotcold tune`: the best (SWS, φ) per condition, as a table adaptive Hot-Cold loads."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from hotcold.cli.lists import parse_numbers, plural
from hotcold.cli.options import announce_compile, nonempty_path, output_file

__all__ = ["parse_values", "tune"]


#: the option that sets each configuration field the grid options write
_OPTION_OF_FIELD = {
    "cycles": "--cycles",
    "radio.sigma_db": "--sigma",
    "radio.model": "--radio-model",
    "robot.speed_kmh": "--robot-speed",
    "mobility.speed_kmh": "--target-speed",
    "policy.sws": "--sws",
    "policy.phi_deg": "--phi",
    "policy.estimator": "--estimator",
}


def _option_of(exc) -> str:
    """The options whose values the validation error ``exc`` names (every grid option for
    a rule that spans fields)."""
    from hotcold.sim.config import error_keys

    options = []
    for field in error_keys(exc):
        option = _OPTION_OF_FIELD.get(field, "--sigma/--robot-speed/--target-speed/--sws/--phi")
        if option not in options:
            options.append(option)
    return "/".join(options)


def parse_values(text: str, option: str, *, integer: bool = False) -> list[float]:
    """The sorted distinct values of a list or range option (:mod:`hotcold.cli.lists`:
    ``0,2,4``, ``90:180:5``, ``1:10``); ``typer.BadParameter`` otherwise."""
    values = parse_numbers(text, option, integer=integer)
    return sorted(set(values or []))


def tune(
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            parser=nonempty_path,
            metavar="<path>",
            help="The tuned table: .csv or .parquet, one row per condition.",
        ),
    ],
    sigma: Annotated[
        str, typer.Option(help="Fading σ [dB]: a list 0,2,4 or a range 0:6[:step].")
    ] = "2",
    robot_speed: Annotated[str, typer.Option(help="Robot speeds [km/h] (list or range).")] = "7.2",
    target_speed: Annotated[
        str, typer.Option(help="Target speeds [km/h] (list or range).")
    ] = "3.6",
    sws: Annotated[str, typer.Option(help="Candidate SWS values (list or range).")] = "1:10",
    phi: Annotated[str, typer.Option(help="Candidate φ values [°] (list or range).")] = "90:180",
    preset: Annotated[str, typer.Option(help="paper or reference: the base settings.")] = "paper",
    config: Annotated[
        Path | None,
        typer.Option(
            "--config",
            exists=True,
            dir_okay=False,
            help="TOML/JSON overrides on the preset (arena, radio model, estimator, ...).",
        ),
    ] = None,
    radio_model: Annotated[
        str | None, typer.Option(help="paper or reference (default: the preset's).")
    ] = None,
    estimator: Annotated[
        str | None, typer.Option(help="mean, median or kalman (default: the preset's).")
    ] = None,
    seeds: Annotated[int, typer.Option(min=2, max=1_000_000, help="Seeds per candidate.")] = 100,
    first_seed: Annotated[int, typer.Option(min=0, help="Seeds are first..first+N-1.")] = 1,
    cycles: Annotated[int, typer.Option(min=1, max=100_000_000, help="Cycles per run.")] = 2000,
    metric: Annotated[
        str, typer.Option(help="avg_distance_m (minimised), cycles_in_range or cycles_in_halt.")
    ] = "avg_distance_m",
    halving: Annotated[
        bool, typer.Option(help="Drop clearly worse candidates early (paired comparison).")
    ] = True,
    scheduler: Annotated[
        str | None,
        typer.Option(help="Dask scheduler address: run the full search there, resumably."),
    ] = None,
    workers: Annotated[
        int,
        typer.Option(
            min=0,
            max=256,
            help="Local Dask worker processes for a full, resumable search (0: in process, "
            "with halving).",
        ),
    ] = 0,
    progress: Annotated[bool, typer.Option(help="Show a progress bar (Dask).")] = True,
) -> None:
    """Find the best (SWS, φ) for every condition (σ × robot speed × target speed) by
    simulation, every candidate on the same seeds; write one row per condition with the
    runner-up and the paired 95 % confidence interval of their difference."""
    from pydantic import ValidationError

    from hotcold.cli.reproduce import check_scheduler
    from hotcold.experiments.tune import METRICS, Condition, run_dask, write_table
    from hotcold.experiments.tune import tune as run_tune
    from hotcold.radio_models import RADIO_MODELS
    from hotcold.registry import ESTIMATORS, PRESETS
    from hotcold.sim.config import SimConfig, explain_validation, load_config

    output_file(out, "--out", (".csv", ".parquet"))
    if preset not in PRESETS:
        raise typer.BadParameter(f"{preset!r}; valid: {', '.join(PRESETS)}", param_hint="--preset")
    if radio_model is not None and radio_model not in RADIO_MODELS:
        raise typer.BadParameter(
            f"{radio_model!r}; valid: {', '.join(RADIO_MODELS)}", param_hint="--radio-model"
        )
    if estimator is not None and estimator not in ESTIMATORS:
        raise typer.BadParameter(
            f"{estimator!r}; valid: {', '.join(ESTIMATORS)}", param_hint="--estimator"
        )
    if metric not in METRICS:
        raise typer.BadParameter(f"{metric!r}; valid: {', '.join(METRICS)}", param_hint="--metric")
    sigmas = parse_values(sigma, "--sigma")
    speeds = parse_values(robot_speed, "--robot-speed")
    targets = parse_values(target_speed, "--target-speed")
    sws_values = parse_values(sws, "--sws", integer=True)
    phis = parse_values(phi, "--phi")
    scheduler = check_scheduler(scheduler)
    base = load_config(config, preset=preset) if config is not None else SimConfig.preset(preset)
    over: dict = {"cycles": cycles, "radio": {}, "policy": {}}
    if radio_model is not None:
        over["radio"]["model"] = radio_model
    if estimator is not None:
        over["policy"]["estimator"] = estimator
    conditions = [Condition(s, r, t) for s in sigmas for r in speeds for t in targets]
    try:
        base = base.with_(**over)
        from hotcold.experiments.tune import condition_config

        for c in conditions:  # every setting is validated before anything runs
            cfg = condition_config(base, c)
        for s in (sws_values[0], sws_values[-1]):
            for p in (phis[0], phis[-1]):
                cfg.with_(policy={"sws": s, "phi_deg": p})
    except ValidationError as exc:
        raise typer.BadParameter(explain_validation(exc), param_hint=_option_of(exc)) from exc
    announce_compile()
    import time

    from hotcold.provenance import provenance

    seed_list = list(range(first_seed, first_seed + seeds))
    t0 = time.perf_counter()
    if scheduler is not None or workers > 0:
        runs_out = out.with_name(out.stem + ".runs.parquet")
        table = run_dask(
            base,
            conditions,
            sws_values,
            phis,
            seed_list,
            runs_out,
            metric=metric,
            scheduler=scheduler,
            workers=workers,
            progress=progress,
        )
    else:
        done = []

        def said(res) -> None:
            done.append(res)
            c = res.condition
            typer.echo(
                f"σ {c.sigma_db:g} dB, robot {c.robot_speed_kmh:g} km/h, target "
                f"{c.target_speed_kmh:g} km/h: SWS {res.best[0]}, φ {res.best[1]:g}° "
                f"({metric} {res.best_value:.3f}; runner-up "
                f"{res.runner_up[0] if res.runner_up else '-'}/"
                f"{res.runner_up[1] if res.runner_up else '-'} by {res.diff_mean:+.3f}, 95 % CI "
                f"[{res.diff_ci[0]:+.3f}, {res.diff_ci[1]:+.3f}])",
                err=True,
            )

        try:
            table = run_tune(
                base,
                conditions,
                sws_values,
                phis,
                seed_list,
                metric=metric,
                halving=halving,
                on_condition=said,
            )
        except KeyboardInterrupt:
            from hotcold.errors import Interrupted

            raise Interrupted(
                f"{len(done)} of {plural(len(conditions), 'condition')} tuned (printed above); "
                f"nothing was written to {out}; run the same command again to start over "
                "(with --workers N a search resumes)"
            ) from None
    seconds = time.perf_counter() - t0
    write_table(table, out)
    side = out.with_name(out.name + ".provenance.json")
    record = provenance(seconds=seconds) | {
        "conditions": len(conditions),
        "candidates": len(sws_values) * len(phis),
        "seeds": seeds,
        "cycles": cycles,
        "halving": bool(halving and scheduler is None and workers == 0),
        "robot_cycles": int(table["robot_cycles"].sum()),
    }
    side.write_text(json.dumps(record, indent=2) + "\n")
    typer.echo(f"{plural(len(table), 'condition')} -> {out} ({seconds:.1f} s; provenance: {side})")
