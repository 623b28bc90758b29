"""The sensor node: receives the platforms' packets, stores them, streams and serves them.

Data path of one datagram (all on the node's event loop except the database write)::

    UDP datagram ─ packet.decode (size, header, HMAC, body) ─ replay/order check
        ─ RSSI + positions (rssi.RssiProvider) ─ batch ─ store.insert (one transaction, on
        the writer thread) ─ hub.publish (SSE subscribers) ─ relays

A reading is *accepted* once its batch is committed; only accepted readings are streamed,
served or relayed, so a crash loses nothing that anybody has seen. Rejected datagrams are
counted by reason (``errors.REJECT_REASONS``) and never raise out of the receive path.

Starting a node in-process (tests, ``hotcold demo``)::

    from hotcold.iot.node import NodeConfig, start_node
    node = start_node(NodeConfig(db="node.db", keys="keys.json"))   # ports chosen by the OS
    node.url, node.udp_address, node.admin_token   # http://127.0.0.1:PORT, (host, port), hct_...
    node.stop()

``await serve(config)`` runs the same node on the caller's event loop.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import socket
import threading
import time
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from hotcold.errors import ConfigError
from hotcold.iot import packet as pk
from hotcold.iot.auth import REVALIDATE_S, TokenStore
from hotcold.iot.errors import REJECT_REASONS, PacketError
from hotcold.iot.files import WriteFailed
from hotcold.iot.hub import Hub, sse_frame
from hotcold.iot.keys import load_keys
from hotcold.iot.limits import DEFAULT_STREAMS_PER_TOKEN, StreamCap
from hotcold.iot.rssi import NoRssi, RssiProvider
from hotcold.iot.store import Observation, ObservationStore, SqliteStore
from hotcold.iot.udpstats import UDP_RCVBUF

__all__ = ["NodeConfig", "RunningNode", "SensorNode", "serve", "start_node"]

log = logging.getLogger("hotcold.iot.node")
RECENT_SEQS = 256  # per platform: recently accepted seqs, to tell a replay from reordering
#: a seq may be at most this far ahead of the node's clock in ms (a platform's seq starts at
#: its Unix time in ms and grows slower than the clock; a day allows for a wrong clock)
SEQ_AHEAD_MS = 86_400_000
#: a restarted counter: this many consecutive, authenticated, never-seen seqs, more than
#: RECENT_SEQS below the newest accepted one, start a new epoch of the platform
RESTART_CONFIRM = 3


def seq_limit(now: float) -> int:
    """The highest seq a node accepts at Unix time ``now`` (``SEQ_AHEAD_MS`` ahead)."""
    return int(now * 1000) + SEQ_AHEAD_MS


@dataclass
class NodeConfig:
    """Everything a node needs. ``keys``: a key file path or a dict platform id -> key.
    Port 0 lets the OS choose (see ``RunningNode.url`` / ``udp_address``)."""

    db: str | Path
    keys: str | Path | dict
    node_id: str = "node"
    udp_host: str = "127.0.0.1"
    udp_port: int = 0
    http_host: str = "127.0.0.1"
    http_port: int = 0
    rssi: RssiProvider | None = None
    heartbeat_s: float = 15.0  # SSE comment heartbeat period [s]
    synchronous: str = "FULL"  # SQLite: FULL survives a power cut, NORMAL a process crash
    relays: list = field(default_factory=list)  # relay.RelayConfig: upstream nodes
    announce: bool = False  # announce the REST API by DNS-SD (hotcold.iot.discovery), loopback
    realm: str = "hotcold"  # the DNS-SD realm of the announcement
    revalidate_s: float = REVALIDATE_S  # period of the check of every open stream's token [s]
    deployment_key: bytes | None = None  # proves to a Biospace that the node is the deployment's
    tls_cert: Path | None = None  # serve HTTPS with this PEM certificate (iot.tls) ...
    tls_key: Path | None = None  # ... and its key; both or neither
    max_streams_per_token: int = DEFAULT_STREAMS_PER_TOKEN  # open /v1/stream per token
    udp_rcvbuf: int = UDP_RCVBUF  # the UDP socket's receive buffer asked for [bytes]


class SensorNode:
    """The node's state and receive path, independent of the HTTP server."""

    def __init__(
        self,
        node_id: str,
        store: ObservationStore,
        tokens: TokenStore,
        keys: dict[str, bytes],
        rssi: RssiProvider | None = None,
        heartbeat_s: float = 15.0,
        max_streams_per_token: int = DEFAULT_STREAMS_PER_TOKEN,
    ) -> None:
        self.node_id = node_id
        self.streams = StreamCap(max_streams_per_token)  # open streams per token
        self.store = store
        self.tokens = tokens
        self.keys = dict(keys)
        self.rssi = rssi if rssi is not None else NoRssi()
        self.heartbeat_s = heartbeat_s
        self.rejected = dict.fromkeys(REJECT_REASONS, 0)
        self.accepted = 0
        self.store_failures = 0  # observations whose batch could not be committed
        self._store_failure_logged_at = -float("inf")
        self.relays: list = []
        self.deployment_key: bytes | None = None  # set by serve (trust: GET /v1/prove)
        self.prove_address = ""
        self.udp_socket: socket.socket | None = None  # the bound receiver (set by serve)
        self.hub: Hub | None = None  # made on the loop in start()
        self._last_seq: dict[str, int] = store.max_seqs()  # the newest epoch's newest seq
        self._max_seq: dict[str, int] = dict(self._last_seq)  # the highest ever stored
        self.last_seen: dict[str, float] = {t.thing: t.last_seen for t in store.things()}
        self.stored = store.count()
        self._recent: dict[str, deque] = {}
        self._restarts: dict[str, tuple[int, int]] = {}  # platform -> (first seq, count)
        self.restarts = 0  # counters restarted (new epochs accepted)
        self._pending: list[Observation] = []
        self._flushing = False
        self._writer = ThreadPoolExecutor(1, thread_name_prefix="hotcold-store")
        self._validator = ThreadPoolExecutor(1, thread_name_prefix="hotcold-validate")
        self._loop: asyncio.AbstractEventLoop | None = None
        self._idle = asyncio.Event()

    # -- receive path ------------------------------------------------------------------
    def on_datagram(self, data: bytes, received: float | None = None) -> None:
        """Handle one datagram; never raises (a rejection is counted)."""
        received = time.time() if received is None else received
        try:
            p = pk.decode(data, self.keys)
            self._check_order(p, received)
            rssi, robot, target = self.rssi.measure(p.platform_id, received)
        except PacketError as exc:
            self.rejected[exc.reason] += 1
            return
        except Exception:  # noqa: BLE001 - a broken RSSI provider must not stop the node
            log.exception("receive path failed on a datagram; it is dropped")
            self.rejected["malformed"] += 1
            return
        self._accept_seq(p)
        ob = Observation(
            thing=p.platform_id,
            seq=p.seq,
            time=p.time,
            received=received,
            rssi_dbm=rssi,
            readings=p.readings.as_dict(),
            robot=robot,
            target=target,
            verified_by=self.node_id,  # its HMAC was checked here (pk.decode)
        )
        self.submit([ob])

    def _check_order(self, p: pk.Packet, now: float) -> None:
        """Refuse a replay, a late packet and a seq too far ahead; accept the restart of a
        platform's counter (see docs/iot.md, "Sequence numbers and restarts")."""
        pid = p.platform_id
        if p.seq > seq_limit(now):
            raise PacketError("seq_ahead", f"seq {p.seq} of {pid} is beyond the node's clock")
        last = self._last_seq.get(pid)
        if last is None or p.seq > last:
            # after a restart of its counter, a platform's older epoch lies above: a replay
            # from there must not lift the newest seq back into it
            if p.seq <= self._max_seq.get(pid, -1) and self.store.has_seq(pid, p.seq):
                raise PacketError("replayed", f"seq {p.seq} of {pid} was accepted already")
            self._restarts.pop(pid, None)
            return
        recent = self._recent.get(pid)
        if (recent is not None and p.seq in recent) or self.store.has_seq(pid, p.seq):
            raise PacketError("replayed", f"seq {p.seq} of {pid} was accepted already")
        if last - p.seq > RECENT_SEQS:  # not a late packet: perhaps a restarted counter
            start, n = self._restarts.get(pid, (p.seq, 0))
            n = n + 1 if p.seq == start + n else 1
            start = start if n > 1 else p.seq
            if n >= RESTART_CONFIRM:  # a new epoch: this packet is its first accepted one
                del self._restarts[pid]
                self._recent.pop(pid, None)
                self.restarts += 1
                log.warning("platform %s restarted its counter: seq %d after %d", pid, p.seq,
                            last)  # fmt: skip
                return
            self._restarts[pid] = (start, n)
        raise PacketError("out_of_order", f"seq {p.seq} of {pid} is below {last}")

    def _accept_seq(self, p: pk.Packet) -> None:
        self._last_seq[p.platform_id] = p.seq
        if p.seq > self._max_seq.get(p.platform_id, -1):
            self._max_seq[p.platform_id] = p.seq
        recent = self._recent.get(p.platform_id)
        if recent is None:
            recent = self._recent[p.platform_id] = deque(maxlen=RECENT_SEQS)
        recent.append(p.seq)

    def submit(self, observations: list[Observation], done: asyncio.Future | None = None) -> None:
        """Queue observations for the next committed batch (on the loop); ``done`` (if given)
        receives the newly stored ones once their batch is committed."""
        self._pending.append((observations, done))
        if not self._flushing:
            self._flushing = True
            self._idle.clear()
            asyncio.get_running_loop().create_task(self._flush())

    async def _flush(self) -> None:
        loop = asyncio.get_running_loop()
        try:
            while self._pending:
                items, self._pending = self._pending, []
                batch = [ob for obs, _ in items for ob in obs]
                try:
                    stored, frames = await loop.run_in_executor(
                        self._writer, self._insert_and_frame, batch
                    )
                except Exception as exc:  # noqa: BLE001 - e.g. a full disk: not accepted
                    self.store_failures += len(batch)
                    self._report_store_failure(exc, len(batch))
                    for _, done in items:
                        if done is not None and not done.done():
                            done.set_exception(exc)
                    continue
                self._published(stored, frames)
                by_key = {(ob.thing, ob.seq): ob for ob in stored}
                for obs, done in items:
                    if done is None or done.done():
                        continue
                    mine = [
                        by_key.pop((ob.thing, ob.seq)) for ob in obs if (ob.thing, ob.seq) in by_key
                    ]
                    done.set_result(mine)
        finally:
            self._flushing = False
            self._idle.set()

    STORE_FAILURE_LOG_S = 10.0  # a failing store is logged at most once in this period [s]

    def _report_store_failure(self, exc: Exception, n: int) -> None:
        """Log a batch the store refused: a full disk as one line (``no space left on
        PATH``), anything else with its traceback; while it keeps failing, once per
        ``STORE_FAILURE_LOG_S`` with the count since (``/health``'s ``store_failures``)."""
        now = time.monotonic()
        if now - self._store_failure_logged_at < self.STORE_FAILURE_LOG_S:
            return
        self._store_failure_logged_at = now
        what = f"{n} observation{'' if n == 1 else 's'}"
        total = f" ({self.store_failures} refused since start)"
        if isinstance(exc, WriteFailed):
            log.error("could not store %s: %s%s", what, exc, total)
        else:
            log.error("could not store %s%s", what, total, exc_info=exc)

    async def insert(self, observations: list[Observation]) -> list[Observation]:
        """Store observations from elsewhere (ingest) in the same batches as the receive path;
        return the newly stored ones (published to the stream) once committed."""
        done = asyncio.get_running_loop().create_future()
        self.submit(list(observations), done)
        return await done

    def _insert_and_frame(self, batch: list[Observation]) -> tuple[list, list]:
        """Store a batch and serialise its SSE frames, on the writer thread: 1000 frames cost
        120 ms of CPU, which the event loop must not spend in one piece."""
        stored = self.store.insert(batch)
        return stored, [sse_frame(ob) for ob in stored]

    def _published(self, stored: list[Observation], frames: list | None = None) -> None:
        self.accepted += len(stored)
        self.stored += len(stored)
        for ob in stored:
            if ob.received > self.last_seen.get(ob.thing, float("-inf")):
                self.last_seen[ob.thing] = ob.received
        self.hub.publish(stored, frames)

    async def drain(self) -> None:
        """Wait until every queued observation is committed and published."""
        while self._flushing:
            await self._idle.wait()

    async def read(self, fn, *args, **kwargs):
        """Run a store read off the loop."""
        loop = asyncio.get_running_loop()
        return await loop.run_in_executor(None, lambda: fn(*args, **kwargs))

    async def validate(self, fn, *args):
        """Run a request's heavy validation off the loop, one request at a time (so that
        several large requests share one worker, and the loop keeps its share of the CPU)."""
        loop = asyncio.get_running_loop()
        return await loop.run_in_executor(self._validator, fn, *args)

    def start(self) -> None:
        self._loop = asyncio.get_running_loop()
        self.hub = Hub()
        self._idle = asyncio.Event()
        self._idle.set()

    def close(self) -> None:
        self._writer.shutdown(wait=True)
        self._validator.shutdown(wait=True)


class _Datagrams(asyncio.DatagramProtocol):
    def __init__(self, node: SensorNode) -> None:
        self.node = node

    def datagram_received(self, data: bytes, addr) -> None:
        self.node.on_datagram(data)

    def error_received(self, exc: Exception) -> None:  # ICMP errors on a UDP socket
        log.debug("UDP error: %s", exc)


def _bind(
    kind: int, host: str, port: int, option: str = "--http", rcvbuf: int = UDP_RCVBUF
) -> socket.socket:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    # proto given: asyncio sets TCP_NODELAY only on sockets whose proto is IPPROTO_TCP (an
    # accepted socket inherits it), and without it every response waits ~40 ms (Nagle and
    # delayed ACK on the header/body pair)
    proto = socket.IPPROTO_TCP if kind == socket.SOCK_STREAM else socket.IPPROTO_UDP
    sock = socket.socket(family, kind, proto)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    if kind == socket.SOCK_DGRAM:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise ConfigError(
            f"{option}: cannot listen on {host}:{port}: {exc.strerror or exc}"
        ) from None
    sock.setblocking(False)
    return sock


@dataclass
class _Bound:
    node: SensorNode
    udp_address: tuple[str, int]
    http_address: tuple[str, int]
    admin_token: str | None
    scheme: str = "http"


async def serve(
    config: NodeConfig,
    *,
    started: asyncio.Future | None = None,
    stop: asyncio.Event | None = None,
) -> None:
    """Run a node on the running loop until ``stop`` is set (or the task is cancelled).

    ``started`` (if given) receives a ``_Bound`` with the node, the bound addresses and the
    admin token created on first start (None when the database had tokens already).
    """
    import uvicorn

    from hotcold.iot.api import build_app
    from hotcold.iot.relay import Relay
    from hotcold.iot.tls import server_options

    tls = server_options(config.tls_cert, config.tls_key)  # a bad file: before anything is made
    StreamCap(config.max_streams_per_token)  # a bad cap: refused before anything is made
    scheme = "https" if tls else "http"
    keys = config.keys if isinstance(config.keys, dict) else load_keys(config.keys)
    if config.announce:
        from hotcold.iot.discovery import check_name

        check_name("realm", config.realm)
    # the sockets first: a busy port is refused before the database (and an admin token that
    # would never be shown) is created
    if (
        isinstance(config.udp_rcvbuf, bool)
        or not isinstance(config.udp_rcvbuf, int)
        or not (1024 <= config.udp_rcvbuf <= 1 << 30)
    ):
        raise ConfigError(f"udp_rcvbuf: must be 1024 to 2**30 bytes, got {config.udp_rcvbuf!r}")
    udp = _bind(socket.SOCK_DGRAM, config.udp_host, config.udp_port, "--listen-udp",
                config.udp_rcvbuf)  # fmt: skip
    try:
        tcp = _bind(socket.SOCK_STREAM, config.http_host, config.http_port, "--http")
    except BaseException:
        udp.close()
        raise
    try:
        store = SqliteStore(config.db, synchronous=config.synchronous)
    except BaseException:
        udp.close()
        tcp.close()
        raise
    tokens = TokenStore(config.db)
    admin = tokens.ensure_admin()
    node = SensorNode(
        config.node_id, store, tokens, keys, config.rssi, config.heartbeat_s,
        config.max_streams_per_token,
    )  # fmt: skip
    node.start()
    loop = asyncio.get_running_loop()
    transport, _ = await loop.create_datagram_endpoint(lambda: _Datagrams(node), sock=udp)
    node.deployment_key = config.deployment_key
    node.udp_socket = udp
    host = "127.0.0.1" if config.http_host in ("0.0.0.0", "") else config.http_host
    node.prove_address = f"{host}:{tcp.getsockname()[1]}"  # as announced (trust.proof)
    app = build_app(node)
    server = uvicorn.Server(
        uvicorn.Config(
            app,
            log_level="warning",
            access_log=False,
            lifespan="off",
            timeout_graceful_shutdown=1,
            **tls,
        )
    )
    # the node's shutdown is this function's: drain, end the open streams, then the server.
    # uvicorn would take Ctrl-C and SIGTERM itself and start the server's shutdown first,
    # cutting the streams at its timeout (``install_signal_handlers`` for uvicorn < 0.29,
    # ``capture_signals`` since)
    server.install_signal_handlers = lambda: None  # type: ignore[method-assign]
    server.capture_signals = contextlib.nullcontext  # type: ignore[method-assign]
    serving = loop.create_task(server.serve(sockets=[tcp]))
    relays = [Relay(node, rc) for rc in config.relays]
    relay_tasks = [loop.create_task(r.run()) for r in relays]
    relay_tasks.append(loop.create_task(node.hub.run_heartbeat(config.heartbeat_s)))
    relay_tasks.append(
        loop.create_task(node.hub.run_revalidation(tokens.invalid, config.revalidate_s))
    )
    announcement = None
    node.relays = relays
    try:
        while not server.started:
            if serving.done():
                serving.result()
            await asyncio.sleep(0.01)
        if started is not None and not started.done():
            started.set_result(
                _Bound(node, udp.getsockname()[:2], tcp.getsockname()[:2], admin, scheme)
            )
        if config.announce:  # serving already; DNS-SD probing takes about 2 s
            announcement = await _announce(config, tcp.getsockname()[1])
        if stop is None:
            await asyncio.Event().wait()
        else:
            await stop.wait()
    finally:
        if announcement is not None:
            await asyncio.to_thread(announcement.close)  # the goodbye, before the API goes
        transport.close()
        for t in relay_tasks:
            t.cancel()
        await asyncio.gather(*relay_tasks, return_exceptions=True)
        await node.drain()
        node.hub.close()  # open streams end after their last frames
        server.should_exit = True
        await asyncio.gather(serving, return_exceptions=True)
        tcp.close()
        node.close()
        store.close()
        tokens.close()


async def _announce(config: NodeConfig, port: int):
    """Announce the node's REST API as ``_hotcold-node._tcp`` (loopback DNS-SD by default);
    None, with a warning, where that fails (e.g. the name is taken in the realm)."""
    from hotcold.iot.discovery import NODE_SERVICE, Announcement

    host = "127.0.0.1" if config.http_host in ("0.0.0.0", "") else config.http_host
    try:
        return await asyncio.to_thread(
            Announcement,
            NODE_SERVICE,
            config.node_id,
            port,
            host=host,
            realm=config.realm,
            scheme="https" if config.tls_cert is not None else "http",
        )
    except Exception as exc:  # noqa: BLE001 - the node serves on without being announced
        log.warning("DNS-SD announcement of node %s failed: %s", config.node_id, exc)
        return None


class RunningNode:
    """A node running on its own event loop in a background thread (see :func:`start_node`)."""

    def __init__(self, config: NodeConfig, timeout_s: float = 30.0) -> None:
        self.config = config
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._bound: _Bound | None = None
        self._thread = threading.Thread(target=self._run, name="hotcold-node", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout_s):
            raise TimeoutError("the node did not start")
        if self._error is not None:
            raise self._error

    def _run(self) -> None:
        async def main() -> None:
            self._loop = asyncio.get_running_loop()
            self._stop = asyncio.Event()
            started = self._loop.create_future()
            task = self._loop.create_task(serve(self.config, started=started, stop=self._stop))
            done, _ = await asyncio.wait({started, task}, return_when=asyncio.FIRST_COMPLETED)
            if started.done():
                self._bound = started.result()
            else:
                self._error = task.exception() or RuntimeError("the node stopped at start")
            self._ready.set()
            await asyncio.gather(task, return_exceptions=True)

        try:
            asyncio.run(main())
        except BaseException as exc:  # noqa: BLE001 - reported to the starting thread
            self._error = exc
            self._ready.set()

    @property
    def node(self) -> SensorNode:
        return self._bound.node

    @property
    def udp_address(self) -> tuple[str, int]:
        return self._bound.udp_address

    @property
    def http_address(self) -> tuple[str, int]:
        return self._bound.http_address

    @property
    def url(self) -> str:
        host, port = self._bound.http_address
        return f"{self._bound.scheme}://{host}:{port}"

    @property
    def admin_token(self) -> str | None:
        return self._bound.admin_token

    def call(self, coro_fn, *args, timeout_s: float = 30.0):
        """Run ``coro_fn(*args)`` on the node's loop and return its result."""
        return asyncio.run_coroutine_threadsafe(coro_fn(*args), self._loop).result(timeout_s)

    def stop(self, timeout_s: float = 30.0) -> None:
        if self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._stop.set)
            self._thread.join(timeout_s)

    def __enter__(self) -> RunningNode:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def start_node(config: NodeConfig, timeout_s: float = 30.0) -> RunningNode:
    """Start a node in a background thread; returns once it receives and serves."""
    return RunningNode(config, timeout_s)
