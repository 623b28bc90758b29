"""The global network's parts on their own: service registry, SSE format, DNS-SD on loopback,
the end-user command line's input checks."""

from __future__ import annotations

import os
import secrets
import socket
import subprocess
import sys
import threading
from pathlib import Path

import pytest

pytest.importorskip("zeroconf")

from hotcold.errors import ConfigError, HotColdError  # noqa: E402
from hotcold.iot import sse  # noqa: E402
from hotcold.iot.discovery import (  # noqa: E402
    BIOSPACE_SERVICE,
    NODE_SERVICE,
    Announcement,
    Browser,
    StaticPeers,
    check_name,
)
from hotcold.iot.services import DuplicateService, ServiceRegistry, UnknownService  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def test_the_registry_refuses_duplicates_and_tells_listeners_every_change_in_order():
    reg = ServiceRegistry()
    seen = []
    reg.add_listener(lambda change, s: seen.append((change, s["id"], s.get("stale"))))
    reg.register({"id": "a", "stale": False})
    with pytest.raises(DuplicateService):
        reg.register({"id": "a", "stale": True})
    reg.update({"id": "a", "stale": False})  # no change: no event
    reg.update({"id": "a", "stale": True})
    reg.register({"id": "b"})
    assert reg.unregister("a")["stale"] is True
    with pytest.raises(UnknownService):
        reg.unregister("a")
    with pytest.raises(UnknownService):
        reg.update({"id": "zz"})
    assert [s["id"] for s in reg.services()] == ["b"] and "b" in reg and "a" not in reg
    assert seen == [
        ("added", "a", False),
        ("updated", "a", True),
        ("added", "b", None),
        ("removed", "a", True),
    ]
    assert issubclass(DuplicateService, HotColdError) and issubclass(UnknownService, HotColdError)


def test_sse_encode_and_parse_are_inverse_and_follow_the_format():
    frames = sse.encode("observation", {"id": 7, "x": [1, 2]}, 7) + sse.COMMENT
    frames += sse.encode("status", {"stale": True})
    assert frames.startswith(b"event: observation\nid: 7\ndata: {")
    lines = frames.decode().splitlines(keepends=True)
    events = list(sse.parse_lines(lines))
    assert [(e.event, e.id, e.json()) for e in events] == [
        ("observation", "7", {"id": 7, "x": [1, 2]}),
        ("status", "7", {"stale": True}),  # the last id carries over (as in EventSource)
    ]
    # a multi-line data field and a field without the space
    assert [e.data for e in sse.parse_lines(["data:a\n", "data: b\n", "\n"])] == ["a\nb"]


def test_names_and_urls_are_checked():
    assert check_name("name", "node-1.a_b") == "node-1.a_b"
    for bad in ("", "-x", "a b", "x" * 64, "é"):
        with pytest.raises(ConfigError, match="name"):
            check_name("name", bad)
    assert [p.url for p in StaticPeers(BIOSPACE_SERVICE, ["http://127.0.0.1:1/"]).peers()] == [
        "http://127.0.0.1:1"
    ]
    for bad in ("127.0.0.1:80", "ftp://x", "http://", "http://h:99999"):
        with pytest.raises(ConfigError, match="peer URL"):
            StaticPeers(BIOSPACE_SERVICE, [bad])
    with pytest.raises(ConfigError, match="interfaces"):
        Browser([NODE_SERVICE], print, print, interfaces=["eth0"])


def test_dns_sd_on_loopback_finds_its_own_realm_only_and_hears_the_goodbye():
    realm, other = "t" + secrets.token_hex(5), "u" + secrets.token_hex(5)
    added, removed = [], []
    got, gone = threading.Event(), threading.Event()

    def on_added(peer):
        added.append(peer)
        got.set()

    def on_removed(peer):
        removed.append(peer)
        gone.set()

    with Browser([NODE_SERVICE], on_added, on_removed, realm=realm) as browser:
        stranger = Announcement(NODE_SERVICE, "n-other", 4321, realm=other)
        mine = Announcement(NODE_SERVICE, "n-mine", 1234, realm=realm, path="/api")
        try:
            assert got.wait(10)
        finally:
            mine.close()
            stranger.close()
        assert gone.wait(10)
        assert [(p.name, p.url) for p in added] == [("n-mine", "http://127.0.0.1:1234/api")]
        assert removed == added and browser.peers() == []
        # every socket that sends is bound to loopback and sends multicast out of loopback
        # (the one that only listens may be bound to 0.0.0.0:5353: it sends nothing)
        senders = browser._zc.engine.senders
        assert senders
        for s in senders:
            sock = s.transport.get_extra_info("socket")
            assert s.transport.get_extra_info("sockname")[0] == "127.0.0.1"
            out_if = sock.getsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, 4)
            assert socket.inet_ntoa(out_if) == "127.0.0.1"


def _cli(*args, env=None):
    return subprocess.run(
        [sys.executable, "-m", "hotcold", *args],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "PYTHONPATH": str(ROOT / "src"), **(env or {})},
    )


def test_the_commands_refuse_bad_input_with_one_line(tmp_path):
    no_token = {"HOTCOLD_TOKEN": ""}
    out = _cli("client", "discover", "--biospace", "http://127.0.0.1:9", env=no_token)
    assert out.returncode == 2 and "no token: pass --token-file" in out.stderr
    out = _cli("client", "discover", "--token-file", str(tmp_path / "missing"))
    assert out.returncode == 2 and "--token-file" in out.stderr and "No such file" in out.stderr
    tok = {"HOTCOLD_TOKEN": "hct_" + "x" * 43}
    out = _cli("client", "discover", "--biospace", "http://127.0.0.1:9", env=tok)
    assert out.returncode == 2 and "does not answer" in out.stderr
    out = _cli("client", "export", "P1", "--since", "yesterday-ish", env=tok)
    assert out.returncode == 2 and "--since" in out.stderr and "ISO 8601" in out.stderr
    out = _cli("client", "export", "P1", "--format", "parquet", env=tok)
    assert out.returncode == 2 and "--out" in out.stderr
    out = _cli("biospace", "--http", "localhost:80", env=tok)
    assert out.returncode == 2 and "--http" in out.stderr
    out = _cli("demo", "--scenario", "4")
    assert out.returncode == 2 and "--scenario" in out.stderr
    for o in (out,):
        assert "Traceback" not in o.stderr


def test_times_for_export():
    import typer

    from hotcold.cli.client import parse_time

    now = 1_800_000_000.0
    assert parse_time("90s", "--since", now) == now - 90
    assert parse_time("2h", "--since", now) == now - 7200
    assert parse_time("1700000000.5", "--since", now) == 1700000000.5
    assert parse_time("2026-12-14T20:00:00+00:00", "--since", now) == 1797278400.0
    with pytest.raises(typer.BadParameter):
        parse_time("nan", "--since", now)


def test_hotcold_demo_serves_the_system_and_stops_cleanly_on_ctrl_c():
    """The whole system from the command line: the printed URL and token work, a live
    observation with both positions comes through the Biobot, and SIGINT (Ctrl-C) ends
    everything with status 130 and frees the port."""
    import re
    import signal
    import time

    from hotcold.iot.client import BiospaceClient

    proc = subprocess.Popen(
        [sys.executable, "-m", "hotcold", "demo", "--http", "127.0.0.1:0", "--scenario", "2"],
        env={**os.environ, "PYTHONPATH": str(ROOT / "src")},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        lines = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not any(x.startswith("token") for x in lines):
            lines.append(proc.stdout.readline())
        text = "".join(lines)
        url = re.search(r"dashboard: (http://127\.0\.0\.1:\d+)/", text).group(1)
        token = re.search(r"token \(read-only, for this run\): (hct_\S+)", text).group(1)
        client = BiospaceClient(url, token)
        sid = None
        deadline = time.monotonic() + 20
        while sid is None and time.monotonic() < deadline:
            sid = next((s["id"] for s in client.services() if s["things"]), None)
            time.sleep(0.2)
        assert sid == "robot-node@biospace"
        ev = next(e for e in client.stream(sid, "P1", reconnect=False) if e.event == "observation")
        obs = ev.json()
        assert obs["robot"] is not None and obs["target"] is not None
        assert -150 < obs["rssi_dbm"] < 20
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=15)
        assert proc.returncode == 130, rest
        assert "interrupted" in rest and "Traceback" not in rest
        port = int(url.rsplit(":", 1)[1])
        with socket.socket() as s:  # nothing listens there any more
            assert s.connect_ex(("127.0.0.1", port)) != 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
