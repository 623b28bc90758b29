"""Sensor node under load on loopback: many platforms at 2 Hz, 20 live SSE subscribers.

One node process (``hotcold node``, SQLite synchronous=FULL), one sender process (every
platform's signed packets on an even schedule over UDP) and, in this process, the subscribers
(raw HTTP/1.1 on asyncio, one connection each). Measured per phase:

- loss: packets sent vs. stored by the node vs. delivered to every subscriber, and the node's
  rejected counters (all must be 0 / equal for a phase to count as sustained);
- latency: broadcast (the packet's own timestamp, taken just before sending) -> arrival of the
  SSE event at a subscriber, p50 / p99 / max over all subscribers' events;
- the baseline of the same run: the same sender to a bare UDP receiver (no node), i.e. what the
  machine delivers with nothing to do per packet.

The main phase is ``--platforms`` (200) for ``--seconds`` (60); then, unless ``--no-ramp``,
phases of ``--ramp-seconds`` double the platform count from 2x upward until a phase loses a
packet or reaches ``--max-platforms``. Bounded in count and time; loopback only.

    python benchmarks/bench_node.py --seconds 20
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

SRC = Path(__file__).resolve().parents[1] / "src"
sys.path.insert(0, str(SRC))

from hotcold.iot import packet as pk  # noqa: E402
from hotcold.iot.keys import add_platform, load_keys  # noqa: E402
from hotcold.iot.vitals import VitalsGenerator  # noqa: E402

_TIME = re.compile(rb'"time":([0-9.]+)')
_SEQ = re.compile(rb'"seq":([0-9]+)')


def free_port(kind: int) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def cpu_s(pid: int) -> float:
    """User + system CPU time of a process so far [s] (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def sender(keys: dict, n: int, rate_hz: float, seconds: float, dest, out) -> None:
    """Send ``n`` platforms' packets at ``rate_hz`` each for ``seconds``; report the count."""
    gen = VitalsGenerator(1)
    pool = [gen.sample(0.5 * (i + 1)) for i in range(16)]  # readings reused (cost is encoding)
    ids = sorted(keys)[:n]
    seq0 = int(time.time() * 1000)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    total = int(n * rate_hz * seconds)
    interval = 1.0 / (n * rate_hz)
    start = time.perf_counter()
    sent = 0
    while sent < total:
        due = int((time.perf_counter() - start) / interval) + 1
        while sent < min(due, total):
            pid = ids[sent % n]
            p = pk.Packet(pid, seq0 + sent // n, time.time(), pool[sent % len(pool)])
            sock.sendto(pk.encode(p, keys[pid]), dest)
            sent += 1
        time.sleep(0.0005)
    out.put(sent)


async def subscriber(host: str, port: int, token: str, lat: list, counts: list, i: int, ready):
    reader, writer = await asyncio.open_connection(host, port)
    writer.write(
        f"GET /v1/stream HTTP/1.1\r\nHost: {host}\r\nAuthorization: Bearer {token}\r\n\r\n".encode()
    )
    await writer.drain()
    await reader.readuntil(b"\r\n\r\n")  # response headers (chunked body follows)
    ready.set()
    buf = b""
    try:
        while True:
            chunk = await reader.read(1 << 16)
            if not chunk:
                return
            now = time.time()
            buf += chunk
            *frames, buf = buf.split(b"\n\n")
            for f in frames:
                if b"event: observation" in f:
                    m = _TIME.search(f)
                    lat.append(now - float(m.group(1)))
                    counts[i] += 1
    finally:
        writer.close()


async def phase(url, token, keys, n, rate, seconds, subscribers, udp, node_pid) -> dict:
    host, port = url.removeprefix("http://").split(":")
    port = int(port)
    h = {"Authorization": f"Bearer {token}"}
    before = httpx.get(url + "/health", headers=h).json()
    lat: list[float] = []
    counts = [0] * subscribers
    readies = [asyncio.Event() for _ in range(subscribers)]
    tasks = [asyncio.create_task(subscriber(host, port, token, lat, counts, i, readies[i]))
             for i in range(subscribers)]  # fmt: skip
    await asyncio.wait_for(asyncio.gather(*(r.wait() for r in readies)), 10)
    await asyncio.sleep(0.3)
    q = mp.Queue()
    proc = mp.Process(target=sender, args=(keys, n, rate, seconds, ("127.0.0.1", udp), q))
    cpu0, load0 = cpu_s(node_pid), os.getloadavg()[0]
    proc.start()
    while proc.is_alive():
        await asyncio.sleep(0.2)
    sent = q.get(timeout=5)
    node_cpu = cpu_s(node_pid) - cpu0
    deadline = time.monotonic() + 10
    while min(counts) < sent and time.monotonic() < deadline:
        await asyncio.sleep(0.1)
    await asyncio.sleep(0.5)
    for t in tasks:
        t.cancel()
    await asyncio.gather(*tasks, return_exceptions=True)
    after = httpx.get(url + "/health", headers=h).json()
    lat.sort()
    rejected = {k: after["rejected"][k] - before["rejected"][k] for k in after["rejected"]}

    def q_ms(x: float) -> float:
        return 1000 * lat[min(len(lat) - 1, int(x * len(lat)))] if lat else float("nan")

    stored = after["stored"] - before["stored"]
    drops = [(h.get("udp") or {}).get("kernel_drops") for h in (before, after)]
    return {
        "platforms": n,
        "rate_pps": n * rate,
        "seconds": seconds,
        "sent": sent,
        "stored": stored,
        "delivered_min": min(counts),
        "delivered_max": max(counts),
        "rejected": sum(rejected.values()),
        # datagrams the kernel dropped on the node's full receive buffer (/health, Linux)
        "kernel_drops": None if None in drops else drops[1] - drops[0],
        "lossless": stored == sent and min(counts) == sent == max(counts),
        "p50_ms": q_ms(0.50),
        "p99_ms": q_ms(0.99),
        "max_ms": 1000 * lat[-1] if lat else float("nan"),
        "node_cpu_us_per_packet": 1e6 * node_cpu / max(sent, 1),
        "node_cpu_share": node_cpu / seconds,  # of one core, while the sender ran
        "load_avg_1min": load0,
    }


def baseline(keys, n, rate, seconds) -> dict:
    """The same sender to a bare UDP socket read in a loop: the machine's own ceiling."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.5)
    q = mp.Queue()
    proc = mp.Process(target=sender, args=(keys, n, rate, seconds, sock.getsockname(), q))
    proc.start()
    got = 0
    while True:
        try:
            sock.recv(2048)
            got += 1
        except TimeoutError:
            if not proc.is_alive():
                break
    sent = q.get(timeout=5)
    return {"platforms": n, "sent": sent, "received": got}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--platforms", type=int, default=200)
    ap.add_argument("--rate", type=float, default=2.0, help="packets/s per platform")
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--subscribers", type=int, default=20)
    ap.add_argument("--ramp-seconds", type=float, default=10.0)
    ap.add_argument("--max-platforms", type=int, default=3200)
    ap.add_argument("--no-ramp", action="store_true")
    ap.add_argument("--json", type=Path, help="also write the results here")
    args, _ = ap.parse_known_args()
    if not (1 <= args.platforms <= args.max_platforms <= 10_000 and 0 < args.seconds <= 600):
        ap.error("platforms in [1, max-platforms <= 10000], seconds in (0, 600]")

    tmp = Path(tempfile.mkdtemp(prefix="hotcold-bench-node-"))
    for i in range(args.max_platforms):
        add_platform(tmp / "keys.json", f"P{i:05d}")
    keys = load_keys(tmp / "keys.json")
    udp, http = free_port(socket.SOCK_DGRAM), free_port(socket.SOCK_STREAM)
    url = f"http://127.0.0.1:{http}"
    env = dict(os.environ, PYTHONPATH=str(SRC))
    node = subprocess.Popen(
        [sys.executable, "-m", "hotcold", "node", "--listen-udp", f"127.0.0.1:{udp}",
         "--http", f"127.0.0.1:{http}", "--db", str(tmp / "node.db"), "--keys",
         str(tmp / "keys.json"), "--admin-token-file", str(tmp / "admin"),
         # every subscriber reads with the admin token: one stream each
         "--max-streams-per-token", str(max(1, args.subscribers))],
        env=env, stdout=subprocess.DEVNULL,
    )  # fmt: skip
    results: dict = {"cpus": os.cpu_count(), "load_avg_1min": os.getloadavg()[0], "phases": []}
    try:
        deadline = time.monotonic() + 30
        while not (tmp / "admin").exists() or not (tmp / "admin").read_text().strip():
            if time.monotonic() > deadline or node.poll() is not None:
                raise SystemExit("the node did not start")
            time.sleep(0.1)
        token = (tmp / "admin").read_text().strip()
        time.sleep(0.5)
        results["baseline"] = baseline(keys, args.platforms, args.rate, min(args.seconds, 10))
        b = results["baseline"]
        print(f"baseline: bare UDP receiver, {b['platforms']} platforms: "
              f"{b['received']}/{b['sent']} packets received")  # fmt: skip
        plan = [(args.platforms, args.seconds)]
        if not args.no_ramp:
            n = args.platforms * 2
            while n <= args.max_platforms:
                plan.append((n, args.ramp_seconds))
                n *= 2
        print(f"{'platforms':>9} {'pkt/s':>6} {'s':>4} {'sent':>7} {'stored':>7} "
              f"{'min del.':>8} {'rej.':>4} {'drops':>5} {'p50 ms':>7} {'p99 ms':>7} {'max ms':>7} "
              f"{'node CPU':>8} {'us/pkt':>6} {'load':>5}")  # fmt: skip
        sustained = 0
        for n, secs in plan:
            r = asyncio.run(
                phase(url, token, keys, n, args.rate, secs, args.subscribers, udp, node.pid)
            )
            results["phases"].append(r)
            print(f"{n:>9} {r['rate_pps']:>6.0f} {secs:>4.0f} {r['sent']:>7} {r['stored']:>7} "
                  f"{r['delivered_min']:>8} {r['rejected']:>4} {str(r['kernel_drops']):>5} "
                  f"{r['p50_ms']:>7.1f} "
                  f"{r['p99_ms']:>7.1f} {r['max_ms']:>7.1f} {r['node_cpu_share']:>8.0%} "
                  f"{r['node_cpu_us_per_packet']:>6.0f} {r['load_avg_1min']:>5.1f}",
                  flush=True)  # fmt: skip
            if not r["lossless"]:
                break
            sustained = n
        results["largest_lossless_platforms"] = sustained
        print(f"largest platform count sustained without loss: {sustained} "
              f"({args.subscribers} subscribers, {os.cpu_count()} CPUs, "
              f"load average {results['load_avg_1min']:.1f} at start)")  # fmt: skip
    finally:
        node.send_signal(signal.SIGTERM)
        node.wait(10)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
