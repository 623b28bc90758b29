"""The sensor node over real UDP and real HTTP on loopback."""

from __future__ import annotations

import hashlib
import hmac
import time

import cbor2
import httpx
import pytest

from hotcold.iot import packet as pk
from hotcold.iot.node import NodeConfig, start_node
from hotcold.iot.platform import SensorPlatform, run_platform
from hotcold.iot.rssi import RadioModelRssi, StaticPositions
from hotcold.iot.rssi_source import NodeRssiSource
from hotcold.iot.vitals import parse_events
from hotcold.runtime.protocols import RssiSource, SourceLost
from iot_helpers import KEY1, KEYS, Sender, SSEReader, auth, health, wait_until

#: seqs above every seq sent earlier in this module (a platform's seqs are its clock in ms, so
#: this must stay ahead of the clock for as long as the whole test run may take: 12 h), and
#: within the node's window (``SEQ_AHEAD_MS``, a day ahead of the node's clock)
AHEAD = int(time.time() * 1000) + 12 * 3_600_000
POSITIONS = StaticPositions(robot=(0.0, 0.0), targets={"P1": (10.0, 0.0)})


@pytest.fixture(scope="module")
def node(tmp_path_factory):
    from hotcold.radio import RadioConfig

    db = tmp_path_factory.mktemp("node") / "node.db"
    rssi = RadioModelRssi(POSITIONS, RadioConfig(sigma_db=0.0))
    n = start_node(NodeConfig(db=db, keys=KEYS, node_id="n1", rssi=rssi, heartbeat_s=0.3))
    yield n
    n.stop()


@pytest.fixture(scope="module")
def token(node):
    return node.admin_token


def get(node, path, token=None, **kw):
    return httpx.get(node.url + path, headers=auth(token) if token else {}, timeout=10, **kw)


def test_platform_broadcast_reaches_store_and_rest(node, token) -> None:
    platform = SensorPlatform("P1", KEY1, seed=3, events=parse_events("fall@0.1"))
    sent = []
    n = run_platform(platform, node.udp_address, interval_s=0.05, count=6, on_send=sent.append)
    assert n == 6
    wait_until(lambda: node.node.store.has_seq("P1", sent[-1].seq), what="the last packet")
    page = get(node, "/v1/things/P1/observations", token, params={"limit": 1000}).json()
    got = {o["seq"]: o for o in page["items"]}
    for p in sent:
        o = got[p.seq]
        assert o["time"] == pytest.approx(p.time, abs=1e-3)
        assert o["readings"] == p.readings.as_dict()  # on the wire's resolution grid
        # the paper's link budget at 10 m (sigma 0): RSS(d) = A - 10 n log10(d)
        link = node.node.rssi.radio.link_budget()
        assert o["rssi_dbm"] == pytest.approx(link.intercept_dbm - link.slope_db, abs=0.01)
        assert o["robot"] == {"x": 0.0, "y": 0.0} and o["target"] == {"x": 10.0, "y": 0.0}
    assert sent[-1].readings.body_position == "prone"  # the scripted fall
    latest = get(node, "/v1/things/P1/latest", token).json()
    assert latest["seq"] == max(got) and latest["id"] == max(o["id"] for o in got.values())
    things = get(node, "/v1/things", token).json()
    assert [t["id"] for t in things if t["id"] == "P1"] == ["P1"]
    streams = get(node, "/v1/things/P1/datastreams", token).json()
    assert {"heart_rate_bpm", "ecg_mv", "body_position"} <= {d["name"] for d in streams}
    assert set(things[0]["datastreams"]) == {d["name"] for d in streams}


def test_sse_delivers_within_a_second_and_resumes_without_loss(node, token) -> None:
    s = Sender("P2", KEYS["P2"], node.udp_address, seq=10_000)
    reader = SSEReader(node.url, token, thing="P2")
    t0 = time.time()
    s.send(1)
    wait_until(lambda: len(reader.events) == 1, 1.0, "the first event within 1 s")
    assert reader.events[0][0] - t0 < 1.0 and reader.events[0][2]["seq"] == 10_000
    s.send(4, gap_s=0.01)
    wait_until(lambda: len(reader.events) == 5, 5, "five events")
    reader.close()
    last = reader.ids[2]  # resume from the middle: events 4 and 5 again, then new ones
    s.send(5, gap_s=0.01)
    wait_until(lambda: node.node.store.has_seq("P2", s.seq - 1), what="stored")
    resumed = SSEReader(node.url, token, last_event_id=last, thing="P2")
    s.send(2)
    wait_until(lambda: len(resumed.events) >= 9, 10, "backlog and live events")
    s.send(1)  # a sentinel: once it is streamed, a repeat of any earlier one would have been
    wait_until(lambda: resumed.events[-1][2]["seq"] == 10_012, 10, "the sentinel")
    resumed.close()
    resumed.events.pop()  # the sentinel
    ids = resumed.ids
    stored = [o.id for o in node.node.store.after(last, thing="P2") if o.seq != 10_012]
    assert ids == stored and len(set(ids)) == len(ids)  # each id once, in order, none lost
    assert [e[2]["seq"] for e in resumed.events] == list(range(10_003, 10_012))
    assert all(e[2]["id"] == e[1] for e in resumed.events)  # the SSE id is the observation id


def test_heartbeat_comments(node, token) -> None:
    reader = SSEReader(node.url, token)
    wait_until(lambda: "heartbeat" in reader.comments, 3, "a heartbeat")
    reader.close()


def test_every_endpoint_wants_a_token_and_says_nothing(node, token) -> None:
    paths = [
        "/health",
        "/v1/things",
        "/v1/things/P1/datastreams",
        "/v1/things/NOPE/datastreams",
        "/v1/things/P1/observations",
        "/v1/things/NOPE/observations?limit=999999",
        "/v1/things/P1/latest",
        "/v1/things/NOPE/latest",
        "/v1/stream",
        "/openapi.json",
    ]
    bodies = set()
    for path in paths:
        for headers in (
            {},
            auth("hct_" + "A" * 43),
            {"Authorization": "Basic abc"},
            auth(token[:-2]),
        ):
            r = httpx.get(node.url + path, headers=headers, timeout=5)
            assert r.status_code == 401, (path, headers)
            bodies.add(r.content)
    r = httpx.post(node.url + "/v1/ingest", json={"observations": []}, timeout=5)
    assert r.status_code == 401
    bodies.add(r.content)
    assert bodies == {b'{"detail":"unauthorized"}'}
    # an authorised caller learns that a thing is missing
    assert get(node, "/v1/things/NOPE/latest", token).status_code == 404
    assert get(node, "/v1/things/P1/observations", token, params={"limit": 5000}).status_code == 422


def test_scopes_and_revocation(node, token) -> None:
    reader_token = node.node.tokens.create("reader-1", ["read"])
    assert get(node, "/health", reader_token).status_code == 200
    r = httpx.post(
        node.url + "/v1/ingest", json={"observations": []}, headers=auth(reader_token), timeout=5
    )
    assert r.status_code == 403
    stream = SSEReader(node.url, reader_token)
    assert node.node.tokens.revoke("reader-1")
    assert get(node, "/health", reader_token).status_code == 401
    stream._thread.join(3)  # the stream ends at its next heartbeat
    assert not stream._thread.is_alive()


def _signed(body) -> bytes:
    msg = bytes((1, 2)) + b"P1" + cbor2.dumps(body)
    return msg + hmac.new(KEY1, msg, hashlib.sha256).digest()


def test_bad_datagrams_are_rejected_counted_and_harmless(node, token) -> None:
    s = Sender("P1", KEY1, node.udp_address, seq=AHEAD)
    before = health(node.url, token)
    stored_before = node.node.store.count()
    good = s.datagram()  # seq AHEAD
    s.raw(good)
    wait_until(lambda: node.node.store.has_seq("P1", AHEAD), what="the good packet")
    forged = bytearray(s.datagram())
    forged[10] ^= 0xFF
    s.raw(bytes(forged))  # unauthenticated
    s.raw(pk.encode(pk.decode(good, KEYS), b"x" * 32))  # signed with a wrong key
    s.raw(b"\x01" * 600)  # oversized
    s.raw(b"")  # malformed
    s.raw(b"\x02garbage" + b"\0" * 40)  # malformed version
    s.raw(_signed([1, 2, 3]))  # malformed (authentic but wrong shape)
    s.raw(good)  # replayed
    s.raw(s.datagram(seq=AHEAD - 10))  # out of order (never seen, below the newest)
    s.raw(s.datagram(seq=2**63 - 1))  # authentic, but beyond the node's clock
    last = s.seq
    s.raw(s.datagram())  # a good one after all that
    wait_until(lambda: node.node.store.has_seq("P1", last), what="the last good packet")
    after = health(node.url, token)
    delta = {k: after["rejected"][k] - before["rejected"][k] for k in after["rejected"]}
    assert delta == {
        "unauthenticated": 2,
        "oversized": 1,
        "malformed": 3,
        "replayed": 1,
        "out_of_order": 1,
        "seq_ahead": 1,
    }
    assert node.node.store.count() == stored_before + 2
    assert after["stored"] == before["stored"] + 2


def test_observation_queries_match_a_plain_filter(node, token) -> None:
    everything = node.node.store.query("P1", limit=100_000)
    times = sorted(o.time for o in everything)
    since, until = times[1], times[-2]
    want = [o.id for o in everything if since <= o.time <= until]
    got, after = [], None
    while True:
        params = {"since": since, "until": until, "limit": 2}
        if after is not None:
            params["after_id"] = after
        page = get(node, "/v1/things/P1/observations", token, params=params).json()
        got += [o["id"] for o in page["items"]]
        after = page["next_after_id"]
        if after is None:
            break
    assert got == want and len(want) >= 3


def test_ingest_validates_and_is_idempotent(node, token) -> None:
    ob = get(node, "/v1/things/P1/latest", token).json()
    moved = dict(ob, thing="R9", seq=1)
    r = httpx.post(node.url + "/v1/ingest", json={"observations": [moved, moved]},
                   headers=auth(token), timeout=5)  # fmt: skip
    assert r.json() == {"accepted": 1, "duplicates": 1}
    r = httpx.post(node.url + "/v1/ingest", json={"observations": [moved]}, headers=auth(token))
    assert r.json() == {"accepted": 0, "duplicates": 1}
    bad = dict(moved, seq=2, readings=dict(moved["readings"], spo2_pct=120.0))
    r = httpx.post(node.url + "/v1/ingest", json={"observations": [bad]}, headers=auth(token))
    assert r.status_code == 422 and "spo2_pct" in r.text
    assert not node.node.store.has_seq("R9", 2)


def test_node_rssi_source_follows_the_stream(node, token) -> None:
    src = NodeRssiSource(node.url, token, thing="P1")
    assert isinstance(src, RssiSource)
    assert src.connected.wait(5)
    s = Sender("P1", KEY1, node.udp_address, seq=AHEAD + 1_000_000)
    s.send(2)
    s.seq += 3  # three packets lost on the air
    s.send(1)
    readings = []
    deadline = time.monotonic() + 5
    while len(readings) < 6 and time.monotonic() < deadline:
        readings += src.poll(time.monotonic())
        time.sleep(0.02)
    src.close()
    assert [r.seq for r in readings] == [AHEAD + 1_000_000 + i for i in range(6)]
    link = node.node.rssi.radio.link_budget()
    expected = link.intercept_dbm - link.slope_db  # 10 m
    assert [r.rssi_dbm is None for r in readings] == [False, False, True, True, True, False]
    assert readings[0].rssi_dbm == pytest.approx(expected, abs=0.01)


def test_node_rssi_source_reports_a_refused_token(node) -> None:
    src = NodeRssiSource(node.url, "hct_" + "B" * 43)
    assert src.finished.wait(10), "the reader did not give up on a refused token"
    with pytest.raises(SourceLost, match="refused"):
        src.poll(0.0)
    src.close()


def test_platform_command_sends_to_the_node(node, token, tmp_path, capsys) -> None:
    from hotcold.cli import run
    from hotcold.iot.keys import add_platform

    add_platform(tmp_path / "keys.json", "P2", KEYS["P2"])  # P1 has larger seqs already
    before = node.node.store.count()
    host, port = node.udp_address
    keys = str(tmp_path / "keys.json")
    argv = ["platform", "--id", "P2", "--key-file", keys, "--to", f"{host}:{port}",
            "--count", "3", "--interval", "0.05", "--events", "fall@0"]  # fmt: skip
    assert run(argv) == 0
    assert "sent 3 packets" in capsys.readouterr().out
    wait_until(lambda: node.node.store.count() == before + 3, what="three packets")
    assert get(node, "/v1/things/P2/latest", token).json()["readings"]["body_position"] == "prone"


@pytest.mark.parametrize(
    "argv,message",
    [
        (["platform", "--id", "P9", "--key-file", "{keys}"], "no key for platform 'P9'"),
        (["platform", "--id", "P1", "--key-file", "{keys}", "--to", "localhost"], "IP:PORT"),
        (["platform", "--id", "P1", "--key-file", "{keys}", "--events", "jump@3"], "jump@3"),
        (["platform", "--id", "P1", "--key-file", "{tmp}/none.json"], "No such file"),
        (["node", "--http", "127.0.0.1:99999"], "IP:PORT"),
        (["node", "--keys", "{keys}", "--relay", "http://127.0.0.1:1"], "go together"),
        (["tokens", "create", "x y", "--db", "{tmp}/t.db"], "token name"),
    ],
)
def test_bad_command_lines_exit_2_with_one_line(argv, message, tmp_path, capsys) -> None:
    from hotcold.cli import run
    from hotcold.iot.keys import add_platform

    add_platform(tmp_path / "keys.json", "P1")
    argv = [a.format(keys=tmp_path / "keys.json", tmp=tmp_path) for a in argv]
    assert run(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err


def test_ingest_is_served_while_packets_stream_in(node, token) -> None:
    import threading

    s = Sender("P2", KEYS["P2"], node.udp_address, seq=AHEAD + 2_000_000)
    stop = threading.Event()

    def flood() -> None:  # ~500 packets/s, bounded to 5 s
        deadline = time.monotonic() + 5
        while not stop.is_set() and time.monotonic() < deadline:
            s.send(5)
            time.sleep(0.01)

    t = threading.Thread(target=flood, daemon=True)
    t.start()
    try:
        ob = get(node, "/v1/things/P1/latest", token).json()
        for i in range(5):
            batch = [dict(ob, thing="R7", seq=10 * i + k) for k in range(10)]
            r = httpx.post(node.url + "/v1/ingest", json={"observations": batch},
                           headers=auth(token), timeout=3)  # fmt: skip
            assert r.json() == {"accepted": 10, "duplicates": 0}
    finally:
        stop.set()
        t.join(5)
    assert [o.seq for o in node.node.store.query("R7", limit=100)] == list(range(50))


def test_a_subscriber_that_falls_behind_is_caught_up_from_the_store(tmp_path, monkeypatch) -> None:
    from hotcold.iot.hub import Hub

    monkeypatch.setattr(Hub, "QUEUE_FRAMES", 2)  # any burst of 3 overflows a subscriber
    with start_node(NodeConfig(db=tmp_path / "n.db", keys=KEYS)) as n:
        reader = SSEReader(n.url, n.admin_token)
        s = Sender("P1", KEY1, n.udp_address, seq=1)
        for _ in range(10):
            s.send(10)  # bursts of 10 datagrams: batches above the queue's size
        wait_until(lambda: n.node.store.has_seq("P1", 100), 30, "all 100 stored")
        s.send(1)  # a last one, after all the others: once it is streamed, they all were
        wait_until(lambda: any(e[2]["seq"] == 101 for e in reader.events), 30, "the last event")
        reader.close()
        assert reader.ids == [o.id for o in n.node.store.after(0, limit=1000)]
        assert [e[2]["seq"] for e in reader.events] == list(range(1, 102))
        assert n.node.hub.overflows > 0  # the catch-up path did run


def test_stopping_the_node_ends_open_streams_after_their_last_frames(tmp_path) -> None:
    """A node stopped with a client on /v1/stream sends that client what it has and ends the
    response; the client sees a complete stream, not a connection cut at shutdown."""
    import threading

    n = start_node(NodeConfig(db=tmp_path / "node.db", keys=KEYS, node_id="n9", heartbeat_s=60))
    token = n.admin_token
    outcome: dict = {}
    opened = threading.Event()

    def read() -> None:
        ids = []
        try:
            with httpx.stream("GET", n.url + "/v1/stream", headers=auth(token), timeout=30) as r:
                for line in r.iter_lines():
                    opened.set()
                    if line.startswith("id:"):
                        ids.append(int(line[3:]))
            outcome["end"] = "complete"
        except httpx.HTTPError as exc:
            outcome["end"] = repr(exc)
        outcome["ids"] = ids

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert opened.wait(10)
        sent = []
        platform = SensorPlatform("P1", KEY1, seed=5)
        run_platform(platform, n.udp_address, interval_s=0.02, count=5, on_send=sent.append)
        wait_until(lambda: n.node.store.has_seq("P1", sent[-1].seq), what="the last packet")
        stored = get(n, "/v1/things/P1/observations", token, params={"limit": 100}).json()
    finally:
        n.stop()
    reader.join(10)
    assert not reader.is_alive()
    assert outcome["end"] == "complete"
    assert sorted(outcome["ids"]) == sorted(o["id"] for o in stored["items"])
    assert len(outcome["ids"]) == 5


def test_a_closed_hub_ends_its_subscribers_and_any_that_come_later() -> None:
    from hotcold.iot.hub import Hub

    hub = Hub()
    before = hub.subscribe("P1")
    hub.close()
    after = hub.subscribe()  # a request that raced the node's stop
    for sub in (before, after):
        assert sub.closed and sub.wake.is_set()
