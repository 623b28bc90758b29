"""Store-and-forward relaying along a chain of three nodes on loopback (A -> B -> C): a
platform heard by A and one heard by B both reach C complete, across a cut of the B -> C link."""

from __future__ import annotations

import time

from hotcold.iot.node import NodeConfig, start_node
from hotcold.iot.relay import RelayConfig
from iot_helpers import KEYS, Sender, SSEReader, wait_until


def pairs(store) -> list[tuple[str, int]]:
    return [(o.thing, o.seq) for o in store.after(0, limit=100_000)]


def test_relay_chain_survives_a_cut_link(tmp_path) -> None:
    c = start_node(NodeConfig(db=tmp_path / "c.db", keys={}, node_id="C", heartbeat_s=1.0))
    c_port, c_admin = c.http_address[1], c.admin_token
    b_token = c.node.tokens.create("node-B", ["ingest"], things=["P1", "P2"])
    b = start_node(NodeConfig(db=tmp_path / "b.db", keys={"P2": KEYS["P2"]}, node_id="B",
                              relays=[RelayConfig(c.url, b_token, batch=50)]))  # fmt: skip
    a_token = b.node.tokens.create("node-A", ["ingest"], things=["P1"])
    a = start_node(NodeConfig(db=tmp_path / "a.db", keys={"P1": KEYS["P1"]}, node_id="A",
                              relays=[RelayConfig(b.url, a_token, batch=50)]))  # fmt: skip
    try:
        p1 = Sender("P1", KEYS["P1"], a.udp_address, seq=100)
        p2 = Sender("P2", KEYS["P2"], b.udp_address, seq=500)
        live = SSEReader(c.url, c_admin)
        p1.send(30, gap_s=0.002)
        p2.send(30, gap_s=0.002)
        wait_until(lambda: c.node.store.count() == 60, 10, "the first 60 at C")

        c.stop()  # the B -> C link goes down
        p1.send(100, gap_s=0.002)
        p2.send(100, gap_s=0.002)
        wait_until(lambda: b.node.store.count() == 260, 10, "B to hold A's and its own")
        wait_until(lambda: b.node.relays[0].failures >= 2, 10, "B's relay to notice the cut")
        last_seen_at_c = live.ids[-1]
        live.close()

        c = start_node(NodeConfig(db=tmp_path / "c.db", keys={}, node_id="C",
                                  http_port=c_port))  # fmt: skip
        resumed = SSEReader(c.url, c_admin, last_event_id=last_seen_at_c)
        p1.send(20, gap_s=0.002)
        wait_until(lambda: c.node.store.count() == 280, 15, "everything at C")
        time.sleep(0.5)  # give duplicates, if any, time to arrive
        at_c = pairs(c.node.store)
        assert len(at_c) == len(set(at_c)) == 280
        assert set(at_c) == set(pairs(b.node.store))
        assert sorted(s for t, s in at_c if t == "P1") == list(range(100, 250))
        assert sorted(s for t, s in at_c if t == "P2") == list(range(500, 630))
        wait_until(lambda: len(live.ids) + len(resumed.ids) >= 280, 5, "the stream at C")
        streamed = live.ids + resumed.ids
        assert streamed == [o.id for o in c.node.store.after(0, limit=1000)]  # complete, once
        # the readings crossed two hops unchanged
        direct = {(o.thing, o.seq): o.readings for o in a.node.store.after(0, limit=1000)}
        relayed = {(o.thing, o.seq): o.readings for o in c.node.store.after(0, limit=1000)}
        assert all(relayed[k] == v for k, v in direct.items())
        resumed.close()
    finally:
        a.stop()
        b.stop()
        c.stop()
