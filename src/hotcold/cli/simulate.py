"""`hotcold simulate`: run the batch simulator on one setting and print the KPIs per run."""

from __future__ import annotations

import json
import math
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from hotcold.cli.field_options import choice_enum, field_option, given_overrides, hint_for
from hotcold.cli.options import announce_compile
from hotcold.cli.policies import (
    PolicyModuleOption,
    PolicyOptionOption,
    load_modules,
    parse_policy_options,
)
from hotcold.policies.follower import follower_names
from hotcold.registry import PRESETS

if TYPE_CHECKING:
    from hotcold.sim import SimConfig

__all__ = ["simulate"]

# the presets come from the registry; every option that sets a configuration field is built
# from that field (hotcold.fields: its description, unit, default, bounds and choices); the
# simulator itself is imported only when it runs
Radio = StrEnum("Radio", {n: n for n in PRESETS})
Estimator = choice_enum("estimator")
Variant = choice_enum("variant")
SignalLoss = choice_enum("on-signal-loss")
Mobility = choice_enum("mobility", exclude=("scripted",))


def simulate(
    ctx: typer.Context,
    policy: str = field_option(
        "policy",
        extra="Known: " + ", ".join(follower_names()) + ", or one that --policy-module registers.",
    ),
    policy_module: PolicyModuleOption = None,
    policy_option: PolicyOptionOption = None,
    sws: int = field_option("sws"),
    phi: float = field_option("phi"),
    sigma: float = field_option("sigma"),
    robot_speed: float = field_option("robot-speed"),
    target_speed: float = field_option("target-speed"),
    cycles: int = field_option("cycles"),
    runs: Annotated[int, typer.Option(min=1, max=1_000_000, help="Number of runs.")] = 5,
    seed: Annotated[int, typer.Option(min=0, help="First seed; runs use seed, seed+1, ...")] = 1,
    radio: Annotated[
        Radio,
        typer.Option(
            help="paper: the paper's equation, Algorithm 1, turns of 2 cycles, "
            "lost readings below sensitivity, the reading taken before anything moves. "
            "reference: the published simulator (its link budget, per-cycle logic and "
            "order of events: the target moves before the reading; instant turns). "
            "prototype: the authors' robot program (window medians, readings while turning "
            "clear the window, a stop at -50 dBm, 10 km/h, 2.5 s turns)."
        ),
    ] = Radio.paper,
    radio_model: str | None = field_option(
        "radio-model",
        default=None,
        extra="Or one that --policy-module registers (default: --radio's).",
    ),
    estimator: Estimator = field_option("estimator"),
    kalman_r: float = field_option("kalman-r"),
    variant: Variant | None = field_option("variant", default=None, extra="(default: --radio's)"),
    turn_cycles: int | None = field_option(
        "turn-cycles", default=None, extra="(default: --radio's)"
    ),
    halt_distance: float = field_option("halt-distance"),
    mobility: Mobility = field_option("mobility"),
    on_signal_loss: SignalLoss = field_option("on-signal-loss"),
    config: Annotated[
        Path | None,
        typer.Option(
            exists=True,
            dir_okay=False,
            help="TOML/JSON file of configuration overrides; options given on the "
            "command line win.",
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Run the batch simulator on one setting and print the KPIs of every run."""
    # the options given on the command line, as configuration overrides (their defaults are
    # the fields', the paper's values: only those given override a preset or a config file)
    overrides = given_overrides(ctx, ctx.params)
    load_modules(policy_module)
    own = parse_policy_options(policy_option)
    if policy not in follower_names():
        from hotcold.errors import ConfigError
        from hotcold.policies.follower import get_follower

        try:
            get_follower(policy)
        except ConfigError as exc:
            raise typer.BadParameter(str(exc), param_hint="--policy") from None
    import numpy as np
    from pydantic import ValidationError

    from hotcold.errors import ConfigError
    from hotcold.sim import KPI_COLUMNS, SimConfig, load_config
    from hotcold.sim import simulate as run_simulation
    from hotcold.sim.config import error_keys, explain_validation

    try:
        if config is not None:
            base = load_config(config, preset=radio.value)
            cfg = base.with_(**_with_own(overrides, own))
        else:
            cfg = SimConfig.preset(radio.value, **_with_own(overrides, own))
    except ValidationError as exc:
        raise typer.BadParameter(
            explain_validation(exc, SimConfig),
            param_hint=hint_for(
                error_keys(exc), own=own, default="--config" if config is not None else None
            ),
        ) from None
    except (ConfigError, ValueError) as exc:
        raise typer.BadParameter(
            str(exc), param_hint="--config" if config is not None else None
        ) from exc
    import time

    announce_compile()
    t0 = time.perf_counter()
    result = run_simulation(cfg, range(seed, seed + runs))
    seconds = time.perf_counter() - t0
    table = result.columns
    summary = {
        col: {"mean": float(np.mean(table[col])), "std": float(np.std(table[col]))}
        for col in KPI_COLUMNS
    }
    link = cfg.radio.link_budget()
    if as_json:
        _write_json(cfg, table, summary, link, seed, runs, seconds)
        return
    _print_table(cfg, table, summary, link.range_m, cfg.policy.halt_threshold_dbm(link))


def _write_json(cfg, table, summary, link, seed: int, runs: int, seconds: float) -> None:
    """One JSON object on stdout; the runs are written row by row (memory stays flat)."""
    import sys

    from hotcold.provenance import provenance

    head = {
        "params": {
            **cfg.model_dump(mode="json"),
            "seeds": [seed, seed + runs - 1],
            "range_m": link.range_m,
            "halt_threshold_dbm": cfg.policy.halt_threshold_dbm(link),
        },
        "summary": summary,
        "provenance": provenance(seconds=seconds),
    }
    out = sys.stdout
    out.write(json.dumps(head, allow_nan=False)[:-1] + ', "runs": [')
    n = len(table["seed"])
    for start in range(0, n, 10_000):  # a block of rows at a time: memory stays flat
        cols = zip(
            table["seed"][start : start + 10_000].tolist(),
            table["avg_distance_m"][start : start + 10_000].tolist(),
            table["cycles_in_range"][start : start + 10_000].tolist(),
            table["cycles_in_halt"][start : start + 10_000].tolist(),
            strict=True,
        )
        rows = [
            {"seed": s, "avg_distance_m": d, "cycles_in_range": r, "cycles_in_halt": h}
            for s, d, r, h in cols
        ]
        # the block's rows encoded in one call, without the list's brackets: the text of
        # each row as json.dumps writes it, separated by ", " (as the list is)
        out.write(("" if start == 0 else ", ") + json.dumps(rows, allow_nan=False)[1:-1])
    out.write("]}\n")
    out.flush()


#: the console table lists at most this many runs (the summary covers them all)
TABLE_ROWS = 20


def _with_own(overrides: dict[str, Any], own: dict[str, Any]) -> dict[str, Any]:
    """``-O KEY=VALUE`` options on top of the policy overrides."""
    if own:
        overrides = {**overrides, "policy": {**overrides.get("policy", {}), **own}}
    return overrides


def _print_table(cfg: SimConfig, table, summary, range_m: float, halt_dbm: float) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    p = cfg.policy
    what = (
        f"{p.name} (SWS {p.sws}, φ {p.phi_deg:g}°, {p.estimator})"
        if hasattr(p, "sws") and hasattr(p, "phi_deg")
        else p.name
    )
    title = (
        f"{what} · radio {cfg.radio.model} · "
        f"σ {cfg.radio.sigma_db:g} dB · robot {cfg.robot.speed_kmh:g} km/h · "
        f"target {cfg.mobility.speed_kmh:g} km/h · {cfg.cycles} cycles"
    )
    t = Table(
        title=title,
        caption=f"range {range_m:.2f} m, halt threshold {halt_dbm:.2f} dBm; "
        "distances measured at the start of each cycle",
    )
    t.add_column("seed", justify="right")
    t.add_column("avg distance (m)", justify="right")
    t.add_column("cycles in range", justify="right")
    t.add_column("cycles in halt", justify="right")
    n = len(table["seed"])
    for s, d, r, h in zip(
        table["seed"][:TABLE_ROWS],
        table["avg_distance_m"][:TABLE_ROWS],
        table["cycles_in_range"][:TABLE_ROWS],
        table["cycles_in_halt"][:TABLE_ROWS],
        strict=True,
    ):
        t.add_row(str(s), f"{d:.2f}", str(r), str(h))
    if n > TABLE_ROWS:
        t.add_row(f"… {n - TABLE_ROWS:,} more", "(--json lists every run)", "", "")
    t.add_section()
    t.add_row(
        "mean",
        f"{summary['avg_distance_m']['mean']:.2f}",
        f"{summary['cycles_in_range']['mean']:.1f}",
        f"{summary['cycles_in_halt']['mean']:.1f}",
    )
    t.add_row(
        "std",
        f"{summary['avg_distance_m']['std']:.2f}",
        f"{summary['cycles_in_range']['std']:.1f}",
        f"{summary['cycles_in_halt']['std']:.1f}",
    )
    console.print(t)
    if math.isnan(summary["avg_distance_m"]["mean"]):  # pragma: no cover - defensive
        raise typer.Exit(1)
