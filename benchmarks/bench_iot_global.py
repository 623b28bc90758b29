"""The global network's latencies, over real sockets on loopback.

Live stream: the time from a packet's UDP send to its arrival as an SSE event, read

* from the node's own stream (the baseline, measured in the same run),
* through a Biobot of a Biospace (one hop more),
* through a second Biospace federated with the first (two hops more),

reported as median and 95th percentile and as ratios to the baseline. Discovery: the time
from a node's start (its DNS-SD announcement) to its Biobot's service in the registry, and from
its stop (the goodbye) to the Biobot's retirement; stale: from a node's stop to the service
marked stale. Every loop is bounded in count and time.

Run: ``PYTHONPATH=src python benchmarks/bench_iot_global.py [N]`` (N packets, default 200).
"""

from __future__ import annotations

import secrets
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx

from hotcold.iot.biospace import BiospaceConfig, serve
from hotcold.iot.client import BiospaceClient
from hotcold.iot.keys import add_platform
from hotcold.iot.node import NodeConfig, start_node
from hotcold.iot.packet import Packet, Readings, encode
from hotcold.iot.sse import parse_lines


def wait_for(pred, timeout_s=20.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        v = pred()
        if v:
            return v
        time.sleep(0.005)
    raise TimeoutError("condition not met")


class Reader(threading.Thread):
    """Records the arrival time of each observation seq on one SSE stream."""

    def __init__(self, url, token, params=None):
        super().__init__(daemon=True)
        self.url, self.token, self.params = url, token, params
        self.arrived: dict[int, float] = {}
        self.ready = threading.Event()

    def run(self):
        h = {"Authorization": f"Bearer {self.token}"}
        with (
            httpx.Client(trust_env=False, timeout=httpx.Timeout(5, read=None)) as c,
            c.stream("GET", self.url, headers=h, params=self.params) as r,
        ):
            self.ready.set()
            for ev in parse_lines(r.iter_lines()):
                if ev.event == "observation":
                    self.arrived[ev.json()["seq"]] = time.perf_counter()


def main(n: int = 200) -> None:
    import socket

    tmp = Path(tempfile.mkdtemp())
    keys = tmp / "keys.json"
    key = add_platform(keys, "P1")
    realm = "b" + secrets.token_hex(5)
    node = start_node(NodeConfig(db=tmp / "node.db", keys=keys, node_id="n1", realm=realm))
    token = node.admin_token
    cfg = {"tokens": tmp / "node.db", "token": token, "realm": realm, "discovery": False,
           "announce": False}  # fmt: skip
    a_space, a = serve(BiospaceConfig(name="A", nodes=(node.url,), **cfg))
    b_space, b = serve(BiospaceConfig(name="B", peers=(a.url,), federation_s=0.2, **cfg))
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    seq = int(time.time() * 1000)

    def send():
        nonlocal seq
        seq += 1
        r = Readings(70.0, 97.0, 36.8, 14.0, 0.0, 5.0, 200.0, (0.1,), "upright")
        sock.sendto(encode(Packet("P1", seq, time.time(), r), key), node.udp_address)
        return seq, time.perf_counter()

    send()  # the platform becomes known
    sid = "n1@A"
    wait_for(lambda: any(s["things"] for s in BiospaceClient(b.url, token).services()))
    readers = {
        "node stream (baseline)": Reader(f"{node.url}/v1/stream", token, {"thing": "P1"}),
        "through a Biobot": Reader(f"{a.url}/v1/services/{sid}/stream", token, {"thing": "P1"}),
        "through a federated Biospace": Reader(
            f"{b.url}/v1/services/{sid}/stream", token, {"thing": "P1"}
        ),
    }
    for r in readers.values():
        r.start()
        r.ready.wait(5)
    time.sleep(0.5)
    sent = []
    for _ in range(n):  # 20 packets/s, ten times the platform's rate
        sent.append(send())
        time.sleep(0.05)
    last = sent[-1][0]
    wait_for(lambda: all(last in r.arrived for r in readers.values()), 10)
    print(f"live stream latency over {n} packets (UDP send -> SSE event), loopback:")
    base = None
    for name, r in readers.items():
        lat = sorted((r.arrived[s] - t) * 1000 for s, t in sent if s in r.arrived)
        med, p95 = statistics.median(lat), lat[int(0.95 * (len(lat) - 1))]
        base = base or med
        print(f"  {name:<30} median {med:6.2f} ms  p95 {p95:6.2f} ms  "
              f"received {len(lat)}/{n}  ratio to baseline {med / base:5.2f}")  # fmt: skip

    # discovery: a node started after the Biospace, then stopped
    d_space, d = serve(BiospaceConfig(name="D", tokens=tmp / "node.db", token=token, realm=realm,
                                      discovery=True, announce=False, health_s=0.2))  # fmt: skip
    time.sleep(1.0)
    import sqlite3

    from hotcold.iot.auth import TokenStore  # noqa: F401 - the second node shares the token

    TokenStore(tmp / "n2.db").close()
    with sqlite3.connect(tmp / "n2.db") as db:
        db.execute("ATTACH DATABASE ? AS s", (str(tmp / "node.db"),))
        db.execute("INSERT INTO tokens SELECT * FROM s.tokens")
    db.close()
    t0 = time.perf_counter()
    n2 = start_node(NodeConfig(db=tmp / "n2.db", keys=keys, node_id="n2", announce=True,
                               realm=realm))  # fmt: skip
    t_up = time.perf_counter()
    wait_for(lambda: "n2@D" in d_space.bots)
    t_found = time.perf_counter()
    wait_for(lambda: not d_space.bots["n2@D"][0].stale)
    t_live = time.perf_counter()
    t1 = time.perf_counter()
    n2.stop()
    t_down = time.perf_counter()
    wait_for(lambda: "n2@D" not in d_space.bots)
    t_gone = time.perf_counter()
    print("discovery (DNS-SD on loopback), times from the call that starts or stops the node:")
    print(f"  start_node returns (serving)             {1000 * (t_up - t0):7.1f} ms")
    print(f"  Biobot registered                        {1000 * (t_found - t0):7.1f} ms")
    print(f"  its service live (the node read)         {1000 * (t_live - t0):7.1f} ms")
    print(f"  node.stop returns (goodbye sent)         {1000 * (t_down - t1):7.1f} ms")
    print(f"  Biobot retired                           {1000 * (t_gone - t1):7.1f} ms")

    # stale: the first node goes away without a goodbye to the static Biospace A
    t2 = time.perf_counter()
    node.stop()
    t3 = time.perf_counter()
    wait_for(lambda: a_space.bots[sid][0].stale)
    t4 = time.perf_counter()
    print(f"stale (health check every {a_space.config.health_s} s), from the call that stops the "
          f"node: node.stop returns {1000 * (t3 - t2):.0f} ms, service stale "
          f"{1000 * (t4 - t2):.0f} ms")  # fmt: skip
    for s in (d, b, a):
        s.stop()


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200)
