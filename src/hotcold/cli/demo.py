"""`hotcold demo`: the whole system on loopback (person, platform, robot, node, Biospace,
dashboard) in real time."""

from __future__ import annotations

from typing import Annotated

import typer

from hotcold.cli.options import finite_float

__all__ = ["demo"]


def demo(
    duration: Annotated[
        float | None,
        typer.Option(
            callback=finite_float(0, 86400, lo_open=True),
            help="Run this many seconds, in (0, 86400], then stop (default: until Ctrl-C).",
        ),
    ] = None,
    scenario: Annotated[
        int, typer.Option(min=1, max=3, help="Testbed scenario: 1 static, 2 line, 3 zigzag.")
    ] = 3,
    http: Annotated[
        str, typer.Option(help="Where the Biospace and its dashboard listen, HOST:PORT.")
    ] = "127.0.0.1:8710",
    seed: Annotated[int, typer.Option(min=0, help="Seed of the vitals and the radio.")] = 1,
    events: Annotated[
        str,
        typer.Option(
            help="Vital-sign events NAME@SECONDS, comma-separated (fall, desaturation, "
            "lie_down, stand_up); 'none' for none."
        ),
    ] = "desaturation@20",
    discovery: Annotated[
        bool, typer.Option(help="The Biospace finds the node by DNS-SD on loopback.")
    ] = True,
) -> None:
    """Start the whole system on loopback: a person walking a testbed scenario with a sensor
    platform, the robot following with Hot-Cold on the RSSI its sensor node measures, the
    node, a Biospace with its Biobot, and the web dashboard. Prints the dashboard's URL and a
    token; Ctrl-C (or --duration) shuts everything down."""
    from hotcold.cli.biospace import parse_http

    host, port = parse_http(http)
    if port:  # a busy port is refused at once, before anything starts (and is printed)
        from hotcold.iot.serving import bind

        bind(host, port).close()
    typer.echo("starting: sensor node, Biospace, robot (the first start compiles for a while)")
    from hotcold.iot.demo import Demo

    d = Demo(
        scenario,
        seed=seed,
        http=(host, port),
        events=None if events.strip().lower() == "none" else events,
        discovery=discovery,
        say=typer.echo,
    )
    try:
        d.start()
        sc = d.scenario
        typer.echo(f"scenario {sc.number} ({sc.name}) in the 35 m x 40 m hall")
        typer.echo(f"dashboard: {d.url}")
        typer.echo(f"token (read-only, for this run): {d.token}")
        typer.echo("client:    HOTCOLD_TOKEN=<token> hotcold client watch P1 "
                   f"--biospace {d.server.url}")  # fmt: skip
        d.run(duration)
    finally:
        d.stop()
    typer.echo("demo stopped")
