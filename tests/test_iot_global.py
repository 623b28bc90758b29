"""The global network over real sockets on loopback: sensor node -> Biobot -> end-user client.

Every server here listens on 127.0.0.1 and DNS-SD is bound to the loopback interface in a
realm of its own, so nothing leaves 127.0.0.0/8 and no other deployment is seen.
"""

from __future__ import annotations

import json
import os
import secrets
import signal
import socket
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest

pytest.importorskip("zeroconf")
pytest.importorskip("fastapi")

from hotcold.iot.auth import TokenStore  # noqa: E402
from hotcold.iot.biospace import BiospaceConfig, serve  # noqa: E402
from hotcold.iot.client import AccessDenied, BiospaceClient, NotFound  # noqa: E402
from hotcold.iot.keys import add_platform  # noqa: E402
from hotcold.iot.node import NodeConfig, start_node  # noqa: E402
from hotcold.iot.packet import Packet, Readings, encode  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def wait_for(predicate, timeout_s: float = 10.0, step_s: float = 0.05):
    """Poll ``predicate`` until it returns a truthy value (bounded in time); return it."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(step_s)
    raise AssertionError(f"condition not met within {timeout_s} s")


def latest_or_none(client, sid: str, thing: str):
    """The newest observation, or None while the service does not know the platform yet."""
    try:
        return client.latest(sid, thing)
    except NotFound:
        return None


def read_since(client, sid: str, thing: str, t: float) -> list:
    """The observations since ``t``, or [] while the platform is not known yet."""
    try:
        return list(client.observations(sid, thing, since=t))
    except NotFound:
        return []


class Platform:
    """A sensor platform that sends signed packets to a node over UDP."""

    def __init__(self, pid: str, key: bytes) -> None:
        self.pid, self.key = pid, key
        self.seq = int(time.time() * 1000)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def send(self, node, heart_rate: float = 72.0) -> tuple[int, float]:
        self.seq += 1
        readings = Readings(
            heart_rate, 97.0, 36.9, 15.0, 0.25, 4.5, 222.0, (0.1, 0.9, -0.2), "upright"
        )
        t = time.time()
        self.sock.sendto(
            encode(Packet(self.pid, self.seq, t, readings), self.key), node.udp_address
        )
        return self.seq, t


def share_tokens(source: Path, target: Path) -> None:
    """Provision the tokens of one node's database on another node (one token per deployment)."""
    TokenStore(target).close()  # the schema
    with sqlite3.connect(target) as db:
        db.execute("ATTACH DATABASE ? AS source", (str(source),))
        db.execute("INSERT INTO tokens SELECT * FROM source.tokens")
    db.close()


@pytest.fixture
def deployment(tmp_path):
    """A node with platform P1 and a factory of Biospaces admitting the node's tokens."""
    keys = tmp_path / "keys.json"
    key = add_platform(keys, "P1")
    realm = "t" + secrets.token_hex(6)
    deployment_key = secrets.token_bytes(32)  # nodes and Biospaces prove they hold it
    started = []

    def node(node_id="node1", db="node.db", announce=False, port=0):
        if db != "node.db" and not (tmp_path / db).exists():
            share_tokens(tmp_path / "node.db", tmp_path / db)
        n = start_node(
            NodeConfig(
                db=tmp_path / db,
                keys=keys,
                node_id=node_id,
                http_port=port,
                announce=announce,
                realm=realm,
                deployment_key=deployment_key,
            )
        )
        started.append(n)
        return n

    first = node()
    token = first.admin_token
    spaces = []

    def biospace(name, **kw):
        kw.setdefault("discovery", False)
        kw.setdefault("announce", False)
        cfg = BiospaceConfig(
            name=name,
            tokens=tmp_path / "node.db",
            token=token,
            realm=realm,
            health_s=0.2,
            federation_s=0.3,
            deployment_key=deployment_key,
            **kw,
        )
        space, server = serve(cfg)
        spaces.append(server)
        return space, server

    class D:
        pass

    d = D()
    d.node, d.first, d.token, d.key, d.biospace, d.realm, d.tmp = (
        node,
        first,
        token,
        key,
        biospace,
        realm,
        tmp_path,
    )
    d.platform = Platform("P1", key)
    d.deployment_key_file = tmp_path / "deployment.json"
    from hotcold.iot.files import write_private

    write_private(d.deployment_key_file, json.dumps({"format": "hotcold-deployment/1",
                                                     "key": deployment_key.hex()}))  # fmt: skip
    yield d
    for s in spaces:
        s.stop()
    for n in started:
        n.stop()


def test_a_packet_reaches_the_end_user_through_a_biobot(deployment):
    d = deployment
    _, server = d.biospace("space1", nodes=(d.first.url,))
    client = BiospaceClient(server.url, d.token)
    seq, t = d.platform.send(d.first, heart_rate=88.5)
    service = wait_for(
        lambda: next((s for s in client.services() if s["things"] and not s["stale"]), None)
    )
    assert service["id"] == "node1@space1" and service["local"]
    items = wait_for(lambda: read_since(client, service["id"], "P1", t - 1))
    assert [o["seq"] for o in items] == [seq]
    assert items[0]["readings"]["heart_rate_bpm"] == pytest.approx(88.5, abs=0.05)
    assert items[0]["readings"]["ecg_mv"] == pytest.approx([0.1, 0.9, -0.2], abs=1e-3)
    assert client.latest(service["id"], "P1")["seq"] == seq
    with pytest.raises(NotFound):
        client.find("P9")


def test_the_live_stream_through_the_biobot_arrives_within_one_second(deployment):
    d = deployment
    _, server = d.biospace("space1", nodes=(d.first.url,))
    client = BiospaceClient(server.url, d.token)
    d.platform.send(d.first)  # makes the platform known
    service = wait_for(
        lambda: next((s for s in client.services() if s["things"] and not s["stale"]), None)
    )
    got: list = []
    ready = threading.Event()

    def follow():
        for ev in client.stream(service["id"], "P1", reconnect=False):
            if ev.event == "status":
                ready.set()
            elif ev.event == "observation":
                got.append((time.time(), ev.json()))
                if len(got) == 3:
                    return

    reader = threading.Thread(target=follow, daemon=True)
    reader.start()
    assert ready.wait(5)
    sent = []
    for hr in (70.0, 71.0, 72.0):
        sent.append(d.platform.send(d.first, heart_rate=hr))
        time.sleep(0.2)
    reader.join(5)
    assert [o["seq"] for _, o in got] == [s for s, _ in sent]
    lags = [arrived - t for (arrived, _), (_, t) in zip(got, sent, strict=True)]
    assert max(lags) < 1.0, lags


def test_discovery_creates_a_biobot_for_a_new_node_and_retires_it_when_it_goes(deployment):
    d = deployment
    space, server = d.biospace("space1", discovery=True)
    client = BiospaceClient(server.url, d.token)
    assert client.services() == []  # the first node is not announced
    late = d.node(node_id="node2", db="node2.db", announce=True)  # started after the Biospace
    wait_for(lambda: [s["id"] for s in client.services()] == ["node2@space1"], timeout_s=10)
    d.platform.send(late, heart_rate=90.0)  # the new Biobot reads the node
    latest = wait_for(lambda: latest_or_none(client, "node2@space1", "P1"))
    assert latest["readings"]["heart_rate_bpm"] == 90.0 and latest["stale"] is False
    late.stop()  # withdraws its announcement
    wait_for(lambda: client.services() == [], timeout_s=10)
    assert "node2@space1" not in space.bots


def test_federation_an_end_user_at_one_biospace_reads_a_service_hosted_by_another(deployment):
    d = deployment
    _, a = d.biospace("spaceA", nodes=(d.first.url,))
    _, b = d.biospace("spaceB", peers=(a.url,))
    seq, t = d.platform.send(d.first, heart_rate=101.0)
    client = BiospaceClient(b.url, d.token)
    service = wait_for(
        lambda: next((s for s in client.services() if s["things"] and not s["stale"]), None)
    )
    assert service["id"] == "node1@spaceA" and not service["local"]
    assert service["biospace"] == "spaceA"
    items = wait_for(lambda: read_since(client, service["id"], "P1", t - 1))
    assert items[-1]["seq"] == seq
    assert client.latest(service["id"], "P1")["readings"]["heart_rate_bpm"] == pytest.approx(101.0)
    # the live stream is relayed across the federation too
    ev = []

    def follow():
        for e in client.stream(service["id"], "P1", reconnect=False):
            ev.append(e)
            if e.event == "observation":
                return

    reader = threading.Thread(target=follow, daemon=True)
    reader.start()
    wait_for(lambda: ev)  # the status event: the relay is open
    seq2, _ = d.platform.send(d.first, heart_rate=99.0)
    reader.join(5)
    assert ev[-1].event == "observation" and ev[-1].json()["seq"] == seq2


def test_biospaces_find_each_other_by_dns_sd_and_federate(deployment):
    d = deployment
    _, a = d.biospace("spaceA", nodes=(d.first.url,), discovery=True, announce=True)
    space_b, b = d.biospace("spaceB", discovery=True, announce=True)
    d.platform.send(d.first)
    client = BiospaceClient(b.url, d.token)
    service = wait_for(lambda: next((s for s in client.services() if s["things"]), None), 15)
    assert (service["id"], service["local"], service["biospace_url"]) == (
        "node1@spaceA",
        False,
        a.url,
    )
    assert [p.url for p in space_b.peers.values()] == [a.url]  # itself is not its own peer


def test_without_a_valid_token_the_answer_is_401_and_reveals_nothing(deployment):
    d = deployment
    _, server = d.biospace("space1", nodes=(d.first.url,))
    d.platform.send(d.first)
    wait_for(lambda: BiospaceClient(server.url, d.token).services())
    paths = [
        "/health",
        "/v1/services",
        "/v1/peers",
        "/v1/services/node1@space1/things/P1/latest",  # exists
        "/v1/services/nope@space1/things/P9/latest",  # does not
        "/v1/services/node1@space1/stream",
    ]
    for headers in ({}, {"Authorization": "Bearer hct_" + "A" * 43}, {"Authorization": "Basic x"}):
        answers = {httpx.get(server.url + p, headers=headers, trust_env=False) for p in paths}
        assert {(r.status_code, r.text) for r in answers} == {(401, '{"detail":"unauthorized"}')}
    with pytest.raises(AccessDenied):
        BiospaceClient(server.url, "hct_" + "B" * 43).services()
    # the dashboard's static files hold no data and need no token
    assert httpx.get(server.url + "/", trust_env=False).status_code == 200


def test_killing_a_biospace_leaves_the_other_serving_its_own_biobots(deployment):
    d = deployment
    node2 = d.node(node_id="node2", db="node2.db")
    _, a = d.biospace("spaceA", nodes=(d.first.url,))
    with socket.socket() as s:  # a free port for the Biospace that will be killed
        s.bind(("127.0.0.1", 0))
        b_url = f"http://127.0.0.1:{s.getsockname()[1]}"
    _, a = d.biospace("spaceA", nodes=(d.first.url,), peers=(b_url,))
    env = {**os.environ, "HOTCOLD_TOKEN": d.token, "PYTHONPATH": str(ROOT / "src")}
    b = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "hotcold",
            "biospace",
            "--http",
            b_url[7:],
            "--name",
            "spaceB",
            "--tokens",
            str(d.tmp / "node.db"),
            "--node",
            node2.url,
            "--peer",
            a.url,
            "--no-discovery",
            "--deployment-key",
            str(d.deployment_key_file),
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        client = BiospaceClient(a.url, d.token)
        both = ["node1@spaceA", "node2@spaceB"]
        # B is a process of its own: under load (two CPU hogs) its start alone took > 20 s
        wait_for(lambda: sorted(s["id"] for s in client.services()) == both, timeout_s=60)
        # B sees A's service as well: the federation goes both ways
        wait_for(lambda: len(BiospaceClient(b_url, d.token).services()) == 2)
        b.send_signal(signal.SIGKILL)
        b.wait(5)
        wait_for(lambda: [s["id"] for s in client.services()] == ["node1@spaceA"])
        seq, t = d.platform.send(d.first, heart_rate=77.0)
        items = wait_for(lambda: read_since(client, "node1@spaceA", "P1", t - 1))
        assert items[-1]["seq"] == seq
        assert client.latest("node1@spaceA", "P1")["stale"] is False
    finally:
        if b.poll() is None:
            b.kill()
            b.wait(5)


def test_a_biobot_serves_last_known_data_as_stale_while_its_node_is_down_and_resumes(deployment):
    d = deployment
    space, server = d.biospace("space1", nodes=(d.first.url,))
    client = BiospaceClient(server.url, d.token)
    seq, t = d.platform.send(d.first, heart_rate=66.0)
    wait_for(lambda: next((s for s in client.services() if s["things"] and not s["stale"]), None))
    wait_for(lambda: space.bots["node1@space1"][0].received >= 1)
    port = d.first.http_address[1]
    d.first.stop()
    wait_for(lambda: client.services()[0]["stale"])
    last = client.latest("node1@space1", "P1")
    assert last["stale"] is True and last["seq"] == seq
    body = client._get("/v1/services/node1@space1/things/P1/observations", since=t - 1)
    assert body["stale"] is True and [o["seq"] for o in body["items"]] == [seq]
    again = d.node(port=port)  # the same node (same database) back at the same address
    wait_for(lambda: not client.services()[0]["stale"], timeout_s=10)
    seq2, _ = d.platform.send(again, heart_rate=67.0)
    latest = wait_for(lambda: (x := client.latest("node1@space1", "P1"))["seq"] == seq2 and x)
    assert latest["stale"] is False


def test_the_client_exports_what_the_node_stored_as_csv_and_parquet(
    deployment, monkeypatch, capsys
):
    import csv

    import pandas as pd

    from hotcold.cli import run

    d = deployment
    _, server = d.biospace("space1", nodes=(d.first.url,))
    sent = [d.platform.send(d.first, heart_rate=60.0 + i) for i in range(5)]
    client = BiospaceClient(server.url, d.token)
    wait_for(lambda: len(read_since(client, "node1@space1", "P1", sent[0][1] - 1)) == 5)
    monkeypatch.setenv("HOTCOLD_TOKEN", d.token)
    out = d.tmp / "p1.csv"
    base = ["client", "export", "P1", "--biospace", server.url, "--since", "10m"]
    assert run([*base, "--out", str(out)]) == 0
    rows = list(csv.DictReader(out.open()))
    assert [int(r["seq"]) for r in rows] == [s for s, _ in sent]
    assert [float(r["heart_rate_bpm"]) for r in rows] == [60.0, 61.0, 62.0, 63.0, 64.0]
    assert rows[0]["ecg_mv"] == "0.1 0.9 -0.2" and rows[0]["body_position"] == "upright"
    pq = d.tmp / "p1.parquet"
    assert run([*base, "--format", "parquet", "--out", str(pq)]) == 0
    table = pd.read_parquet(pq)
    assert table["seq"].tolist() == [s for s, _ in sent]
    assert table["time"].tolist() == pytest.approx([t for _, t in sent], abs=1e-3)
    # nothing before --since, and a platform that no service offers is one clear line
    assert run([*base[:-1], str(sent[-1][1] + 1), "--out", str(out)]) == 0
    assert len(list(csv.DictReader(out.open()))) == 0
    capsys.readouterr()
    assert run(["client", "export", "P7", "--biospace", server.url]) == 2
    assert "no service in the federation offers platform 'P7'" in capsys.readouterr().err
    # a full disk (issue 18, item 7): one line, the earlier export intact, no temporary file
    import errno

    def listing() -> dict[str, bytes]:
        """The folder's files, less the live node's database (it checkpoints as it likes)."""
        files = [p for p in d.tmp.iterdir() if p.is_file() and ".db" not in p.name]
        return {p.name: p.read_bytes() for p in files}

    before = listing()
    assert {"p1.csv", "p1.parquet"} <= before.keys()

    def no_space(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", no_space)
    assert run([*base, "--out", str(out)]) == 2
    assert capsys.readouterr().err == f"hotcold: error: no space left on {out}\n"

    def half_written(self, path, **kwargs):
        Path(path).write_bytes(b"PAR1")  # what pyarrow wrote before the disk filled up
        no_space()

    monkeypatch.setattr(pd.DataFrame, "to_parquet", half_written)
    assert run([*base, "--format", "parquet", "--out", str(pq)]) == 2
    assert capsys.readouterr().err == f"hotcold: error: no space left on {pq}\n"
    assert listing() == before
