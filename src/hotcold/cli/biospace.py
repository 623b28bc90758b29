"""`hotcold biospace`: run a Biospace (hosts Biobots, federates, serves the dashboard)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from hotcold.iot.auth import DEFAULT_STREAMS_PER_TOKEN

__all__ = ["biospace", "parse_http"]


def parse_http(text: str, option: str = "--http") -> tuple[str, int]:
    """``HOST:PORT`` with HOST an IPv4 address; PORT 0 picks a free port."""
    import ipaddress

    host, sep, port = text.rpartition(":")
    try:
        ipaddress.IPv4Address(host)
        number = int(port)
    except ValueError:
        raise typer.BadParameter(
            f"{text!r} is not HOST:PORT with an IPv4 host (e.g. 127.0.0.1:8710)", param_hint=option
        ) from None
    if not sep or not 0 <= number < 65536:
        raise typer.BadParameter(f"{text!r}: port must be in 0..65535", param_hint=option)
    return host, number


def biospace(
    http: Annotated[
        str, typer.Option(help="Address to serve on, HOST:PORT (loopback by default).")
    ] = "127.0.0.1:8710",
    name: Annotated[
        str, typer.Option(help="This Biospace's name (unique in the realm).")
    ] = "biospace",
    tokens: Annotated[
        Path,
        typer.Option(
            help="Token database admitting clients (the node's database shares its tokens); "
            "created with an admin token, shown once, when it has none."
        ),
    ] = Path("biospace-tokens.db"),
    token_file: Annotated[
        Path | None,
        typer.Option(
            "--token-file",
            help="File holding the token shown to nodes and peers (default: $HOTCOLD_TOKEN).",
        ),
    ] = None,
    node: Annotated[
        list[str] | None, typer.Option("--node", help="A sensor node's URL (repeatable).")
    ] = None,
    peer: Annotated[
        list[str] | None, typer.Option("--peer", help="Another Biospace's URL (repeatable).")
    ] = None,
    discovery: Annotated[
        bool,
        typer.Option(help="Find nodes and Biospaces by DNS-SD on loopback; announce this one."),
    ] = True,
    realm: Annotated[
        str, typer.Option(help="DNS-SD realm (deployments on one network).")
    ] = "hotcold",
    deployment_key: Annotated[
        Path | None,
        typer.Option(
            help="The deployment's secret (hotcold keys deployment FILE): nodes and peers must "
            "prove they hold it before they are used; without it, discovered ones are refused."
        ),
    ] = None,
    tls_cert: Annotated[
        Path | None, typer.Option(help="Serve HTTPS with this PEM certificate (keys tls).")
    ] = None,
    tls_key: Annotated[Path | None, typer.Option(help="The certificate's key (PEM).")] = None,
    tls_ca: Annotated[
        Path | None,
        typer.Option(help="CA certificate that https nodes and peers are verified against."),
    ] = None,
    max_streams_per_token: Annotated[
        int,
        typer.Option(min=1, help="Open streams one token may hold at once (more: 429)."),
    ] = DEFAULT_STREAMS_PER_TOKEN,
) -> None:
    """Run a Biospace until Ctrl-C: a Biobot per sensor node, the service registry,
    federation with other Biospaces, and the web dashboard at http://HOST:PORT/."""
    host, port = parse_http(http)
    from hotcold.iot.auth import TokenStore
    from hotcold.iot.biospace import Biospace, BiospaceConfig, create_app
    from hotcold.iot.client import read_token
    from hotcold.iot.serving import ServerThread, bind
    from hotcold.iot.tls import client_verify, server_options
    from hotcold.iot.trust import load_deployment_key

    secret = None if deployment_key is None else load_deployment_key(deployment_key)
    token = read_token(token_file)
    if tokens.parent and not tokens.parent.exists():
        raise typer.BadParameter(f"{tokens.parent} does not exist", param_hint="--tokens")
    # everything is checked (peers, TLS files, the port) before the token database is made
    config = BiospaceConfig(
        name=name,
        tokens=tokens,
        token=token,
        nodes=tuple(node or ()),
        peers=tuple(peer or ()),
        discovery=discovery,
        announce=discovery,
        realm=realm,
        deployment_key=secret,
        tls_cert=tls_cert,
        tls_key=tls_key,
        tls_ca=tls_ca,
        max_streams_per_token=max_streams_per_token,
    )
    tls = server_options(tls_cert, tls_key)
    client_verify(tls_ca)
    sock = bind(host, port)  # a busy port: refused before the token database is made
    store = TokenStore(tokens)
    first = store.ensure_admin()
    store.close()
    if first is not None:
        typer.echo(f"{tokens}: new token database; admin token (shown once): {first}", err=True)
    if discovery and secret is None:
        typer.echo("hotcold: note: no --deployment-key: nodes and Biospaces found by DNS-SD "
                   "are refused (named ones are trusted)", err=True)  # fmt: skip
    space = Biospace(config)
    server = ServerThread(create_app(space), on_stop=space.close_streams, tls=tls, sock=sock)
    space.serve_at(server.url, server.port)
    try:
        server.start()
        typer.echo(f"Biospace {name} serving on {server.url} (dashboard: {server.url}/)", err=True)
        while server.alive:
            time.sleep(0.2)
    finally:
        server.stop()
