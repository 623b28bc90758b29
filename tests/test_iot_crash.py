"""Kill the node process (SIGKILL) mid-stream and restart it: nothing it accepted is lost or
stored twice, and it goes on where it stopped."""

from __future__ import annotations

import os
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

from hotcold.iot.keys import add_platform, load_keys
from iot_helpers import Sender, SSEReader, auth, wait_until

SRC = str(Path(__file__).resolve().parents[1] / "src")


def free_port(kind: int) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(tmp: Path, udp: int, http: int) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=SRC + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, "-m", "hotcold", "node", "--listen-udp", f"127.0.0.1:{udp}",
           "--http", f"127.0.0.1:{http}", "--db", str(tmp / "node.db"), "--keys",
           str(tmp / "keys.json"), "--admin-token-file", str(tmp / "admin")]  # fmt: skip
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    return proc


def wait_ready(url: str, tmp: Path, proc: subprocess.Popen) -> str:
    def up() -> bool:
        assert proc.poll() is None, proc.stdout.read().decode()
        if not (tmp / "admin").exists():
            return False
        try:
            token = (tmp / "admin").read_text().strip()
            return httpx.get(url + "/health", headers=auth(token), timeout=1).status_code == 200
        except httpx.HTTPError:
            return False

    wait_until(up, 30, "the node process")
    return (tmp / "admin").read_text().strip()


def test_sigkill_mid_stream_loses_and_duplicates_nothing(tmp_path) -> None:
    add_platform(tmp_path / "keys.json", "P1")
    key = load_keys(tmp_path / "keys.json")["P1"]
    udp, http = free_port(socket.SOCK_DGRAM), free_port(socket.SOCK_STREAM)
    url = f"http://127.0.0.1:{http}"
    proc = start(tmp_path, udp, http)
    try:
        token = wait_ready(url, tmp_path, proc)
        sender = Sender("P1", key, ("127.0.0.1", udp), seq=1)
        stop = threading.Event()
        sent: list[int] = []

        def broadcast() -> None:  # 200 packets/s until told to stop (bounded: 60 s)
            deadline = time.monotonic() + 60
            while not stop.is_set() and time.monotonic() < deadline:
                sent.extend(sender.send(1))
                time.sleep(0.005)

        thread = threading.Thread(target=broadcast, daemon=True)
        thread.start()
        reader = SSEReader(url, token)
        wait_until(lambda: len(reader.events) >= 150, 15, "150 streamed observations")
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        seen = {e[2]["seq"] for e in reader.events}  # accepted: streamed after commit
        reader.close()
        replay = sender.datagram(seq=min(seen))  # an accepted packet, sent again

        proc = start(tmp_path, udp, http)
        wait_ready(url, tmp_path, proc)

        # the broadcast goes on until the restarted node has stored 100 past the kill (what
        # was sent while it was down is lost: under load the restart took long enough for
        # 100 packets, and the node stored almost none after it)
        def latest_seq() -> int:
            r = httpx.get(url + "/v1/things/P1/latest", headers=auth(token), timeout=10)
            return r.json()["seq"] if r.status_code == 200 else -1

        wait_until(lambda: latest_seq() > max(seen) + 100, 20, "the restarted node to store on")
        sender.raw(replay)
        stop.set()
        thread.join(5)
        wait_until(
            lambda: (
                httpx.get(url + "/health", headers=auth(token)).json()["rejected"]["replayed"] == 1
            ),
            5,
            "the replay to be counted",
        )
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)

    db = sqlite3.connect(tmp_path / "node.db")
    rows = db.execute("SELECT id, seq FROM observations WHERE thing = 'P1' ORDER BY id").fetchall()
    seqs = [s for _, s in rows]
    assert seen <= set(seqs)  # nothing accepted before the kill is lost
    assert len(seqs) == len(set(seqs))  # nothing is stored twice
    assert seqs == sorted(seqs)  # ids follow the platform's order, across the restart
    assert max(seqs) > max(seen) + 100  # and the restarted node went on storing


@pytest.mark.parametrize(("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 0)])
def test_ctrl_c_and_sigterm_end_open_streams_cleanly(sig, status, tmp_path) -> None:
    """Stopping `hotcold node` with a client on /v1/stream ends the client's response
    cleanly (not cut at the server's shutdown timeout) and logs no traceback."""
    add_platform(tmp_path / "keys.json", "P1")
    udp, http = free_port(socket.SOCK_DGRAM), free_port(socket.SOCK_STREAM)
    url = f"http://127.0.0.1:{http}"
    proc = start(tmp_path, udp, http)
    outcome: dict = {}
    opened = threading.Event()
    try:
        token = wait_ready(url, tmp_path, proc)

        def read() -> None:
            try:
                with httpx.stream("GET", url + "/v1/stream", headers=auth(token), timeout=30) as r:
                    for _ in r.iter_lines():
                        opened.set()
                outcome["end"] = "complete"
            except httpx.HTTPError as exc:
                outcome["end"] = repr(exc)

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        assert opened.wait(10)
        proc.send_signal(sig)
        assert proc.wait(10) == status
        reader.join(10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    log = proc.stdout.read().decode()
    assert outcome.get("end") == "complete", log
    assert "Traceback" not in log and "ERROR" not in log, log
