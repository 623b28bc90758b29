"""`hotcold sweep`: run a parameter grid on Dask into one tidy table (resumable)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any

import typer

from hotcold.cli.options import (
    SchedulerOption,
    WorkersOption,
    announce_compile,
    nonempty_path,
    output_file,
)
from hotcold.cli.policies import PolicyModuleOption, load_modules
from hotcold.cli.reproduce import check_scheduler
from hotcold.policies.follower import follower_names

__all__ = ["sweep"]


def _floats(text: str | None, option: str) -> list[float] | None:
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError as exc:
        raise typer.BadParameter(
            f"{text!r} is not a comma-separated list of numbers", param_hint=option
        ) from exc
    if not values:
        raise typer.BadParameter("empty list", param_hint=option)
    bad = [v for v in values if not math.isfinite(v)]
    if bad:
        raise typer.BadParameter(f"{bad[0]!r} is not a finite number", param_hint=option)
    return values


def _ints(text: str | None, option: str) -> list[int] | None:
    values = _floats(text, option)
    if values is None:
        return None
    if any(v != int(v) for v in values):
        raise typer.BadParameter(f"{text!r} must list integers", param_hint=option)
    return [int(v) for v in values]


#: grid key -> the option that sets it (for messages that name what the user typed)
_OPTION_OF = {
    "sws": "--sws",
    "sigma_db": "--sigma",
    "robot_speed_kmh": "--robot-speed",
    "kalman_r": "--kalman-r",
    "preset": "--preset",
    "policy": "--policy",
    "estimator": "--estimator",
    "radio_model": "--radio-model",
    "cycles": "--cycles",
}
#: a setting's configuration key -> the grid key that sets it
_GRID_KEY_OF = {
    "policy.sws": "sws",
    "radio.sigma_db": "sigma_db",
    "robot.speed_kmh": "robot_speed_kmh",
    "policy.kalman_r": "kalman_r",
    "policy.estimator": "estimator",
    "radio.model": "radio_model",
    "cycles": "cycles",
}


def _name(key: str, given: dict[str, Any]) -> str:
    """How to name grid ``key`` to the user: its option if one was given, else the key."""
    if given.get(key) is not None and key in _OPTION_OF:
        return _OPTION_OF[key]
    return f"grid key {key!r}"


def _words(text: str | None) -> list[str] | None:
    return None if text is None else [v.strip() for v in text.split(",") if v.strip()]


def sweep(
    out: Annotated[
        Path,
        typer.Option(
            "--out", parser=nonempty_path, help="Results table: .parquet or .csv (parts beside)."
        ),
    ],
    grid_file: Annotated[
        Path | None,
        typer.Option(
            "--grid",
            exists=True,
            dir_okay=False,
            help="TOML/JSON grid (keys as the options below); options given win.",
        ),
    ] = None,
    preset: Annotated[str | None, typer.Option(help="reference,paper")] = None,
    policy: Annotated[
        str | None,
        typer.Option(
            help="Followers, e.g. hotcold,trilateration,static (any of "
            + ", ".join(follower_names())
            + ", or one that --policy-module registers)."
        ),
    ] = None,
    policy_module: PolicyModuleOption = None,
    sws: Annotated[str | None, typer.Option(help="Samples window sizes, e.g. 1,2,3")] = None,
    sigma: Annotated[str | None, typer.Option(help="Shadowing σ values [dB], e.g. 0,2,4")] = None,
    robot_speed: Annotated[str | None, typer.Option(help="Robot speeds [km/h]")] = None,
    estimator: Annotated[str | None, typer.Option(help="mean,median,kalman")] = None,
    kalman_r: Annotated[str | None, typer.Option(help="Kalman R values [dB²]")] = None,
    radio_model: Annotated[
        str | None, typer.Option(help="paper,reference (default: the preset's)")
    ] = None,
    seeds: Annotated[int, typer.Option(min=1, max=1_000_000, help="Seeds per setting.")] = 5,
    first_seed: Annotated[int, typer.Option(min=0, help="Seeds are first..first+N-1.")] = 1,
    cycles: Annotated[
        int | None, typer.Option(min=1, max=100_000_000, help="Cycles per run.")
    ] = None,
    scheduler: SchedulerOption = None,
    workers: WorkersOption = 2,
    seed_block: Annotated[int, typer.Option(min=1, help="Seeds per task.")] = 10,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
    crash_after: Annotated[
        int | None, typer.Option(min=1, hidden=True, help="Testing: SIGKILL after N parts.")
    ] = None,
) -> None:
    """Run every combination of the listed values, one row per run in --out."""
    from pydantic import ValidationError

    from hotcold.errors import ConfigError
    from hotcold.experiments.grid import Grid
    from hotcold.experiments.sweep import run_sweep
    from hotcold.sim.config import error_keys, explain_validation, read_json_or_toml

    output_file(out, "--out", (".parquet", ".csv"))
    scheduler = check_scheduler(scheduler)
    load_modules(policy_module)  # before the workers start: they inherit it
    spec: dict[str, Any] = {}
    if grid_file is not None:
        try:
            spec = read_json_or_toml(grid_file)
        except (OSError, ValueError) as exc:
            raise typer.BadParameter(str(exc), param_hint="--grid") from exc
        if not isinstance(spec, dict):
            raise typer.BadParameter(
                f"the top level must be an object of grid keys, got {type(spec).__name__}",
                param_hint="--grid",
            )
    given = {
        "preset": _words(preset),
        "policy": _words(policy),
        "sws": _ints(sws, "--sws"),
        "sigma_db": _floats(sigma, "--sigma"),
        "robot_speed_kmh": _floats(robot_speed, "--robot-speed"),
        "estimator": _words(estimator),
        "kalman_r": _floats(kalman_r, "--kalman-r"),
        "radio_model": _words(radio_model),
        "cycles": cycles,
    }
    spec.update({k: v for k, v in given.items() if v is not None})
    spec.setdefault("seeds", list(range(first_seed, first_seed + seeds)))
    try:
        grid = Grid.model_validate(spec)
    except ValidationError as exc:
        top = {str(e["loc"][0]) for e in exc.errors() if e["loc"]}
        hint = ", ".join(sorted(_name(k, given) for k in top)) or "grid"
        raise typer.BadParameter(explain_validation(exc, Grid), param_hint=hint) from exc
    try:  # every setting is validated before anything runs or is written
        grid.points()
    except ValidationError as exc:
        keys = set(error_keys(exc))
        names = sorted({_name(_GRID_KEY_OF[k], given) for k in keys if k in _GRID_KEY_OF})
        hint = ", ".join(names) or "grid key 'overrides'"
        raise typer.BadParameter(explain_validation(exc), param_hint=hint) from exc
    except ConfigError as exc:
        raise typer.BadParameter(str(exc), param_hint="grid") from exc
    announce_compile()
    import time

    from hotcold.provenance import provenance

    t0 = time.perf_counter()
    table = run_sweep(
        grid,
        out,
        scheduler=scheduler,
        workers=workers,
        seed_block=seed_block,
        progress=progress,
        crash_after=crash_after,
    )
    seconds = time.perf_counter() - t0
    record = provenance(seconds=seconds) | {
        "runs": len(table),
        "runs_reused": table.attrs["runs_reused"],
        "runs_computed": table.attrs["runs_computed"],
    }
    side = out.with_name(out.name + ".provenance.json")
    side.write_text(json.dumps(record, indent=2) + "\n")
    typer.echo(
        f"{len(table)} runs -> {out} ({record['runs_computed']} computed, "
        f"{record['runs_reused']} reused, {seconds:.1f} s; provenance: {side})"
    )
