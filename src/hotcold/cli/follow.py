"""``hotcold follow``: run the robot runtime (sense–decide–act at the broadcast rate).

The runtime and its adapters are imported only when the command runs.
"""

from __future__ import annotations

import contextlib
import math
import re
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer

from hotcold.cli.lists import plural
from hotcold.cli.options import finite_float, output_file
from hotcold.cli.policies import (
    PolicyModuleOption,
    PolicyOptionOption,
    load_modules,
    parse_policy_options,
)
from hotcold.registry import ESTIMATORS, PRESETS

__all__ = ["EXIT_FAULT", "follow", "parse_rssi"]

Preset = StrEnum("Preset", {n: n for n in PRESETS})
Estimator = StrEnum("Estimator", {n: n for n in ESTIMATORS})


class DriveKind(StrEnum):
    sim = "sim"
    ev3 = "ev3"


#: exit status of a run that a fault ended (a lost live source, no readings, a failing drive)
EXIT_FAULT = 3

RSSI_FORMS = "sim, replay:FILE, xbee:PORT, ble:ADDRESS or node:URL"
_MAC = re.compile(r"^[0-9A-Fa-f]{2}(:[0-9A-Fa-f]{2}){5}$")
_UUID = re.compile(r"^[0-9A-Fa-f]{8}-([0-9A-Fa-f]{4}-){3}[0-9A-Fa-f]{12}$")


def parse_rssi(text: str) -> tuple[str, str]:
    """``--rssi``: ``(kind, argument)``; a bad form raises ``typer.BadParameter``."""
    text = text.strip()
    if text == "sim":
        return "sim", ""
    kind, sep, arg = text.partition(":")
    arg = arg.strip()
    if not sep or kind not in ("replay", "xbee", "ble", "node"):
        raise typer.BadParameter(f"{text!r} is not one of {RSSI_FORMS}", param_hint="--rssi")
    if not arg:
        raise typer.BadParameter(f"{kind}: needs its argument ({kind}:…)", param_hint="--rssi")
    if kind == "replay":
        path = Path(arg)
        if not path.is_file():
            raise typer.BadParameter(f"replay: {arg} is not a file", param_hint="--rssi")
    elif kind == "ble" and not (_MAC.match(arg) or _UUID.match(arg)):
        raise typer.BadParameter(
            f"ble: {arg!r} is not a Bluetooth address (AA:BB:CC:DD:EE:FF) or a device UUID",
            param_hint="--rssi",
        )
    elif kind == "node" and not re.match(r"^https?://[^\s/]+", arg):
        raise typer.BadParameter(
            f"node: {arg!r} is not an http:// or https:// URL", param_hint="--rssi"
        )
    elif kind == "node":
        from urllib.parse import urlsplit

        try:
            port = urlsplit(arg.partition("#")[0]).port
        except ValueError:
            port = -1
        if port is not None and not 0 < port < 65536:
            raise typer.BadParameter(
                f"node: {arg!r} has an invalid port (1-65535)", param_hint="--rssi"
            )
    return kind, arg


def _check_rssi(ctx: typer.Context, param: typer.CallbackParam, value: str) -> str:
    if ctx.resilient_parsing:
        return value
    parse_rssi(value)
    return value


def _check_log(ctx: typer.Context, param: typer.CallbackParam, value: Path | None):
    if value is None or ctx.resilient_parsing:
        return value
    return output_file(value, "--log", (".csv",))


def follow(
    ctx: typer.Context,
    rssi: Annotated[
        str,
        typer.Option(
            callback=_check_rssi,
            help="RSSI source: sim (the simulated world), replay:FILE (a CSV log), "
            "xbee:PORT (an XBee 802.15.4 module), ble:ADDRESS (BLE advertisements), "
            "node:URL (a sensor node's service).",
        ),
    ] = "sim",
    policy: Annotated[
        str | None,
        typer.Option(
            help="The follower (default: the preset's, Hot-Cold); hotcold policies list "
            "names them all."
        ),
    ] = None,
    policy_module: PolicyModuleOption = None,
    policy_option: PolicyOptionOption = None,
    drive: Annotated[
        DriveKind, typer.Option(help="Drive and range sensors: sim, or ev3 (a LEGO EV3).")
    ] = DriveKind.sim,
    preset: Annotated[
        Preset,
        typer.Option(
            help="Controller and robot settings: paper (Algorithm 1), reference (the "
            "published simulator's logic), prototype (the authors' robot program)."
        ),
    ] = Preset.paper,
    sws: Annotated[
        int | None, typer.Option(min=1, max=1000, help="Samples window size (default: preset).")
    ] = None,
    phi: Annotated[
        float | None,
        typer.Option(
            callback=finite_float(0, 360, lo_open=True, hi_open=True),
            help="Rotation angle φ [degrees], in (0, 360) (default: preset).",
        ),
    ] = None,
    estimator: Annotated[
        Estimator | None, typer.Option(help="Window estimator (default: preset).")
    ] = None,
    halt_dbm: Annotated[
        float | None,
        typer.Option(
            callback=finite_float(-150, 20),
            help="Halt (stopping) threshold [dBm], in [-150, 20] (default: preset; paper: "
            "the RSS at 3 m).",
        ),
    ] = None,
    memory: Annotated[
        int | None,
        typer.Option(min=2, max=100, help="prototype: window values M analysed together."),
    ] = None,
    sliding: Annotated[
        bool | None,
        typer.Option("--sliding/--no-sliding", help="prototype: sliding sample window."),
    ] = None,
    speed: Annotated[
        float | None,
        typer.Option(
            callback=finite_float(0, 200, lo_open=True),
            help="Forward speed [km/h], in (0, 200] (default: preset).",
        ),
    ] = None,
    duration: Annotated[
        float,
        typer.Option(
            callback=finite_float(0, 1e7),
            help="Run for this many seconds (0-10000000); 0: until Ctrl-C or the source ends.",
        ),
    ] = 60.0,
    log: Annotated[
        Path | None,
        typer.Option(callback=_check_log, help="CSV log of every reading and decision."),
    ] = None,
    seed: Annotated[int, typer.Option(min=0, help="sim: the simulated world's seed.")] = 1,
    sigma: Annotated[
        float | None,
        typer.Option(callback=finite_float(0, 50), help="sim: shadowing σ [dB] (default: preset)."),
    ] = None,
    realtime: Annotated[
        float | None,
        typer.Option(
            callback=finite_float(0, 1e6, lo_open=True),
            help="sim: run at this multiple of real time (default: as fast as possible).",
        ),
    ] = None,
    stale_periods: Annotated[
        int,
        typer.Option(min=1, max=1_000_000, help="Stop after this many periods without a reading."),
    ] = 10,
    baud: Annotated[int, typer.Option(min=1, help="xbee: serial baud rate.")] = 9600,
    token_file: Annotated[
        Path | None,
        typer.Option(
            help="node: a file holding the access token (default: the file named by "
            "$HOTCOLD_NODE_TOKEN_FILE, or the token in $HOTCOLD_NODE_TOKEN; never on the "
            "command line, where other users can read it).",
        ),
    ] = None,
    tls_ca: Annotated[
        Path | None,
        typer.Option(
            "--tls-ca",
            help="node: the deployment's CA certificate, to verify an https:// node "
            "(hotcold keys tls; default: the system's CAs).",
        ),
    ] = None,
    config: Annotated[
        Path | None,
        typer.Option(
            exists=True,
            dir_okay=False,
            help="TOML/JSON file of configuration overrides on the preset (a world with "
            "walls, the robot's geometry, ...); options given on the command line win.",
        ),
    ] = None,
    quiet: Annotated[bool, typer.Option(help="No live status line.")] = False,
) -> None:
    """Follow the target: the robot runtime on a simulated or real radio and drive."""
    kind, arg = parse_rssi(rssi)
    if tls_ca is not None:
        if kind != "node":
            raise typer.BadParameter("only with --rssi node:URL", param_hint="--tls-ca")
        from hotcold.iot.tls import client_verify

        client_verify(tls_ca)  # a bad CA file is refused before the drive starts
    if kind == "sim" and drive is not DriveKind.sim:
        raise typer.BadParameter(
            "--rssi sim simulates the radio from the simulated robot's position: it needs "
            "--drive sim",
            param_hint="--drive",
        )
    load_modules(policy_module)
    overrides: dict[str, Any] = {"policy": {}, "robot": {}, "radio": {}}
    if policy is not None:
        overrides["policy"]["name"] = policy
    overrides["policy"].update(parse_policy_options(policy_option))
    for key, value in (
        ("sws", sws),
        ("phi_deg", phi),
        ("halt_dbm", halt_dbm),
        ("memory", memory),
        ("sliding", sliding),
    ):
        if value is not None:
            overrides["policy"][key] = value
    if estimator is not None:
        overrides["policy"]["estimator"] = estimator.value
    if speed is not None:
        overrides["robot"]["speed_kmh"] = speed
    if sigma is not None:
        overrides["radio"]["sigma_db"] = sigma

    from hotcold.errors import ConfigError, Interrupted
    from hotcold.sim.config import SimConfig, load_config

    try:
        if config is not None:
            cfg = load_config(config, preset=preset.value).with_(**overrides)
        else:
            cfg = SimConfig.preset(preset.value, **overrides)
    except (ConfigError, ValueError) as exc:
        raise typer.BadParameter(
            str(exc), param_hint="--config" if config is not None else None
        ) from exc
    summary, log_path, final = _run(
        cfg,
        kind,
        arg,
        drive,
        duration,
        log,
        seed,
        realtime,
        stale_periods,
        baud,
        (token_file, tls_ca),
        quiet,
    )
    _report(summary, log_path, final)
    if summary.stop_reason == "interrupted":
        raise Interrupted(
            "the drive was stopped" + (f"; the log is in {log_path}" if log_path else "")
        )
    if not (summary.ok or (kind == "replay" and summary.source_lost)):
        raise typer.Exit(EXIT_FAULT)


def _run(
    cfg,
    kind,
    arg,
    drive_kind,
    duration,
    log_path,
    seed,
    realtime,
    stale_periods,
    baud,
    node_opts,
    quiet,
):
    from hotcold.policies import Controller
    from hotcold.runtime.clock import MonotonicClock, SimClock
    from hotcold.runtime.log import ReadingLog
    from hotcold.runtime.loop import Follower, LoopConfig
    from hotcold.safety import pack_safety

    simulated = kind in ("sim", "replay") and drive_kind is DriveKind.sim
    clock = SimClock(realtime_factor=realtime) if simulated else MonotonicClock()
    world = None
    rangers = None
    parts: list[Any] = []
    try:
        if drive_kind is DriveKind.sim:
            from hotcold.runtime.adapters.sim import SimWorld

            world = SimWorld(cfg, seed, clock)
            drv = world.drive
            rangers = world.rangers()
        else:
            from hotcold.runtime.adapters.ev3 import Ev3Drive, Ev3Rangers, speed_warning

            drv = Ev3Drive()
            parts.append(drv)
            rangers = Ev3Rangers()
            # once the drive is there (a missing extra or motor is the one line to show)
            too_fast = speed_warning(cfg.robot.speed_kmh / 3.6)
            if too_fast:
                typer.echo(f"hotcold: warning: --speed: {too_fast}", err=True)
        source = _source(kind, arg, clock, world, cfg, baud, node_opts)
        parts.append(source)
        ctl = Controller(cfg.policy, cfg.radio.link_budget())
        heading = drv.pose().heading if drv.pose() is not None else 0.0
        ctl.reset(seed, heading)
        reading_log = ReadingLog(log_path) if log_path is not None else None
    except BaseException:
        for p in parts:
            _close_quietly(p)
        raise
    loop = Follower(
        ctl,
        source,
        drv,
        clock=clock,
        safety=pack_safety(cfg.robot.safety),
        rangers=rangers,
        odometry=drv,
        config=LoopConfig(
            period_s=cfg.cycle_s,
            speed_mps=cfg.robot.speed_kmh / 3.6,
            stale_periods=stale_periods,
        ),
        log=reading_log,
        truth=world.distance if kind == "sim" else None,
    )
    status = None if quiet else _StatusLine()
    if status is not None:
        loop.on_tick = status.update
    try:
        if status is not None:
            with status:
                loop.run(duration if duration > 0 else None)
        else:
            loop.run(duration if duration > 0 else None)
    except KeyboardInterrupt:
        pass  # the loop has stopped the drive; the summary says "interrupted"
    final = world.distance() if kind == "sim" else None
    if kind == "node" and not source.ever_connected:  # say why there were no readings
        why = getattr(source, "last_error", None) or "no answer"
        typer.echo(f"hotcold: warning: --rssi: node {arg} never answered ({why})", err=True)
    return loop.summary, log_path, final


def _close_quietly(part) -> None:
    with contextlib.suppress(Exception):  # closing after a failed start
        part.close()


def _source(kind, arg, clock, world, cfg, baud, node_opts):
    from hotcold.errors import HotColdError

    if kind == "sim":
        from hotcold.runtime.adapters.sim import SimRadio

        return SimRadio(world)
    if kind == "replay":
        from hotcold.runtime.adapters.replay import ReplaySource

        return ReplaySource(arg)
    if kind == "xbee":
        from hotcold.runtime.adapters.xbee import XBeeSource

        return XBeeSource(arg, clock=clock, baud_rate=baud)
    if kind == "ble":
        from hotcold.runtime.adapters.ble import BleSource

        return BleSource(arg, clock=clock, period_s=cfg.cycle_s)
    try:
        from hotcold.iot.rssi_source import NodeRssiSource
    except ImportError:
        raise HotColdError(
            "--rssi node:URL needs the IoT layer (hotcold.iot.rssi_source), which is not "
            "installed in this hotcold: pip install 'hotcold[iot]'"
        ) from None
    token_file, tls_ca = node_opts
    token = None
    if token_file is not None:
        from hotcold.iot.relay import read_token_file

        token = read_token_file(token_file)
    from hotcold.iot.tls import client_verify

    return NodeRssiSource.from_spec(f"node:{arg}", token, verify=client_verify(tls_ca))


class _StatusLine:
    """A live one-line status on stderr (rich)."""

    def __init__(self) -> None:
        from rich.console import Console
        from rich.live import Live

        self.console = Console(stderr=True)
        self.live = Live("", console=self.console, refresh_per_second=4, transient=True)

    def __enter__(self):
        self.live.__enter__()
        return self

    def __exit__(self, *exc):
        return self.live.__exit__(*exc)

    def update(self, st) -> None:
        def dbm(v):
            return "  —  " if v is None else f"{v:5.1f}"

        pair = " → ".join(f"{v:.1f}" for v in st.compared_dbm) or "—"
        dist = "" if st.distance_m is None else f"  d {st.distance_m:5.1f} m"
        s = st.summary
        text = (
            f"{st.time_s:6.1f} s  {dbm(st.rssi_dbm)} dBm  window {dbm(st.window_dbm)}  "
            f"{pair} {st.indication or ''}  {st.action}{dist}  turns {s.turns}  "
            f"lost {s.lost + s.missing}  bad {sum(s.rejected.values())}"
        )
        self.live.update(text)


def _report(s, log_path, final) -> None:
    rejected = sum(s.rejected.values())
    reasons = ", ".join(f"{k}: {v}" for k, v in sorted(s.rejected.items()))
    typer.echo(f"stopped: {s.stop_reason} after {s.duration_s:.1f} s ({plural(s.ticks, 'period')})")
    typer.echo(
        f"readings: {s.accepted} valid, {s.lost} lost, {plural(s.missing, 'period')} without one, "
        f"{rejected} rejected" + (f" ({reasons})" if reasons else "")
    )
    typer.echo(
        f"decisions: {plural(s.turns, 'turn')}, {s.halts} halted, "
        f"{plural(s.avoidances, 'avoidance')}"
    )
    if final is not None and math.isfinite(final):
        typer.echo(f"final distance to the target: {final:.2f} m")
    typer.echo(f"drive stopped: {'yes' if s.drive_stopped else 'NO (check the robot)'}")
    if log_path is not None:
        typer.echo(f"log: {log_path}")
