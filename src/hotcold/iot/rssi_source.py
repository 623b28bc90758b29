"""The robot runtime's RSSI source from a sensor node's live stream (``--rssi node:URL``).

``NodeRssiSource`` implements ``hotcold.runtime.protocols.RssiSource``: a background thread
reads ``GET /v1/stream?thing=ID`` (server-sent events) with the token in the
``Authorization`` header, and ``poll`` hands over what arrived, oldest first, as ``Reading``
objects stamped on the runtime's clock at arrival. A gap in a platform's sequence numbers
becomes ``Reading(rssi_dbm=None)`` per missing packet (the packets were lost on the air), so the
controller sees losses as it does in the simulator. When the connection drops, the thread
reconnects with ``Last-Event-ID`` (nothing is skipped or repeated); when it has been down for
``lost_after_s``, or the node refuses the token, ``poll`` raises ``SourceLost``.

Spec form: ``node:http://127.0.0.1:8080`` or ``node:http://127.0.0.1:8080#P1`` (follow
platform P1; without it, the first platform heard); the token comes from the environment
(``HOTCOLD_NODE_TOKEN``, or a file named by ``HOTCOLD_NODE_TOKEN_FILE``), never from the spec.
"""

from __future__ import annotations

import json
import os
import threading
import time
from collections import deque
from collections.abc import Callable

from hotcold.errors import ConfigError
from hotcold.runtime.protocols import Reading, SourceLost

__all__ = ["NodeRssiSource"]

MAX_GAP = 20  # at most this many lost packets are reported for one gap


class NodeRssiSource:
    def __init__(
        self,
        url: str,
        token: str,
        *,
        thing: str | None = None,
        clock: Callable[[], float] = time.monotonic,
        lost_after_s: float = 5.0,
        verify=True,  # httpx's verify: an https node's CA (hotcold.iot.tls.client_verify)
    ) -> None:
        if not url.startswith(("http://", "https://")):
            raise ConfigError(f"node URL {url!r} must start with http:// or https://")
        if not token:
            raise ConfigError("a node token is required (HOTCOLD_NODE_TOKEN)")
        self.url = url.rstrip("/")
        self.thing = thing
        self._token = token
        self._verify = verify
        self._clock = clock
        self._lost_after = lost_after_s
        self._lock = threading.Lock()
        self._readings: deque[Reading] = deque(maxlen=10_000)
        self._last_id: int | None = None
        self._last_seq: int | None = None
        self._down_since: float | None = None
        self._fatal: str | None = None
        self._closing = threading.Event()
        self.connected = threading.Event()
        self.ever_connected = False  # the node's stream opened at least once
        self.last_error: str | None = None  # why the last attempt failed (for the report)
        self.finished = threading.Event()  # the reader thread has ended (closed, or refused)
        self._thread = threading.Thread(target=self._run, name="hotcold-node-rssi", daemon=True)
        self._thread.start()

    @classmethod
    def from_spec(cls, spec: str, token: str | None = None, **kwargs) -> NodeRssiSource:
        """``node:URL[#THING]``; the token from ``token`` or the environment."""
        if not spec.startswith("node:"):
            raise ConfigError(f"RSSI source {spec!r} is not node:URL")
        url, _, thing = spec[len("node:") :].partition("#")
        if token is None:
            token = os.environ.get("HOTCOLD_NODE_TOKEN")
            path = os.environ.get("HOTCOLD_NODE_TOKEN_FILE")
            if token is None and path:
                from hotcold.iot.relay import read_token_file

                token = read_token_file(path)
        return cls(url, token or "", thing=thing or None, **kwargs)

    # -- RssiSource ------------------------------------------------------------------------
    def poll(self, now_s: float) -> list[Reading]:
        with self._lock:
            out = list(self._readings)
            self._readings.clear()
            fatal, down = self._fatal, self._down_since
        if not out:
            if fatal is not None:
                raise SourceLost(fatal)
            if down is not None and self._clock() - down > self._lost_after:
                raise SourceLost(f"node {self.url} unreachable for {self._lost_after} s")
        return out

    def close(self) -> None:
        self._closing.set()
        self._thread.join(5.0)

    # -- the reader thread -----------------------------------------------------------------
    def _run(self) -> None:
        try:
            self._follow()
        finally:
            self.finished.set()

    def _follow(self) -> None:
        import httpx

        backoff = 0.1
        with httpx.Client(
            timeout=httpx.Timeout(10.0, read=30.0), verify=self._verify, trust_env=False
        ) as client:
            while not self._closing.is_set():
                headers = {"Authorization": f"Bearer {self._token}"}
                if self._last_id is not None:
                    headers["Last-Event-ID"] = str(self._last_id)
                params = {"thing": self.thing} if self.thing else {}
                try:
                    with client.stream(
                        "GET", self.url + "/v1/stream", headers=headers, params=params
                    ) as r:
                        if r.status_code in (401, 403):
                            with self._lock:
                                self._fatal = f"node {self.url} refused the token ({r.status_code})"
                            return
                        if r.status_code != 200:
                            raise httpx.HTTPError(f"status {r.status_code}")
                        with self._lock:
                            self._down_since = None
                        self.connected.set()
                        self.ever_connected = True
                        backoff = 0.1
                        self._read_events(r)
                except httpx.HTTPError as exc:
                    self.last_error = f"{type(exc).__name__}: {exc}" if str(exc) else repr(exc)
                self.connected.clear()
                with self._lock:
                    if self._down_since is None:
                        self._down_since = self._clock()
                self._closing.wait(backoff)
                backoff = min(backoff * 2, 1.0)

    def _read_events(self, response) -> None:
        data: list[str] = []
        event_id = None
        for line in response.iter_lines():
            if self._closing.is_set():
                return
            if line == "":
                if data:
                    self._on_event(event_id, "\n".join(data))
                data, event_id = [], None
            elif line.startswith("data:"):
                data.append(line[5:].lstrip(" "))
            elif line.startswith("id:"):
                event_id = line[3:].strip()

    def _on_event(self, event_id: str | None, data: str) -> None:
        ob = json.loads(data)
        if event_id is not None:
            self._last_id = int(event_id)
        if self.thing is None:
            self.thing = ob["thing"]
        if ob["thing"] != self.thing:
            return
        now = self._clock()
        seq = int(ob["seq"])
        new: list[Reading] = []
        if self._last_seq is not None:
            if seq <= self._last_seq:
                return
            for missing in range(max(self._last_seq + 1, seq - MAX_GAP), seq):
                new.append(Reading(time_s=now, rssi_dbm=None, seq=missing))
        self._last_seq = seq
        rssi = ob.get("rssi_dbm")
        new.append(Reading(time_s=now, rssi_dbm=None if rssi is None else float(rssi), seq=seq))
        with self._lock:
            self._readings.extend(new)
