"""Revocation and expiry everywhere (issue 18, item 3): a revoked or expired token ends every
open stream it holds, on the node, on the Biospace and through a federated Biospace, within
5 s, over real HTTP on loopback. The heartbeats are set far beyond 5 s, so that only the
token check can end a stream in time."""

from __future__ import annotations

import secrets
import threading
import time

import httpx
import pytest

from hotcold.iot.auth import TokenStore
from hotcold.iot.node import NodeConfig, start_node
from iot_helpers import KEY1, KEYS, Sender, auth, wait_until

pytest.importorskip("zeroconf")

BOUND_S = 5.0  # the documented bound


class Stream:
    """Reads an SSE response in a thread (bounded: 60 s); ``opened`` is set on its first
    line, ``ended`` when the server ends it (``ended_at`` on the monotonic clock)."""

    def __init__(self, url: str, token: str) -> None:
        self.opened, self.ended = threading.Event(), threading.Event()
        self.ended_at: float | None = None
        self.status: int | None = None
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._run, args=(url, token), daemon=True)
        self._thread.start()
        assert self.opened.wait(15), "the stream did not open"
        assert self.status == 200, self.status

    def _run(self, url: str, token: str) -> None:
        deadline = time.monotonic() + 60
        try:
            with httpx.stream("GET", url, headers=auth(token), timeout=60) as r:
                self.status = r.status_code
                for line in r.iter_lines():
                    self.lines.append(line)
                    self.opened.set()
                    if time.monotonic() > deadline:
                        return
        except httpx.HTTPError as exc:
            self.lines.append(repr(exc))
        finally:
            self.ended_at = time.monotonic()
            self.ended.set()
            self.opened.set()

    def ends_within(self, start: float, bound_s: float) -> float:
        assert self.ended.wait(bound_s + 5), f"the stream still runs {bound_s + 5:g} s later"
        took = self.ended_at - start
        assert took < bound_s, f"the stream ended {took:.1f} s after, not within {bound_s} s"
        return took


def revoke_by_command(db, name: str, capsys) -> float:
    from hotcold.cli import run

    assert run(["tokens", "revoke", name, "--db", str(db)]) == 0
    capsys.readouterr()
    return time.monotonic()


def test_a_revoked_token_ends_its_node_streams_within_5_s(tmp_path, capsys) -> None:
    db = tmp_path / "n.db"
    with start_node(NodeConfig(db=db, keys=KEYS, heartbeat_s=60)) as n:
        reader = n.node.tokens.create("reader", ["read"])
        other = n.node.tokens.create("other", ["read"])
        streams = [Stream(n.url + "/v1/stream", reader) for _ in range(2)]
        kept = Stream(n.url + "/v1/stream", other)
        t0 = revoke_by_command(db, "reader", capsys)  # from another connection, as the CLI
        for s in streams:
            s.ends_within(t0, BOUND_S)
        assert not kept.ended.is_set()  # a live token's stream goes on
        Sender("P1", KEY1, n.udp_address, seq=int(time.time() * 1000)).send(1)
        wait_until(lambda: any(line.startswith("id:") for line in kept.lines), 10,
                   "the live token's stream to deliver")  # fmt: skip


def test_an_expired_token_ends_its_streams_and_is_refused(tmp_path) -> None:
    db = tmp_path / "n.db"
    with start_node(NodeConfig(db=db, keys=KEYS, heartbeat_s=60)) as n:
        expires = time.time() + 2.0
        brief = n.node.tokens.create("brief", ["read"], expires=expires)
        s = Stream(n.url + "/v1/stream", brief)
        t_expiry = time.monotonic() + (expires - time.time())
        s.ends_within(t_expiry, BOUND_S)
        r = httpx.get(n.url + "/health", headers=auth(brief), timeout=10)
        assert r.status_code == 401
        assert [t.state() for t in n.node.tokens.list() if t.name == "brief"] == ["expired"]


@pytest.fixture
def federation(tmp_path):
    """A node, Biospace A hosting its Biobot and Biospace B federated with A, sharing the
    node's token database (``--tokens node.db``, as the docs allow)."""
    from hotcold.iot.biospace import BiospaceConfig, serve

    tokens = tmp_path / "n.db"  # the node's database: its tokens admit at all three
    node = start_node(NodeConfig(db=tokens, keys=KEYS, heartbeat_s=60))
    store = TokenStore(tokens)
    reader = store.create("reader", ["read"])
    store.close()
    realm = "t-" + secrets.token_hex(4)
    common = dict(tokens=tokens, token=node.admin_token, discovery=False, announce=False,
                  realm=realm, federation_s=0.2)  # fmt: skip
    a, a_server = serve(BiospaceConfig(name="bs-a", nodes=(node.url,), **common))
    b, b_server = serve(BiospaceConfig(name="bs-b", peers=(a_server.url,), **common))
    try:
        yield node, tokens, reader, a_server.url, b_server.url
    finally:
        b_server.stop()
        a_server.stop()
        node.stop()


def test_a_revoked_token_ends_its_biospace_streams_local_and_federated_within_5_s(
    federation, capsys
) -> None:
    node, tokens, reader, a_url, b_url = federation

    def sid_at(url: str) -> str | None:
        r = httpx.get(url + "/v1/services", headers=auth(reader), timeout=10)
        live = [s["id"] for s in r.json() if not s["stale"]]
        return live[0] if live else None

    wait_until(lambda: sid_at(a_url) and sid_at(b_url), 20, "the service at A and through B")
    sid = sid_at(a_url)
    local = Stream(f"{a_url}/v1/services/{sid}/stream", reader)
    federated = Stream(f"{b_url}/v1/services/{sid}/stream", reader)  # B relays it from A
    t0 = revoke_by_command(tokens, "reader", capsys)
    local.ends_within(t0, BOUND_S)
    federated.ends_within(t0, BOUND_S)
    r = httpx.get(f"{b_url}/v1/services", headers=auth(reader), timeout=10)
    assert r.status_code == 401
