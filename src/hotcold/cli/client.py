"""`hotcold client`: the end-user system (discover services, watch a platform, export data).

The token comes from ``--token-file`` or ``$HOTCOLD_TOKEN``, never from the command line.
"""

from __future__ import annotations

import math
import os
import sys
from datetime import datetime
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from hotcold.cli.lists import plural

__all__ = ["app", "parse_time"]

app = typer.Typer(
    help="The end-user system: discover sensor-data services, watch a platform, export data.",
    no_args_is_help=True,
    rich_markup_mode=None,
)

BiospaceOpt = Annotated[
    str | None,
    typer.Option(
        "--biospace",
        help="The Biospace's URL (default: $HOTCOLD_BIOSPACE, else the first found by DNS-SD "
        "on loopback).",
    ),
]
TokenFileOpt = Annotated[
    Path | None,
    typer.Option(
        "--token-file", help="File whose first line is the token (default: $HOTCOLD_TOKEN)."
    ),
]
RealmOpt = Annotated[str, typer.Option(help="DNS-SD realm to look for a Biospace in.")]
TlsCaOpt = Annotated[
    Path | None,
    typer.Option(
        "--tls-ca",
        help="The deployment's CA certificate, to verify an https:// Biospace (hotcold keys "
        "tls; default: the system's CAs).",
    ),
]


class Format(StrEnum):
    csv = "csv"
    parquet = "parquet"


def _client(biospace: str | None, token_file: Path | None, realm: str, tls_ca: Path | None):
    from hotcold.iot.client import BiospaceClient, find_biospace, read_token
    from hotcold.iot.tls import client_verify

    verify = client_verify(tls_ca)
    token = read_token(token_file)
    return BiospaceClient(find_biospace(biospace, realm=realm), token, verify=verify)


def parse_time(text: str, option: str, now: float | None = None) -> float:
    """Epoch seconds from an ISO 8601 time, epoch seconds, or an age such as 90s, 10m, 2h, 1d."""
    import time

    text = text.strip()
    now = time.time() if now is None else now
    units = {"s": 1, "m": 60, "h": 3600, "d": 86400}
    try:
        if text and text[-1] in units and text[:-1].replace(".", "", 1).isdigit():
            return now - float(text[:-1]) * units[text[-1]]
        value = float(text)
        if math.isfinite(value):
            return value
    except ValueError:
        pass
    try:
        dt = datetime.fromisoformat(text)
    except ValueError:
        raise typer.BadParameter(
            f"{text!r} is not a time: give ISO 8601 (2026-12-14T20:15:00+00:00), epoch "
            "seconds, or an age such as 90s, 10m, 2h, 1d",
            param_hint=option,
        ) from None
    return dt.timestamp()


@app.command("discover", short_help="List the federation's sensor-data services.")
def discover(
    biospace: BiospaceOpt = None,
    token_file: TokenFileOpt = None,
    realm: RealmOpt = "hotcold",
    tls_ca: TlsCaOpt = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the services as JSON.")] = False,
) -> None:
    """List the sensor-data services of the federation, as seen from one Biospace."""
    import json

    with _client(biospace, token_file, realm, tls_ca) as c:
        services = c.services()
        if json_out:
            typer.echo(json.dumps(services, indent=2))
            return
        typer.echo(f"Biospace {c.health()['biospace']} at {c.url}: {len(services)} service(s)")
        for s in services:
            where = "here" if s.get("local") else f"via {s.get('biospace')}"
            state = "stale" if s.get("stale") else "live"
            things = ", ".join(t["id"] for t in s.get("things", [])) or "(no platform yet)"
            typer.echo(f"  {s['id']:<32} {state:<5} {where:<20} platforms: {things}")


def _line(obs: dict) -> str:
    r = obs.get("readings") or {}
    t = datetime.fromtimestamp(obs["time"]).strftime("%H:%M:%S.%f")[:-4]

    def f(key, digits):
        v = r.get(key)
        return "-" if v is None else f"{v:.{digits}f}"

    text = (
        f"{t}  {obs['thing']}  seq {obs['seq']:>6}  HR {f('heart_rate_bpm', 0):>3} bpm  "
        f"SpO2 {f('spo2_pct', 0):>3} %  T {f('body_temp_c', 1)} C  "
        f"BR {f('breathing_rate_bpm', 0):>2}/min  RSSI {obs.get('rssi_dbm', float('nan')):6.1f} dBm"
    )
    rb, tg = obs.get("robot"), obs.get("target")
    if rb and tg:
        text += f"  distance {math.hypot(rb['x'] - tg['x'], rb['y'] - tg['y']):5.1f} m"
    return text


@app.command("watch")
def watch(
    platform: Annotated[
        str, typer.Argument(metavar="PLATFORM", help="The sensor platform's id, e.g. P1.")
    ],
    biospace: BiospaceOpt = None,
    token_file: TokenFileOpt = None,
    realm: RealmOpt = "hotcold",
    tls_ca: TlsCaOpt = None,
    count: Annotated[
        int | None, typer.Option(min=1, help="Stop after this many observations.")
    ] = None,
    json_out: Annotated[bool, typer.Option("--json", help="One JSON object per line.")] = False,
) -> None:
    """Follow a platform's live vital signs (Ctrl-C to stop)."""
    import json

    with _client(biospace, token_file, realm, tls_ca) as c:
        service = c.find(platform)
        typer.echo(f"# {platform} via service {service['id']} at {c.url}", err=True)
        seen = 0
        for ev in c.stream(service["id"], platform):
            if ev.event == "status":
                state = "stale (node unreachable)" if ev.json().get("stale") else "live"
                typer.echo(f"# service {service['id']}: {state}", err=True)
            elif ev.event == "observation":
                obs = ev.json()
                typer.echo(json.dumps(obs) if json_out else _line(obs))
                sys.stdout.flush()
                seen += 1
                if count is not None and seen >= count:
                    return
            elif ev.event == "retired":
                typer.echo(f"# service {service['id']} was retired", err=True)
                return


@app.command("export", short_help="Export a platform's observations as a table.")
def export(
    platform: Annotated[
        str, typer.Argument(metavar="PLATFORM", help="The sensor platform's id, e.g. P1.")
    ],
    since: Annotated[
        str, typer.Option(help="Start: ISO 8601, epoch seconds, or an age (10m, 2h).")
    ] = "1h",
    until: Annotated[str | None, typer.Option(help="End (exclusive); default: now.")] = None,
    fmt: Annotated[Format, typer.Option("--format", help="Output format.")] = Format.csv,
    out: Annotated[
        Path | None, typer.Option(help="Output file (default for csv: standard output).")
    ] = None,
    biospace: BiospaceOpt = None,
    token_file: TokenFileOpt = None,
    realm: RealmOpt = "hotcold",
    tls_ca: TlsCaOpt = None,
) -> None:
    """Export a platform's observations as a tidy table (one row per observation)."""
    from hotcold.cli.options import output_file

    t0 = parse_time(since, "--since")
    t1 = parse_time(until, "--until") if until is not None else None
    if t1 is not None and t1 <= t0:
        raise typer.BadParameter("--until must be after --since", param_hint="--until")
    if fmt is Format.parquet and out is None:
        raise typer.BadParameter("parquet needs an output file", param_hint="--out")
    if out is not None:
        out = output_file(out, "--out", (f".{fmt.value}",))
    from hotcold.iot.client import COLUMNS, flatten

    with _client(biospace, token_file, realm, tls_ca) as c:
        service = c.find(platform)
        rows = [flatten(o) for o in c.observations(service["id"], platform, since=t0, until=t1)]
    import csv

    from hotcold.iot.files import atomic_output

    if out is None:  # csv to standard output
        w = csv.DictWriter(sys.stdout, fieldnames=list(COLUMNS))
        w.writeheader()
        w.writerows(rows)
    else:  # whole or not at all: a full disk is one line, and no partial file is left
        with atomic_output(out) as tmp:
            if fmt is Format.parquet:
                import pandas as pd

                pd.DataFrame(rows, columns=list(COLUMNS)).to_parquet(tmp, index=False)
            else:
                with open(tmp, "w", newline="", encoding="utf-8") as handle:
                    w = csv.DictWriter(handle, fieldnames=list(COLUMNS))
                    w.writeheader()
                    w.writerows(rows)
                    handle.flush()
                    os.fsync(handle.fileno())
    if out is not None:
        typer.echo(f"{plural(len(rows), 'observation')} of {platform} written to {out}", err=True)
