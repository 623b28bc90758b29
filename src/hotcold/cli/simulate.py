"""`hotcold simulate`: run the batch simulator on one setting and print the KPIs per run."""

from __future__ import annotations

import json
import math
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from hotcold.cli.options import announce_compile, finite_float
from hotcold.cli.policies import (
    PolicyModuleOption,
    PolicyOptionOption,
    load_modules,
    parse_policy_options,
)
from hotcold.policies.follower import follower_names
from hotcold.registry import (
    ESTIMATORS,
    HOTCOLD_VARIANTS,
    MOBILITY_MODELS,
    PRESETS,
    SIGNAL_LOSS_RULES,
)

if TYPE_CHECKING:
    from hotcold.sim import SimConfig

__all__ = ["simulate"]

# the choices come from the registries; the simulator itself is imported only when it runs
Radio = StrEnum("Radio", {n: n for n in PRESETS})
Estimator = StrEnum("Estimator", {n: n for n in ESTIMATORS})
Variant = StrEnum("Variant", {n: n for n in HOTCOLD_VARIANTS})
SignalLoss = StrEnum("SignalLoss", {n: n for n in SIGNAL_LOSS_RULES})
Mobility = StrEnum("Mobility", {n: n for n in MOBILITY_MODELS if n != "scripted"})


def simulate(
    ctx: typer.Context,
    policy: Annotated[
        str,
        typer.Option(
            help="The follower: "
            + ", ".join(follower_names())
            + ", or one that --policy-module registers (hotcold policies list)."
        ),
    ] = "hotcold",
    policy_module: PolicyModuleOption = None,
    policy_option: PolicyOptionOption = None,
    sws: Annotated[int, typer.Option(min=1, max=1000, help="Samples window size.")] = 4,
    phi: Annotated[
        float,
        typer.Option(
            callback=finite_float(0, 360, lo_open=True, hi_open=True),
            help="Hot-Cold rotation angle φ [degrees], in (0, 360).",
        ),
    ] = 137.0,
    sigma: Annotated[
        float,
        typer.Option(callback=finite_float(0, 50), help="Shadowing σ [dB], in [0, 50]."),
    ] = 0.0,
    robot_speed: Annotated[
        float,
        typer.Option(
            callback=finite_float(0, 200, lo_open=True), help="Robot speed [km/h], in (0, 200]."
        ),
    ] = 7.2,
    target_speed: Annotated[
        float,
        typer.Option(
            callback=finite_float(0, 200, lo_open=True), help="Target speed [km/h], in (0, 200]."
        ),
    ] = 3.6,
    cycles: Annotated[
        int, typer.Option(min=1, max=100_000_000, help="Cycles per run (0.5 s each).")
    ] = 2000,
    runs: Annotated[int, typer.Option(min=1, max=1_000_000, help="Number of runs.")] = 5,
    seed: Annotated[int, typer.Option(min=0, help="First seed; runs use seed, seed+1, ...")] = 1,
    radio: Annotated[
        Radio,
        typer.Option(
            help="paper: the paper's equation, Algorithm 1, turns of 2 cycles, lost "
            "readings below sensitivity, the reading taken before anything moves. "
            "reference: the published simulator (its link budget, per-cycle logic and "
            "order of events: the target moves before the reading; instant turns). "
            "prototype: the authors' robot program (window medians, readings while turning "
            "clear the window, a stop at -50 dBm, 10 km/h, 2.5 s turns)."
        ),
    ] = Radio.paper,
    estimator: Annotated[Estimator, typer.Option(help="Window estimator.")] = Estimator.mean,
    kalman_r: Annotated[
        float,
        typer.Option(
            callback=finite_float(0, 1e6, lo_open=True),
            help="Kalman observation-noise covariance R [dB²], in (0, 1e6].",
        ),
    ] = 1.0,
    variant: Annotated[
        Variant | None,
        typer.Option(help="Hot-Cold cycle logic (default: follows --radio)."),
    ] = None,
    turn_cycles: Annotated[
        int | None,
        typer.Option(
            min=0,
            max=1000,
            help="Cycles a direction change takes (default: 2 for paper, 0 for reference).",
        ),
    ] = None,
    halt_distance: Annotated[
        float,
        typer.Option(callback=finite_float(0, 1e4, lo_open=True), help="Halt distance [m]."),
    ] = 3.0,
    mobility: Annotated[Mobility, typer.Option(help="Target mobility model.")] = (
        Mobility.random_waypoint
    ),
    on_signal_loss: Annotated[
        SignalLoss,
        typer.Option(
            help="What a robot does once the signal is lost (no reading): carry on "
            "(continue), stand (stop) or turn back 180° (reverse)."
        ),
    ] = SignalLoss.stop,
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
    given = {
        name
        for name, src in ((n, ctx.get_parameter_source(n)) for n in ctx.params)
        if src is not None and src.name != "DEFAULT"
    }
    overrides: dict[str, Any] = {
        "cycles": cycles,
        "radio": {"sigma_db": sigma},
        "robot": {"speed_kmh": robot_speed},
        "mobility": {"speed_kmh": target_speed, "model": mobility.value},
        "policy": {
            "name": policy,
            "sws": sws,
            "phi_deg": phi,
            "estimator": estimator.value,
            "kalman_r": kalman_r,
            "halt_distance_m": halt_distance,
            "on_signal_loss": on_signal_loss.value,
        },
    }
    if variant is not None:
        overrides["policy"]["variant"] = variant.value
    load_modules(policy_module)
    own = parse_policy_options(policy_option)
    if policy not in follower_names():
        from hotcold.errors import ConfigError
        from hotcold.policies.follower import get_follower

        try:
            get_follower(policy)
        except ConfigError as exc:
            raise typer.BadParameter(str(exc), param_hint="--policy") from None
    if turn_cycles is not None:
        overrides["robot"]["turn_cycles"] = turn_cycles
    import numpy as np
    from pydantic import ValidationError

    from hotcold.errors import ConfigError
    from hotcold.sim import KPI_COLUMNS, SimConfig, load_config
    from hotcold.sim import simulate as run_simulation
    from hotcold.sim.config import explain_validation

    try:
        if config is not None:
            base = load_config(config, preset=radio.value)
            overrides = _with_own(_only_given(overrides, given), own)
            cfg = base.with_(**overrides)
        else:
            # the options' defaults are the paper's values: only those given override a
            # preset (the prototype preset has values of its own)
            cfg = SimConfig.preset(radio.value, **_with_own(_only_given(overrides, given), own))
    except ValidationError as exc:
        raise typer.BadParameter(
            explain_validation(exc, SimConfig),
            param_hint="--config" if config is not None else None,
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
        for i, (s, d, r, h) in enumerate(cols, start):
            row = {"seed": s, "avg_distance_m": d, "cycles_in_range": r, "cycles_in_halt": h}
            out.write(("" if i == 0 else ", ") + json.dumps(row, allow_nan=False))
    out.write("]}\n")
    out.flush()


#: the console table lists at most this many runs (the summary covers them all)
TABLE_ROWS = 20


def _with_own(overrides: dict[str, Any], own: dict[str, Any]) -> dict[str, Any]:
    """``-O KEY=VALUE`` options on top of the policy overrides."""
    if own:
        overrides = {**overrides, "policy": {**overrides.get("policy", {}), **own}}
    return overrides


def _only_given(overrides: dict[str, Any], given: set[str]) -> dict[str, Any]:
    """Keep the overrides whose command-line option was given explicitly."""
    option_of = {
        ("cycles",): "cycles",
        ("radio", "sigma_db"): "sigma",
        ("robot", "speed_kmh"): "robot_speed",
        ("robot", "turn_cycles"): "turn_cycles",
        ("mobility", "speed_kmh"): "target_speed",
        ("mobility", "model"): "mobility",
        ("policy", "name"): "policy",
        ("policy", "sws"): "sws",
        ("policy", "phi_deg"): "phi",
        ("policy", "estimator"): "estimator",
        ("policy", "kalman_r"): "kalman_r",
        ("policy", "halt_distance_m"): "halt_distance",
        ("policy", "variant"): "variant",
        ("policy", "on_signal_loss"): "on_signal_loss",
    }
    out: dict[str, Any] = {}
    for path, option in option_of.items():
        if option not in given:
            continue
        node = overrides
        for part in path[:-1]:
            node = node.get(part, {})
        if path[-1] not in node:
            continue
        target = out
        for part in path[:-1]:
            target = target.setdefault(part, {})
        target[path[-1]] = node[path[-1]]
    return out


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
