"""`hotcold sweep`: run a parameter grid on Dask into one tidy table (resumable)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

from hotcold.cli.field_options import field_option, values_option
from hotcold.cli.lists import parse_numbers, parse_words, plural
from hotcold.cli.options import (
    SchedulerOption,
    WorkersOption,
    announce_compile,
    nonempty_path,
    output_file,
)
from hotcold.cli.policies import (
    PolicyModuleOption,
    PolicyOptionOption,
    load_modules,
    parse_policy_options,
)
from hotcold.cli.reproduce import check_scheduler
from hotcold.experiments.grid import AXES
from hotcold.fields import field_at
from hotcold.policies.follower import follower_names

__all__ = ["sweep"]


#: the grid keys that set a configuration field -> the field's option: the followers, the
#: axes (hotcold.experiments.grid.AXES) and the cycles
_KEYS = {"policy": "policy", **AXES, "cycles": "cycles"}
#: grid key -> the option that sets it (for messages that name what the user typed)
_OPTION_OF = {
    "preset": "--preset",  # a preset is no configuration field
    **{key: field_at(option).flag for key, option in _KEYS.items()},
}
#: a setting's configuration key -> the grid key that sets it
_GRID_KEY_OF = {field_at(option).key: key for key, option in _KEYS.items()}


def _name(key: str, given: dict[str, Any]) -> str:
    """How to name grid ``key`` to the user: its option if one was given, else the key."""
    if given.get(key) is not None and key in _OPTION_OF:
        return _OPTION_OF[key]
    return f"grid key {key!r}"


#: the grid keys (a --grid file's) and the option that sets each, for --help
_GRID_HELP = ", ".join(f"{k} ({o})" for k, o in _OPTION_OF.items() if k != "cycles")


def _grid_keys(spec: dict[str, Any]) -> dict[str, Any]:
    """A grid file's keys, its options' names accepted too (``sigma`` for ``sigma_db``)."""
    alias = {o.removeprefix("--"): k for k, o in _OPTION_OF.items()}
    alias |= {a.replace("-", "_"): k for a, k in list(alias.items())}
    out: dict[str, Any] = {}
    given_as: dict[str, str] = {}
    for key, value in spec.items():
        name = alias.get(key, key) if key not in _OPTION_OF else key
        if name in out:
            raise typer.BadParameter(
                f"grid keys {given_as[name]!r} and {key!r} set the same thing; give one",
                param_hint="--grid",
            )
        out[name] = value
        given_as[name] = key
    return out


def _parse_axis(text: str | None, option: str) -> list | None:
    """An axis option's values: words for a field of choices, numbers otherwise."""
    entry = field_at(option)
    if entry.choices() is not None:
        return parse_words(text, entry.flag)
    return parse_numbers(text, entry.flag, integer=entry.kind is int)


def sweep(
    ctx: typer.Context,
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            parser=nonempty_path,
            metavar="<path>",
            help="Results table: .parquet or .csv (parts beside).",
        ),
    ],
    grid_file: Annotated[
        Path | None,
        typer.Option(
            "--grid",
            exists=True,
            dir_okay=False,
            help="TOML/JSON grid: an object of lists under the keys " + _GRID_HELP + ", "
            "seeds, cycles and overrides (nested settings for every run); an option's name "
            "is accepted as its key; options given win.",
        ),
    ] = None,
    preset: Annotated[
        str | None,
        typer.Option(help="Presets, e.g. reference,paper (default: reference)."),
    ] = None,
    policy: Annotated[
        str | None,
        typer.Option(
            help="Followers, e.g. hotcold,trilateration,static (any of "
            + ", ".join(follower_names())
            + ", or one that --policy-module registers)."
        ),
    ] = None,
    policy_module: PolicyModuleOption = None,
    policy_option: PolicyOptionOption = None,
    sws: str | None = values_option("sws", extra="default: the preset's"),
    sigma: str | None = values_option("sigma", extra="default: the preset's"),
    robot_speed: str | None = values_option("robot-speed", extra="default: the preset's"),
    estimator: str | None = values_option("estimator", extra="default: the preset's"),
    kalman_r: str | None = values_option("kalman-r", extra="default: the preset's"),
    radio_model: str | None = values_option("radio-model", extra="default: the preset's"),
    seeds: Annotated[int, typer.Option(min=1, max=1_000_000, help="Seeds per setting.")] = 5,
    first_seed: Annotated[int, typer.Option(min=0, help="Seeds are first..first+N-1.")] = 1,
    cycles: int | None = field_option(
        "cycles",
        default=None,
        extra=f"(default: the preset's, {field_at('cycles').default})",
    ),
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
        spec = _grid_keys(spec)
    given = {
        "preset": parse_words(preset, "--preset"),
        "policy": parse_words(policy, "--policy"),
        **{
            key: _parse_axis(ctx.params[option.replace("-", "_")], option)
            for key, option in AXES.items()
        },
        "cycles": cycles,
    }
    spec.update({k: v for k, v in given.items() if v is not None})
    spec.setdefault("seeds", list(range(first_seed, first_seed + seeds)))
    own = parse_policy_options(policy_option)  # a follower's options, for every setting
    if own:
        over = spec.get("overrides")
        over = dict(over) if isinstance(over, dict) else {}
        section = over.get("policy")
        over["policy"] = {**(section if isinstance(section, dict) else {}), **own}
        spec["overrides"] = over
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
        names += sorted({f"-O {k[7:]}" for k in keys if k[7:] in own and k.startswith("policy.")})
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
        f"{plural(len(table), 'run')} -> {out} ({record['runs_computed']} computed, "
        f"{record['runs_reused']} reused, {seconds:.1f} s; provenance: {side})"
    )
