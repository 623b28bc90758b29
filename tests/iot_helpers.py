"""Shared pieces of the IoT tests: keys, a node on loopback, a packet sender, an SSE reader."""

from __future__ import annotations

import json
import socket
import threading
import time

import httpx

from hotcold.iot import packet as pk
from hotcold.iot.vitals import VitalsGenerator

KEY1 = bytes(range(32))
KEY2 = bytes(range(32, 64))
KEYS = {"P1": KEY1, "P2": KEY2}


def auth(token: str) -> dict:
    return {"Authorization": f"Bearer {token}"}


class Sender:
    """Signed packets of one platform with consecutive seqs, sent over a real UDP socket."""

    def __init__(self, platform_id: str, key: bytes, dest, seq: int = 1000, seed: int = 0):
        self.platform_id, self.key, self.dest, self.seq = platform_id, key, dest, seq
        self.vitals = VitalsGenerator(seed)
        self.t = 0.0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def datagram(self, seq: int | None = None) -> bytes:
        if seq is None:
            seq, self.seq = self.seq, self.seq + 1
        self.t += 0.5
        p = pk.Packet(self.platform_id, seq, time.time(), self.vitals.sample(self.t))
        return pk.encode(p, self.key)

    def send(self, n: int = 1, gap_s: float = 0.0) -> list[int]:
        seqs = []
        for _ in range(n):
            seqs.append(self.seq)
            self.sock.sendto(self.datagram(), self.dest)
            if gap_s:
                time.sleep(gap_s)
        return seqs

    def raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.dest)


def wait_until(cond, timeout_s: float = 10.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


def health(url: str, token: str) -> dict:
    return httpx.get(url + "/health", headers=auth(token), timeout=5).json()


class SSEReader:
    """Reads a node's /v1/stream in a thread; ``events`` holds (arrival time, id, observation)."""

    def __init__(self, url: str, token: str, last_event_id: int | None = None, thing=None):
        self.events: list[tuple[float, int, dict]] = []
        self.comments: list[str] = []
        self.status: int | None = None
        self.connected = threading.Event()
        self._stop = threading.Event()
        headers = auth(token)
        if last_event_id is not None:
            headers["Last-Event-ID"] = str(last_event_id)
        params = {"thing": thing} if thing else {}
        self._args = (url + "/v1/stream", headers, params)
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        if not self.connected.wait(10):
            raise AssertionError("the stream did not open")

    def _run(self) -> None:
        url, headers, params = self._args
        try:
            with httpx.stream("GET", url, headers=headers, params=params, timeout=30) as r:
                self.status = r.status_code
                event_id, data = None, []
                for line in r.iter_lines():
                    if line.startswith(":"):
                        self.comments.append(line[1:].strip())
                        self.connected.set()
                    elif line.startswith("id:"):
                        event_id = int(line[3:])
                    elif line.startswith("data:"):
                        data.append(line[5:].strip())
                    elif line == "" and data:
                        self.events.append((time.time(), event_id, json.loads("".join(data))))
                        event_id, data = None, []
                    if self._stop.is_set():
                        return
        except httpx.HTTPError:
            pass
        finally:
            self.connected.set()

    @property
    def ids(self) -> list[int]:
        return [e[1] for e in self.events]

    def close(self) -> None:
        self._stop.set()
