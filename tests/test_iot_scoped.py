"""Scoped ingest and sequence numbers that neither a forgery nor a reset locks out (issue 18,
item 2), attacked over real UDP and HTTP on loopback."""

from __future__ import annotations

import time

import httpx
import pytest

from hotcold.errors import ConfigError
from hotcold.iot.node import RECENT_SEQS, RESTART_CONFIRM, NodeConfig, start_node
from iot_helpers import KEY1, KEYS, Sender, auth, health, wait_until


def now_ms() -> int:
    return int(time.time() * 1000)


def ingest(n, token, observations) -> httpx.Response:
    return httpx.post(n.url + "/v1/ingest", json={"observations": observations},
                      headers=auth(token), timeout=10)  # fmt: skip


@pytest.fixture
def node(tmp_path):
    n = start_node(NodeConfig(db=tmp_path / "n.db", keys=KEYS))
    yield n
    n.stop()


def observation(n, thing: str, seq: int) -> dict:
    s = Sender("P1", KEY1, n.udp_address, seq=now_ms())
    s.send(1)
    wait_until(lambda: n.node.store.count() >= 1, what="a template observation")
    ob = httpx.get(n.url + "/v1/things/P1/latest", headers=auth(n.admin_token)).json()
    return dict(ob, thing=thing, seq=seq)


def test_an_ingest_token_writes_only_its_own_platforms(node) -> None:
    template = observation(node, "P1", now_ms() + 10)
    relay = node.node.tokens.create("relay-p1", ["ingest"], things=["P1"])
    before = node.node.store.count()
    for thing in ("P2", "GHOST"):
        r = ingest(node, relay, [dict(template, thing=thing)])
        assert r.status_code == 403 and repr(thing) in r.json()["detail"], r.text
    # one foreign observation refuses the whole batch
    r = ingest(node, relay, [dict(template, seq=template["seq"] + 1), dict(template, thing="P2")])
    assert r.status_code == 403
    assert node.node.store.count() == before and "GHOST" not in node.node.last_seen
    r = ingest(node, relay, [template])
    assert r.status_code == 200 and r.json() == {"accepted": 1, "duplicates": 0}
    # "*" is any platform, by the admin's explicit choice; the admin token writes anything
    anyone = node.node.tokens.create("relay-any", ["ingest"], things=["*"])
    assert ingest(node, anyone, [dict(template, thing="R1")]).status_code == 200
    assert ingest(node, node.admin_token, [dict(template, thing="R2")]).status_code == 200


def test_an_ingest_token_must_name_its_platforms(node, tmp_path, capsys) -> None:
    from hotcold.cli import run

    with pytest.raises(ConfigError, match="--thing"):
        node.node.tokens.create("unbound", ["ingest"])
    with pytest.raises(ConfigError, match="only an ingest or relay token"):
        node.node.tokens.create("reader", ["read"], things=["P1"])
    db = str(tmp_path / "t.db")
    assert run(["tokens", "create", "relay", "--db", db, "--scope", "ingest"]) == 2
    assert "--thing" in capsys.readouterr().err
    assert run(["tokens", "create", "relay", "--db", db, "--scope", "ingest",
                "--thing", "P1", "--thing", "P2"]) == 0  # fmt: skip
    capsys.readouterr()
    assert run(["tokens", "list", "--db", db]) == 0
    assert "relay\tingest\tlive\tthings=P1,P2" in capsys.readouterr().out
    # a relay token (whose verified_by is kept) is bound the same way
    assert run(["tokens", "create", "node-a", "--db", db, "--scope", "relay"]) == 2
    assert "--thing" in capsys.readouterr().err
    # a refused request writes nothing: no database appears
    fresh = tmp_path / "never.db"
    assert run(["tokens", "create", "node-b", "--db", str(fresh), "--scope", "relay"]) == 2
    assert "--thing" in capsys.readouterr().err
    assert not list(tmp_path.glob("never.db*"))
    assert run(["tokens", "create", "node-a", "--db", db, "--scope", "relay",
                "--thing", "P3"]) == 0  # fmt: skip
    capsys.readouterr()
    assert run(["tokens", "list", "--db", db]) == 0
    assert "node-a\trelay\tlive\tthings=P3" in capsys.readouterr().out


def test_a_forged_seq_is_refused_and_the_platform_keeps_sending(tmp_path) -> None:
    """Before: an ingest of P1 with seq 2**63-1 was stored, served as /latest, and after a
    restart of the node every genuine packet of P1 was rejected as out_of_order, for good."""
    db = tmp_path / "n.db"
    with start_node(NodeConfig(db=db, keys=KEYS)) as n:
        template = observation(n, "P1", 2**63 - 1)
        relay = n.node.tokens.create("relay-p1", ["ingest"], things=["P1"])
        reader = n.node.tokens.create("reader", ["read"])
        day = 86_400
        forgeries = [
            dict(template),
            dict(template, seq=now_ms() + 2 * day * 1000),
            dict(template, seq=now_ms() + 5, time=time.time() + 2 * day),
        ]
        for forged in forgeries:
            r = ingest(n, relay, [forged])
            assert r.status_code == 422, r.text
            assert r.json()["detail"][0]["type"] in ("seq_ahead", "time_ahead")
        assert n.node.store.max_seqs()["P1"] < now_ms() + 1000
    with start_node(NodeConfig(db=db, keys=KEYS)) as n:  # restarted on the same database
        s = Sender("P1", KEY1, n.udp_address, seq=now_ms())
        seqs = s.send(3)
        wait_until(lambda: n.node.store.has_seq("P1", seqs[-1]), what="genuine packets")
        latest = httpx.get(n.url + "/v1/things/P1/latest", headers=auth(reader)).json()
        assert latest["seq"] == seqs[-1]


def test_a_platform_whose_counter_restarts_is_accepted_again_after_three_packets(tmp_path):
    """A device whose counter restarted lower (a reset clock) loses its first
    RESTART_CONFIRM - 1 packets, then is accepted, also after the node restarts; a late
    packet (within RECENT_SEQS) and a replay are still refused."""
    db = tmp_path / "n.db"
    start = now_ms()
    with start_node(NodeConfig(db=db, keys=KEYS)) as n:
        s = Sender("P1", KEY1, n.udp_address, seq=start)
        first = s.send(5)
        wait_until(lambda: n.node.store.has_seq("P1", first[-1]), what="the first epoch")
        late = s.datagram(seq=start - 5)  # reordering, not a restart
        s.raw(late)
        s.seq = start - 10_000_000  # the device restarts with a reset clock
        second = s.send(RESTART_CONFIRM + 2)
        wait_until(lambda: n.node.store.has_seq("P1", second[-1]), what="the new epoch")
        stored = {o.seq for o in n.node.store.query("P1", limit=1000)}
        assert stored == set(first) | set(second[RESTART_CONFIRM - 1 :])
        h = health(n.url, n.admin_token)
        assert h["rejected"]["out_of_order"] == 1 + RESTART_CONFIRM - 1
        s.raw(s.datagram(seq=second[-1]))  # a replay of the new epoch
        s.raw(s.datagram(seq=first[-1]))  # a replay of the old one
        wait_until(lambda: health(n.url, n.admin_token)["rejected"]["replayed"] == 2,
                   what="two replays refused")  # fmt: skip
        assert n.node.restarts == 1
    assert RECENT_SEQS < 10_000_000
    with start_node(NodeConfig(db=db, keys=KEYS)) as n:  # the node restarts: max seq is old
        s.dest = n.udp_address
        third = s.send(RESTART_CONFIRM + 1)
        wait_until(lambda: n.node.store.has_seq("P1", third[-1]), what="accepted after restart")
        assert not n.node.store.has_seq("P1", third[0])
