"""`hotcold tune`: the best (SWS, φ) per condition, as a table adaptive Hot-Cold loads."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from hotcold.cli.field_options import choice_enum, field_option, hint_for, values_option
from hotcold.cli.lists import parse_numbers, plural
from hotcold.cli.options import announce_compile, nonempty_path, output_file
from hotcold.fields import field_at

__all__ = ["parse_values", "tune"]

Estimator = choice_enum("estimator")


#: tune's axes: the conditions (σ × robot speed × target speed) and the candidates (SWS ×
#: φ), each the option of a configuration field (hotcold.fields)
CONDITION_AXES = ("sigma", "robot-speed", "target-speed")
CANDIDATE_AXES = ("sws", "phi")


def _option_of(exc) -> str:
    """The options whose values the validation error ``exc`` names (every axis's option for
    a rule that spans fields)."""
    from hotcold.sim.config import error_keys

    every = "/".join(field_at(o).flag for o in (*CONDITION_AXES, *CANDIDATE_AXES))
    return hint_for(error_keys(exc), default=every)


def parse_values(text: str, option: str, *, integer: bool = False) -> list[float]:
    """The sorted distinct values of a list or range option (:mod:`hotcold.cli.lists`:
    ``0,2,4``, ``90:180:5``, ``1:10``); ``typer.BadParameter`` otherwise."""
    values = parse_numbers(text, option, integer=integer)
    return sorted(set(values or []))


def tune(
    ctx: typer.Context,
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            parser=nonempty_path,
            metavar="<path>",
            help="The tuned table: .csv or .parquet, one row per condition.",
        ),
    ],
    sigma: str = values_option("sigma", default="2"),
    robot_speed: str = values_option("robot-speed", default="7.2"),
    target_speed: str = values_option("target-speed", default="3.6"),
    sws: str = values_option("sws", default="1:10", extra="candidates"),
    phi: str = values_option("phi", default="90:180", extra="candidates"),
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
    radio_model: str | None = field_option(
        "radio-model", default=None, extra="(default: the preset's)"
    ),
    estimator: Estimator | None = field_option(
        "estimator", default=None, extra="(default: the preset's)"
    ),
    seeds: Annotated[int, typer.Option(min=2, max=1_000_000, help="Seeds per candidate.")] = 100,
    first_seed: Annotated[int, typer.Option(min=0, help="Seeds are first..first+N-1.")] = 1,
    cycles: int = field_option("cycles"),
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
    from hotcold.radio_models import check_radio_model
    from hotcold.registry import PRESETS
    from hotcold.sim.config import SimConfig, explain_validation, load_config

    output_file(out, "--out", (".csv", ".parquet"))
    if preset not in PRESETS:
        raise typer.BadParameter(f"{preset!r}; valid: {', '.join(PRESETS)}", param_hint="--preset")
    if radio_model is not None:
        try:
            check_radio_model(radio_model)
        except ValueError as exc:
            raise typer.BadParameter(str(exc), param_hint="--radio-model") from None
    if metric not in METRICS:
        raise typer.BadParameter(f"{metric!r}; valid: {', '.join(METRICS)}", param_hint="--metric")
    sigmas, speeds, targets = (
        parse_values(ctx.params[o.replace("-", "_")], field_at(o).flag) for o in CONDITION_AXES
    )
    sws_values, phis = (
        parse_values(
            ctx.params[o.replace("-", "_")], field_at(o).flag, integer=field_at(o).kind is int
        )
        for o in CANDIDATE_AXES
    )
    scheduler = check_scheduler(scheduler)
    base = load_config(config, preset=preset) if config is not None else SimConfig.preset(preset)
    over: dict = {"cycles": cycles, "radio": {}, "policy": {}}
    if radio_model is not None:
        over["radio"]["model"] = radio_model
    if estimator is not None:
        over["policy"]["estimator"] = estimator.value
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
