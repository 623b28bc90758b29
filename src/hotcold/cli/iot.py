"""The IoT commands: ``platform``, ``node``, ``keys``, ``tokens`` (hotcold.iot is imported
inside each command, so ``hotcold --help`` stays light)."""

from __future__ import annotations

import ipaddress
from pathlib import Path
from typing import Annotated

import typer

from hotcold.cli.lists import plural
from hotcold.iot.auth import DEFAULT_STREAMS_PER_TOKEN
from hotcold.iot.udpstats import UDP_RCVBUF

__all__ = ["keys_app", "node", "platform", "tokens_app"]


def parse_address(text: str, option: str) -> tuple[str, int]:
    """``HOST:PORT`` (IPv4 or bracketed IPv6) -> (host, port); a bad one names the option."""
    host, sep, port = text.rpartition(":")
    host = host.strip("[]")
    try:
        ipaddress.ip_address(host)
        port_n = int(port)
        if not sep or not 0 <= port_n <= 65535:
            raise ValueError
    except ValueError:
        raise typer.BadParameter(
            f"{text!r} is not IP:PORT (e.g. 127.0.0.1:9000, port 0-65535)", param_hint=option
        ) from None
    return host, port_n


def _warn_if_exposed(host: str, what: str) -> None:
    if not ipaddress.ip_address(host).is_loopback:
        typer.echo(f"hotcold: note: {what} listens on {host}, beyond this machine", err=True)


def platform(
    platform_id: Annotated[str, typer.Option("--id", help="Platform id (in the key file).")],
    key_file: Annotated[Path, typer.Option(help="Key file holding this platform's key.")],
    to: Annotated[str, typer.Option(help="Node's UDP address IP:PORT.")] = "127.0.0.1:9000",
    events: Annotated[
        str | None,
        typer.Option(
            help="Scripted events NAME@SECONDS,... (fall, desaturation, lie_down, stand_up)."
        ),
    ] = None,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the vitals generator.")] = 0,
    interval: Annotated[
        float, typer.Option(min=0.01, max=60.0, help="Broadcast period [s].")
    ] = 0.5,
    count: Annotated[
        int | None, typer.Option(min=1, help="Stop after this many packets (default: never).")
    ] = None,
    duration: Annotated[
        float | None, typer.Option(min=0.0, help="Stop after this many seconds.")
    ] = None,
    bind: Annotated[
        str | None,
        typer.Option(help="Local IP to send from (default: loopback for a loopback --to)."),
    ] = None,
) -> None:
    """The sensor platform: broadcast generated e-health readings to a node every 0.5 s."""
    import threading

    from hotcold.iot.errors import KeyFileError
    from hotcold.iot.keys import load_keys
    from hotcold.iot.platform import SensorPlatform, run_platform
    from hotcold.iot.vitals import parse_events

    dest = parse_address(to, "--to")
    if bind is not None:
        try:
            ipaddress.ip_address(bind)
        except ValueError:
            msg = f"{bind!r} is not an IP address"
            raise typer.BadParameter(msg, param_hint="--bind") from None
    keys = load_keys(key_file)
    if platform_id not in keys:
        raise KeyFileError(f"key file {key_file} has no key for platform {platform_id!r}")
    sensor = SensorPlatform(platform_id, keys[platform_id], seed=seed, events=parse_events(events))
    stop = threading.Event()
    typer.echo(f"platform {platform_id}: broadcasting to {dest[0]}:{dest[1]} every {interval} s")
    sent = run_platform(sensor, dest, interval_s=interval, count=count, duration_s=duration,
                        stop=stop, bind=bind)  # fmt: skip
    typer.echo(f"platform {platform_id}: sent {plural(sent, 'packet')}")


def node(
    listen_udp: Annotated[str, typer.Option(help="UDP address for packets, IP:PORT.")] = (
        "127.0.0.1:9000"
    ),
    http: Annotated[str, typer.Option(help="REST address, IP:PORT.")] = "127.0.0.1:8080",
    db: Annotated[Path, typer.Option(help="SQLite database (created on first start).")] = Path(
        "node.db"
    ),
    keys: Annotated[Path, typer.Option(help="Key file of the accepted platforms.")] = Path(
        "keys.json"
    ),
    node_id: Annotated[str, typer.Option(help="This node's name.")] = "node",
    relay: Annotated[
        str | None, typer.Option(help="Forward everything to this upstream node's base URL.")
    ] = None,
    relay_token_file: Annotated[
        Path | None,
        typer.Option(
            help="File with a token of the upstream: scope relay (scope ingest: what this "
            "node forwards arrives as relayed-unverified)."
        ),
    ] = None,
    admin_token_file: Annotated[
        Path | None,
        typer.Option(
            help="On first start write the admin token here (mode 0600) instead of printing it."
        ),
    ] = None,
    synchronous: Annotated[
        str, typer.Option(help="SQLite synchronous: FULL (power-cut safe) or NORMAL.")
    ] = "FULL",
    announce: Annotated[
        bool, typer.Option(help="Announce the REST API by DNS-SD on loopback (for Biospaces).")
    ] = True,
    realm: Annotated[str, typer.Option(help="DNS-SD realm of the announcement.")] = "hotcold",
    deployment_key: Annotated[
        Path | None,
        typer.Option(help="The deployment's secret, to prove to Biospaces (keys deployment)."),
    ] = None,
    tls_cert: Annotated[
        Path | None, typer.Option(help="Serve HTTPS with this PEM certificate (keys tls).")
    ] = None,
    tls_key: Annotated[Path | None, typer.Option(help="The certificate's key (PEM).")] = None,
    tls_ca: Annotated[
        Path | None,
        typer.Option(help="CA certificate an https --relay is verified against (keys tls)."),
    ] = None,
    relay_verified_only: Annotated[
        bool,
        typer.Option(help="Relay only what a node verified (not relayed-unverified posts)."),
    ] = False,
    max_streams_per_token: Annotated[
        int,
        typer.Option(min=1, help="Open streams one token may hold at once (more: 429)."),
    ] = DEFAULT_STREAMS_PER_TOKEN,
    udp_rcvbuf: Annotated[
        int,
        typer.Option(
            min=1024, max=1 << 30, help="UDP receive buffer to ask the kernel for [bytes]."
        ),
    ] = UDP_RCVBUF,
) -> None:
    """The sensor node: receive packets, store them, serve REST and a live SSE stream."""
    import asyncio
    import signal

    from hotcold.errors import ConfigError
    from hotcold.iot.keys import load_keys
    from hotcold.iot.node import NodeConfig, serve
    from hotcold.iot.relay import RelayConfig, read_token_file
    from hotcold.iot.tls import client_verify, server_options
    from hotcold.iot.trust import load_deployment_key

    secret = None if deployment_key is None else load_deployment_key(deployment_key)
    server_options(tls_cert, tls_key)  # bad TLS files: refused before anything is written
    if tls_ca is not None and relay is None:
        raise typer.BadParameter("only with --relay", param_hint="--tls-ca")
    verify = client_verify(tls_ca)
    udp_host, udp_port = parse_address(listen_udp, "--listen-udp")
    http_host, http_port = parse_address(http, "--http")
    if synchronous not in ("FULL", "NORMAL"):
        raise typer.BadParameter("must be FULL or NORMAL", param_hint="--synchronous")
    if (relay is None) != (relay_token_file is None):
        raise ConfigError("--relay and --relay-token-file go together")
    relays = []
    if relay is not None:
        if not relay.startswith(("http://", "https://")):
            raise typer.BadParameter("must be an http(s):// URL", param_hint="--relay")
        relays.append(RelayConfig(relay, read_token_file(relay_token_file), verify=verify,
                                  verified_only=relay_verified_only))  # fmt: skip
    _warn_if_exposed(udp_host, "the UDP receiver")
    _warn_if_exposed(http_host, "the REST API")
    config = NodeConfig(
        db=db, keys=load_keys(keys), node_id=node_id, udp_host=udp_host, udp_port=udp_port,
        http_host=http_host, http_port=http_port, synchronous=synchronous, relays=relays,
        announce=announce, realm=realm, deployment_key=secret, tls_cert=tls_cert,
        tls_key=tls_key, max_streams_per_token=max_streams_per_token, udp_rcvbuf=udp_rcvbuf,
    )  # fmt: skip

    new_db = not db.exists()  # made by this run (removed if its admin token cannot be saved)

    async def main() -> None:
        loop = asyncio.get_running_loop()
        started = loop.create_future()
        stop = asyncio.Event()
        loop.add_signal_handler(signal.SIGTERM, stop.set)  # a clean stop, as on Ctrl-C
        task = asyncio.ensure_future(serve(config, started=started, stop=stop))
        await asyncio.wait({started, task}, return_when=asyncio.FIRST_COMPLETED)
        if task.done():
            task.result()
        bound = started.result()
        if bound.admin_token is not None:
            if admin_token_file is not None:
                from hotcold.iot.files import SQLITE_SIDE_FILES, remove_quietly, write_private

                try:
                    write_private(admin_token_file, bound.admin_token + "\n", exclusive=True)
                except BaseException:  # e.g. a full disk: no admin token that nobody knows
                    stop.set()
                    await asyncio.gather(task, return_exceptions=True)
                    if new_db:
                        remove_quietly(db, *(f"{db}{s}" for s in SQLITE_SIDE_FILES))
                    raise
                typer.echo(f"admin token written to {admin_token_file}")
            else:
                typer.echo(f"admin token (shown once, keep it): {bound.admin_token}")
        u, h = bound.udp_address, bound.http_address
        scheme = bound.scheme
        typer.echo(f"node {node_id}: packets on udp {u[0]}:{u[1]}, REST on {scheme}://{h[0]}:{h[1]}",
                   )  # fmt: skip
        await task

    asyncio.run(main())


keys_app = typer.Typer(help="Platform keys (HMAC) in a key file.", no_args_is_help=True)


@keys_app.command("add", short_help="Add a platform with a fresh random key.")
def keys_add(
    key_file: Annotated[
        Path, typer.Argument(metavar="KEY_FILE", help="Key file (created, mode 0600).")
    ],
    platform_id: Annotated[str, typer.Argument(metavar="PLATFORM_ID", help="Platform id.")],
) -> None:
    """Add a platform with a fresh random key (copy the file to the platform and the node)."""
    from hotcold.iot.keys import add_platform

    add_platform(key_file, platform_id)
    typer.echo(f"added platform {platform_id} to {key_file}")


@keys_app.command("deployment", short_help="Create a deployment's secret (for discovery).")
def keys_deployment(
    key_file: Annotated[
        Path, typer.Argument(metavar="KEY_FILE", help="File to create (mode 0600).")
    ],
) -> None:
    """Create the secret that a deployment's nodes and Biospaces prove they hold before a
    Biospace uses what it discovers (copy it to each; --deployment-key FILE)."""
    from hotcold.iot.trust import create_deployment_key

    create_deployment_key(key_file)
    typer.echo(f"deployment key written to {key_file}")


@keys_app.command("tls", short_help="Create a deployment CA and TLS certificates.")
def keys_tls(
    out: Annotated[Path, typer.Option(help="Directory to write into (created).")],
    name: Annotated[
        list[str],
        typer.Option(
            help="A service to certify, NAME or NAME=HOST,HOST (repeatable); each certificate "
            "is for NAME, localhost, 127.0.0.1 and the HOSTs (DNS names or IP addresses)."
        ),
    ],
) -> None:
    """Create OUT/ca.crt (give it to clients: --tls-ca), OUT/ca.key (keep it offline) and
    OUT/NAME.crt, OUT/NAME.key per name (--tls-cert, --tls-key). Keys are 0600; nothing is
    overwritten."""
    from hotcold.iot.tls import make_deployment

    for path in make_deployment(out, name):
        typer.echo(f"wrote {path}")


tokens_app = typer.Typer(help="Bearer tokens of a node (its --db).", no_args_is_help=True)


@tokens_app.command("create")
def tokens_create(
    name: Annotated[str, typer.Argument(metavar="NAME", help="Who the token is for.")],
    db: Annotated[Path, typer.Option(help="The node's database.")] = Path("node.db"),
    scope: Annotated[
        list[str] | None,
        typer.Option(
            help="read, ingest, relay (a relaying node: ingest, and its verified_by is kept) "
            "or admin (repeatable)."
        ),
    ] = None,
    thing: Annotated[
        list[str] | None,
        typer.Option(
            help="A platform an ingest or relay token may write (repeatable; required for "
            "one; '*' for any)."
        ),
    ] = None,
    expires: Annotated[
        str | None,
        typer.Option(help="Expire after this long: 90s, 10m, 12h, 30d (default: never)."),
    ] = None,
) -> None:
    """Create a token and print it once (only its hash is stored)."""
    import time

    from hotcold.iot.auth import TokenStore, check_token

    until = None if expires is None else time.time() + parse_duration(expires, "--expires")
    scopes, things = tuple(scope or ["read"]), thing or None
    check_token(name, scopes, things, until)  # a bad request: refused before --db is opened
    token = TokenStore(db).create(name, scopes, things=things, expires=until)
    typer.echo(token)


def parse_duration(text: str, option: str) -> float:
    """``90s``, ``10m``, ``12h``, ``30d`` (or plain seconds) -> seconds (> 0)."""
    units = {"s": 1, "m": 60, "h": 3600, "d": 86400}
    number, unit = (text[:-1], text[-1]) if text[-1:] in units else (text, "s")
    try:
        seconds = float(number) * units[unit]
        if not 0 < seconds < 1e10:
            raise ValueError
    except ValueError:
        raise typer.BadParameter(
            f"{text!r} is not a duration such as 90s, 10m, 12h, 30d", param_hint=option
        ) from None
    return seconds


@tokens_app.command("list")
def tokens_list(
    db: Annotated[Path, typer.Option(help="The node's database.")] = Path("node.db"),
) -> None:
    """List tokens (names, scopes, state; never the tokens)."""
    import time

    from hotcold.iot.auth import WRITE_SCOPES, TokenStore

    for t in TokenStore(db).list():
        writes = set(WRITE_SCOPES) & set(t.scopes)
        things = "" if not writes else "\tthings=" + ",".join(t.things or ["*"])
        expires = (
            ""
            if t.expires is None
            else "\texpires=" + time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t.expires))
        )
        typer.echo(f"{t.name}\t{','.join(t.scopes)}\t{t.state()}{things}{expires}")


@tokens_app.command("revoke", short_help="Revoke a token at once.")
def tokens_revoke(
    name: Annotated[str, typer.Argument(metavar="NAME", help="The token's name.")],
    db: Annotated[Path, typer.Option(help="The node's database.")] = Path("node.db"),
) -> None:
    """Revoke a token at once (streams using it end within 5 s, on nodes and Biospaces)."""
    from hotcold.errors import ConfigError
    from hotcold.iot.auth import TokenStore

    if not TokenStore(db).revoke(name):
        raise ConfigError(f"no live token named {name!r}")
    typer.echo(f"revoked {name}")
