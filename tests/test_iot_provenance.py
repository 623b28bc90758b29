"""What a relay forwards says whether a node verified it (issue 18, item 2): over real sockets
on loopback, A hears P1 over the air and relays to B; a token posts P9 to B directly, with no
node's check behind it; B relays everything to C and only the verified to D."""

from __future__ import annotations

import sqlite3
import time

import httpx

from hotcold.iot.node import NodeConfig, start_node
from hotcold.iot.relay import RelayConfig
from hotcold.iot.store import Observation, SqliteStore
from hotcold.iot.vitals import VitalsGenerator
from iot_helpers import KEYS, Sender, auth, wait_until


def latest(n, thing: str) -> dict:
    r = httpx.get(f"{n.url}/v1/things/{thing}/latest", headers=auth(n.admin_token), timeout=10)
    assert r.status_code == 200, r.text
    return r.json()


def test_relayed_observations_carry_who_verified_them(tmp_path) -> None:
    c = start_node(NodeConfig(db=tmp_path / "c.db", keys={}, node_id="C"))
    d = start_node(NodeConfig(db=tmp_path / "d.db", keys={}, node_id="D"))
    to_c = c.node.tokens.create("node-B", ["relay"], things=["P1", "P9"])
    to_d = d.node.tokens.create("node-B", ["relay"], things=["P1", "P9"])
    b = start_node(NodeConfig(db=tmp_path / "b.db", keys={}, node_id="B", relays=[
        RelayConfig(c.url, to_c), RelayConfig(d.url, to_d, verified_only=True)]))  # fmt: skip
    a_token = b.node.tokens.create("node-A", ["relay"], things=["P1"])
    a = start_node(NodeConfig(db=tmp_path / "a.db", keys={"P1": KEYS["P1"]}, node_id="A",
                              relays=[RelayConfig(b.url, a_token)]))  # fmt: skip
    try:
        Sender("P1", KEYS["P1"], a.udp_address, seq=int(time.time() * 1000)).send(5)
        wait_until(lambda: c.node.store.count() == 5, 15, "P1 at C")
        heard = latest(a, "P1")
        assert (heard["verified_by"], heard["relayed_by"], heard["provenance"]) == (
            "A",
            None,
            "verified",
        )

        # a client of B with an ingest token for P9 posts an observation nobody verified,
        # claiming that node A did
        poster = b.node.tokens.create("uploader", ["ingest"], things=["P9"])
        forged = {k: v for k, v in heard.items() if k != "provenance"}
        forged.update(thing="P9", seq=heard["seq"], verified_by="A")
        r = httpx.post(b.url + "/v1/ingest", json={"observations": [forged]},
                       headers=auth(poster), timeout=10)  # fmt: skip
        assert r.status_code == 200, r.text
        wait_until(lambda: c.node.store.count() == 6, 15, "P9 at C")

        for node, relayer in ((b, "node-A"), (c, "node-B")):
            p1 = latest(node, "P1")
            assert (p1["verified_by"], p1["relayed_by"], p1["provenance"]) == (
                "A",
                relayer,
                "verified",
            )
        at_b = latest(b, "P9")
        assert (at_b["verified_by"], at_b["relayed_by"], at_b["provenance"]) == (
            None,
            "uploader",
            "relayed-unverified",
        )
        at_c = latest(c, "P9")
        assert (at_c["verified_by"], at_c["relayed_by"], at_c["provenance"]) == (
            None,
            "node-B",
            "relayed-unverified",
        )
        # the stream and the pages carry the same marks
        page = httpx.get(c.url + "/v1/things/P9/observations", headers=auth(c.admin_token),
                         timeout=10).json()  # fmt: skip
        assert [o["provenance"] for o in page["items"]] == ["relayed-unverified"]

        # D gets what some node verified, never the unverified P9
        wait_until(lambda: b.node.relays[1].withheld == 1, 15, "B's relay to D to pass P9 by")
        wait_until(lambda: d.node.store.count() == 5, 15, "P1 at D")
        assert {o.thing for o in d.node.store.after(0)} == {"P1"}
        assert b.node.relays[1].sent == 5
    finally:
        a.stop()
        b.stop()
        c.stop()
        d.stop()


def test_a_database_of_the_earlier_schema_is_opened_with_unknown_provenance(tmp_path) -> None:
    path = tmp_path / "old.db"
    store = SqliteStore(path)
    readings = VitalsGenerator(0).sample(0.5).as_dict()
    store.insert([Observation("P1", 7, 1.7e9, 1.7e9, -60.0, readings, verified_by="A")])
    store.close()
    db = sqlite3.connect(path)  # back to the schema before verified_by and relayed_by
    db.execute("ALTER TABLE observations DROP COLUMN verified_by")
    db.execute("ALTER TABLE observations DROP COLUMN relayed_by")
    db.commit()
    db.close()
    store = SqliteStore(path)
    try:
        (old,) = store.after(0)
        assert (old.seq, old.verified_by, old.provenance) == (7, None, "relayed-unverified")
        store.insert([Observation("P1", 8, 1.7e9, 1.7e9, -60.0, readings, verified_by="A")])
        assert [o.provenance for o in store.after(0)] == ["relayed-unverified", "verified"]
    finally:
        store.close()


def test_only_a_relay_token_vouches_for_what_it_posts(tmp_path) -> None:
    """An ingest token's ``verified_by`` is its holder's word and is dropped; a relay token's
    (a node the deployment trusts to check HMACs) is kept; a relay that holds only an ingest
    token delivers what it verified as relayed-unverified."""
    up = start_node(NodeConfig(db=tmp_path / "up.db", keys={}, node_id="UP"))
    ingest = up.node.tokens.create("uploader", ["ingest"], things=["P1", "P2"])
    relay = up.node.tokens.create("node-A", ["relay"], things=["P2"])
    edge = start_node(NodeConfig(db=tmp_path / "edge.db", keys={"P1": KEYS["P1"]},
                                 node_id="EDGE", relays=[RelayConfig(up.url, ingest)]))  # fmt: skip
    readings = VitalsGenerator(0).sample(0.5).as_dict()

    def post(token: str, thing: str, seq: int) -> httpx.Response:
        t = time.time()
        ob = Observation(thing, seq, t, t, -60.0, readings, verified_by="A").to_json()
        return httpx.post(up.url + "/v1/ingest", json={"observations": [ob]},
                          headers=auth(token), timeout=10)  # fmt: skip

    try:
        assert post(ingest, "P1", 1).status_code == 200
        assert post(relay, "P2", 1).status_code == 200
        assert post(relay, "P1", 2).status_code == 403  # a relay token is bound like ingest
        p1, p2 = latest(up, "P1"), latest(up, "P2")
        assert (p1["verified_by"], p1["relayed_by"], p1["provenance"]) == (
            None, "uploader", "relayed-unverified")  # fmt: skip
        assert (p2["verified_by"], p2["relayed_by"], p2["provenance"]) == (
            "A", "node-A", "verified")  # fmt: skip

        # EDGE hears P1 and checks its HMAC, but relays with an ingest token: upstream, what
        # it forwards is relayed-unverified
        Sender("P1", KEYS["P1"], edge.udp_address, seq=int(time.time() * 1000)).send(3)
        wait_until(lambda: up.node.store.count() == 5, 15, "EDGE's three at UP")
        at_edge, at_up = latest(edge, "P1"), latest(up, "P1")
        assert (at_edge["verified_by"], at_edge["provenance"]) == ("EDGE", "verified")
        assert at_up["seq"] == at_edge["seq"]
        assert (at_up["verified_by"], at_up["relayed_by"], at_up["provenance"]) == (
            None, "uploader", "relayed-unverified")  # fmt: skip
    finally:
        edge.stop()
        up.stop()
