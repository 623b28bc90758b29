"""A Biospace: the platform that hosts Biobots and makes their services discoverable.

One Biospace process (FastAPI on uvicorn, 127.0.0.1 by default):

* creates a :class:`~hotcold.iot.biobot.Biobot` for each sensor node it finds (DNS-SD
  ``_hotcold-node._tcp`` on loopback, or nodes named by URL) and retires it when the node's
  announcement is withdrawn or the node stayed unreachable for ``retire_after_s``;
* registers each Biobot's sensor-data service in its :class:`ServiceRegistry`;
* federates with other Biospaces (DNS-SD ``_biospace._tcp`` or peers named by URL): it asks
  each peer for the services the peer hosts, so that an end-user system connected to any one
  Biospace discovers, and reads through it, the services hosted by all of them;
* serves the web dashboard (static files, no build step) at ``/``.

Every API endpoint asks for ``Authorization: Bearer <token>``; a request without a valid token
gets 401 with a body that says nothing about the services.

REST API (all JSON, all under the token):

``GET /health``                                         name, service and peer counts
``GET /v1/services[?scope=local|all]``                  the services (all: with the peers')
``GET /v1/services/{sid}``                              one service
``GET /v1/services/{sid}/things/{thing}/observations``  ``since, until, after_id, limit``
``GET /v1/services/{sid}/things/{thing}/latest``        the newest observation
``GET /v1/services/{sid}/stream[?thing=ID]``            SSE: ``observation`` and ``status``
``GET /v1/peers``                                       the federation as this Biospace sees it
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated
from urllib.parse import quote

import httpx
from fastapi import APIRouter, Depends, FastAPI, Header, Query, Request
from fastapi.responses import FileResponse, JSONResponse, Response, StreamingResponse
from fastapi.staticfiles import StaticFiles

from hotcold.errors import ConfigError
from hotcold.iot import sse
from hotcold.iot.auth import REVALIDATE_S, TokenStore, require
from hotcold.iot.biobot import Biobot, NodeRefused
from hotcold.iot.discovery import (
    BIOSPACE_SERVICE,
    DEFAULT_REALM,
    LOOPBACK,
    NODE_SERVICE,
    Peer,
    check_name,
    parse_peer_url,
)
from hotcold.iot.limits import DEFAULT_STREAMS_PER_TOKEN, BodyLimit, StreamCap
from hotcold.iot.services import ServiceRegistry, UnknownService
from hotcold.iot.tls import client_verify, server_options
from hotcold.iot.trust import address_of, answer, verify_peer

__all__ = ["Biospace", "BiospaceConfig", "create_app", "serve", "service_id"]

log = logging.getLogger("hotcold.iot.biospace")
WEB_DIR = Path(__file__).with_name("web")
_NET_ERRORS = (httpx.HTTPError, OSError, ValueError)
MAX_ID = 2**63 - 1  # observation ids are SQLite integers
MAX_PAGE = 5000  # observations per page of a Biospace (the Biobot reads the node's pages)


def service_id(node_id: str, biospace: str) -> str:
    """The id of the service a Biobot of ``biospace`` serves for node ``node_id``."""
    return f"{node_id}@{biospace}"


@dataclass(frozen=True)
class BiospaceConfig:
    """What a Biospace is and whom it knows.

    ``tokens`` is the token database (``hotcold.iot.auth.TokenStore``) that admits clients;
    ``token`` is the bearer token this Biospace presents to its nodes and peers (a ``read``
    token of theirs). ``nodes`` and ``peers`` are static URLs (the fallback where multicast is
    unavailable); ``discovery`` turns on DNS-SD on ``interfaces`` (loopback only by default)
    within ``realm``.
    """

    name: str
    tokens: Path
    token: str
    nodes: tuple[str, ...] = ()
    peers: tuple[str, ...] = ()
    discovery: bool = True
    announce: bool = True
    realm: str = DEFAULT_REALM
    interfaces: tuple[str, ...] = LOOPBACK
    federation_s: float = 1.0  # period of asking the peers for their services [s]
    health_s: float = 0.5  # period of a Biobot's reachability check [s]
    retire_after_s: float = 600.0  # a node unreachable this long loses its Biobot [s]
    cache_size: int = 2000  # observations a Biobot keeps per platform
    #: the deployment's secret (``trust``): every node and peer must prove it holds it before
    #: it is used; without one, discovered peers are refused and static ones trusted
    deployment_key: bytes | None = None
    #: HTTPS (``hotcold.iot.tls``): this Biospace's PEM certificate and key (both or neither),
    #: and the CA that nodes' and peers' certificates are checked against (None: system CAs)
    tls_cert: Path | None = None
    tls_key: Path | None = None
    tls_ca: Path | None = None
    max_streams_per_token: int = DEFAULT_STREAMS_PER_TOKEN  # open streams per client token

    def __post_init__(self) -> None:
        check_name("name", self.name)
        StreamCap(self.max_streams_per_token)  # validated
        check_name("realm", self.realm)
        object.__setattr__(self, "tokens", Path(self.tokens))
        if not self.token:
            raise ConfigError("token: an empty token is not accepted")
        object.__setattr__(
            self, "nodes", tuple(parse_peer_url(u, what="--node") for u in self.nodes)
        )
        object.__setattr__(
            self, "peers", tuple(parse_peer_url(u, what="--peer") for u in self.peers)
        )
        for what in ("federation_s", "health_s", "retire_after_s"):
            if not getattr(self, what) > 0:
                raise ConfigError(f"{what}: must be > 0, got {getattr(self, what)}")


@dataclass
class _PeerState:
    url: str
    name: str | None = None
    services: list = field(default_factory=list)
    ok: bool = False
    last_ok: float | None = None
    error: str | None = None
    static: bool = True
    verified: bool = False  # proved it holds the deployment key (trust.verify_peer)


class Biospace:
    """The state of one Biospace; its tasks run on the serving event loop (see ``create_app``)."""

    def __init__(self, config: BiospaceConfig) -> None:
        self.config = config
        self.name = config.name
        self.url: str | None = None  # the URL peers and clients use (see serve_at)
        self.port: int | None = None
        self.registry = ServiceRegistry()
        #: httpx's ``verify`` for every https node and peer (the deployment's CA)
        self.verify = client_verify(config.tls_ca)
        self.tls = server_options(config.tls_cert, config.tls_key)  # uvicorn's ssl_* options
        self.tokens = TokenStore(config.tokens)
        self.bots: dict[str, tuple[Biobot, asyncio.Task]] = {}
        self.peers: dict[str, _PeerState] = {u: _PeerState(u) for u in config.peers}
        self._node_urls: dict[str, str] = {}  # node url -> service id
        self._pending: dict[str, asyncio.Task] = {}  # node url -> task waiting to meet it
        self._tasks: list[asyncio.Task] = []
        self._loop: asyncio.AbstractEventLoop | None = None
        self._browser = None
        self._announcement = None
        self._http: httpx.AsyncClient | None = None
        self.closing = asyncio.Event()
        self._streams: dict[asyncio.Event, str] = {}  # an open stream's stop -> its token
        self._verifying: dict[str, asyncio.Task] = {}  # url -> its challenge in flight
        #: peers that proved they belong to the deployment, and those refused (``/health``)
        self.discovery = {"verified": 0, "refused": 0}
        self.streams_revoked = 0  # streams ended because their token was revoked or expired
        self.streams = StreamCap(config.max_streams_per_token)  # open streams per token

    # --- life ----------------------------------------------------------------------------
    def serve_at(self, url: str, port: int) -> None:
        """Say where this Biospace is served (before it starts): announced and advertised."""
        self.url, self.port = url, port

    async def start(self) -> None:
        port = self.port
        self._loop = asyncio.get_running_loop()
        self.closing = asyncio.Event()
        self._http = httpx.AsyncClient(
            headers={"Authorization": f"Bearer {self.config.token}"},
            timeout=2.0,
            trust_env=False,
            verify=self.verify,
        )
        for url in self.config.nodes:
            self.add_node(url)
        self._tasks.append(asyncio.create_task(self._federate(), name="federation"))
        self._tasks.append(asyncio.create_task(self._retire_unreachable(), name="retire"))
        self._tasks.append(asyncio.create_task(self._revalidate(), name="revalidate"))
        if self.config.discovery:
            from hotcold.iot.discovery import Browser

            self._browser = await asyncio.to_thread(
                Browser,
                [NODE_SERVICE, BIOSPACE_SERVICE],
                self._threadsafe(self._peer_added),
                self._threadsafe(self._peer_removed),
                realm=self.config.realm,
                interfaces=self.config.interfaces,
            )
        if self.config.announce and port is not None:
            from hotcold.iot.discovery import Announcement

            self._announcement = await asyncio.to_thread(
                Announcement,
                BIOSPACE_SERVICE,
                self.name,
                port,
                realm=self.config.realm,
                interfaces=self.config.interfaces,
                scheme="https" if self.tls else "http",
            )

    def close_streams(self) -> None:
        """End the open streams so that the server can stop at once; callable from any thread."""
        loop = self._loop
        if loop is None or loop.is_closed():
            return

        def close() -> None:
            self.closing.set()
            for bot, _ in self.bots.values():
                bot.close_streams()

        loop.call_soon_threadsafe(close)

    async def stop(self) -> None:
        self.closing.set()
        for closer in (self._announcement, self._browser):
            if closer is not None:
                await asyncio.to_thread(closer.close)
        tasks = self._tasks + list(self._pending.values()) + [t for _, t in self.bots.values()]
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        if self._http is not None:
            await self._http.aclose()
        self.tokens.close()

    def _threadsafe(self, fn):
        def call(peer: Peer) -> None:
            loop = self._loop
            if loop is not None and not loop.is_closed():
                loop.call_soon_threadsafe(fn, peer)

        return call

    # --- discovery -----------------------------------------------------------------------
    def _peer_added(self, peer: Peer) -> None:
        """An announcement: used only once the peer proved it belongs to the deployment."""
        if peer.kind == BIOSPACE_SERVICE and (peer.name == self.name or peer.url == self.url):
            return
        if peer.url in self._verifying:
            return
        if peer.kind == NODE_SERVICE and peer.url.rstrip("/") in self._node_urls:
            return
        if peer.kind == BIOSPACE_SERVICE and peer.url in self.peers:
            return
        self._verifying[peer.url] = asyncio.create_task(self._admit(peer), name=f"admit {peer}")

    async def _admit(self, peer: Peer) -> None:
        kind = "node" if peer.kind == NODE_SERVICE else "biospace"
        try:
            key = self.config.deployment_key
            proved = key is not None and (
                await verify_peer(peer.url, kind, key, name=peer.name, verify=self.verify)
                is not None
            )
            if not proved:  # not the deployment's (or no key to tell): ignored, counted
                self.discovery["refused"] += 1
                log.warning("discovery: %s %s at %s did not prove it belongs to the "
                            "deployment; ignored", kind, peer.name, peer.url)  # fmt: skip
                return
            self.discovery["verified"] += 1
            if peer.kind == NODE_SERVICE:
                self.add_node(peer.url, node_id=peer.name)
            elif peer.url not in self.peers:
                self.peers[peer.url] = _PeerState(
                    peer.url, name=peer.name, static=False, verified=True
                )
        finally:
            self._verifying.pop(peer.url, None)

    def _peer_removed(self, peer: Peer) -> None:
        task = self._verifying.pop(peer.url, None)
        if task is not None:
            task.cancel()
        if peer.kind == NODE_SERVICE:
            self.remove_node(peer.url)
        else:
            state = self.peers.get(peer.url)
            if state is not None and not state.static:
                del self.peers[peer.url]

    # --- Biobots -------------------------------------------------------------------------
    def add_node(self, url: str, node_id: str | None = None) -> None:
        """Create a Biobot for the node at ``url`` (once its id is known)."""
        url = url.rstrip("/")
        if url in self._node_urls or url in self._pending:
            return
        if node_id is not None:
            self._create_bot(url, node_id)
        else:
            self._pending[url] = asyncio.create_task(self._meet(url), name=f"meet {url}")

    async def _meet(self, url: str) -> None:
        """Ask a node named only by URL for its id, until it answers (with a deployment
        key: until it proves it belongs to the deployment, before the token is sent)."""
        key = self.config.deployment_key
        while True:
            if key is not None:
                node_id = await verify_peer(url, "node", key, verify=self.verify)
                if node_id is None:
                    self.discovery["refused"] += 1
                    await asyncio.sleep(self.config.health_s)
                    continue
                self.discovery["verified"] += 1
                self._pending.pop(url, None)
                self._create_bot(url, node_id)
                return
            try:
                r = await self._http.get(f"{url}/health")
                r.raise_for_status()
                node_id = str(r.json()["node_id"])
                self._pending.pop(url, None)
                self._create_bot(url, node_id)
                return
            except (*_NET_ERRORS, KeyError):
                await asyncio.sleep(self.config.health_s)

    def _create_bot(self, url: str, node_id: str) -> None:
        sid = service_id(node_id, self.name)
        if sid in self.bots:  # the same node at a new address: follow it there
            self.retire(sid)
        bot = Biobot(
            url,
            self.config.token,
            service_id=sid,
            node_id=node_id,
            cache_size=self.config.cache_size,
            health_s=self.config.health_s,
            verify=self.verify,
        )
        bot.on_change(lambda: self._update(sid))
        task = asyncio.create_task(bot.run(), name=f"biobot {sid}")
        self.bots[sid] = (bot, task)
        self._node_urls[url] = sid
        self.registry.register(self._describe(bot))

    def remove_node(self, url: str) -> None:
        url = url.rstrip("/")
        pending = self._pending.pop(url, None)
        if pending is not None:
            pending.cancel()
        sid = self._node_urls.get(url)
        if sid is not None:
            self.retire(sid)

    def retire(self, sid: str) -> None:
        """Stop a Biobot and remove its service from the registry."""
        bot, task = self.bots.pop(sid)
        task.cancel()
        for url, s in list(self._node_urls.items()):
            if s == sid:
                del self._node_urls[url]
        with contextlib.suppress(UnknownService):
            self.registry.unregister(sid)

    def _update(self, sid: str) -> None:
        entry = self.bots.get(sid)
        if entry is not None:
            with contextlib.suppress(UnknownService):
                self.registry.update(self._describe(entry[0]))

    def _describe(self, bot: Biobot) -> dict:
        return {**bot.describe(), "biospace": self.name, "biospace_url": self.url}

    async def _retire_unreachable(self) -> None:
        while True:
            await asyncio.sleep(min(self.config.retire_after_s / 4, 5.0))
            now = time.time()
            for sid, (bot, _) in list(self.bots.items()):
                seen = bot.last_contact or bot.created
                if bot.stale and now - seen > self.config.retire_after_s:
                    self.retire(sid)

    # --- open streams and their tokens ----------------------------------------------------
    def open_stream(self, request: Request) -> asyncio.Event:
        """Register a client's stream (call in its body's generator, so that a response
        never sent registers nothing); the event returned is set when its token is revoked
        or expires (checked every ``auth.REVALIDATE_S``). Pair with :meth:`close_stream`."""
        stop = asyncio.Event()
        self._streams[stop] = request.headers.get("authorization", "").partition(" ")[2].strip()
        return stop

    def close_stream(self, stop: asyncio.Event) -> None:
        self._streams.pop(stop, None)

    async def _revalidate(self) -> None:
        while True:
            await asyncio.sleep(REVALIDATE_S)
            live = set(self._streams.values())
            if not live:
                continue
            dead = await asyncio.to_thread(self.tokens.invalid, live)
            for stop, token in list(self._streams.items()):
                if token in dead and not stop.is_set():
                    stop.set()
                    self.streams_revoked += 1

    # --- federation ----------------------------------------------------------------------
    async def _federate(self) -> None:
        while True:
            await asyncio.gather(
                *(self._ask_peer(p) for p in list(self.peers.values())), return_exceptions=True
            )
            await asyncio.sleep(self.config.federation_s)

    async def _ask_peer(self, peer: _PeerState) -> None:
        key = self.config.deployment_key
        if key is not None and not peer.verified:  # no token to it before it proved itself
            if await verify_peer(peer.url, "biospace", key, verify=self.verify) is None:
                self.discovery["refused"] += 1
                peer.ok, peer.services, peer.error = False, [], "unverified"
                return
            self.discovery["verified"] += 1
            peer.verified = True
        try:
            r = await self._http.get(f"{peer.url}/v1/services", params={"scope": "local"})
            r.raise_for_status()
            body = r.json()
            if not isinstance(body, list):
                raise ValueError("the peer's service list is not a list")
            peer.services = [
                {**s, "biospace_url": s.get("biospace_url") or peer.url}
                for s in body
                if isinstance(s, dict) and isinstance(s.get("id"), str)
            ]
            peer.name = next((s.get("biospace") for s in peer.services), peer.name)
            peer.ok, peer.last_ok, peer.error = True, time.time(), None
        except _NET_ERRORS as exc:
            # a peer that does not answer hosts no reachable service
            peer.ok, peer.services, peer.error = False, [], type(exc).__name__

    # --- what clients see ----------------------------------------------------------------
    def services(self, scope: str = "all") -> list[dict]:
        # the registry says which services there are; their state is read fresh
        local = [
            {**self._describe(self.bots[s["id"]][0]), "local": True}
            for s in self.registry.services()
            if s["id"] in self.bots
        ]
        if scope == "local":
            return local
        seen = {s["id"] for s in local}
        remote = []
        for peer in self.peers.values():
            for s in peer.services:
                if s["id"] not in seen and s.get("biospace") != self.name:
                    seen.add(s["id"])
                    remote.append({**s, "local": False})
        return local + remote

    def remote_url(self, sid: str) -> str | None:
        """The base URL of the peer that hosts ``sid``, or None."""
        for peer in self.peers.values():
            if any(s["id"] == sid for s in peer.services):
                return peer.url
        return None


def create_app(biospace: Biospace):
    """The Biospace's FastAPI app; its lifespan starts and stops the Biospace."""

    @contextlib.asynccontextmanager
    async def lifespan(app):
        await biospace.start()
        try:
            yield
        finally:
            await biospace.stop()

    app = FastAPI(
        title=f"Biospace {biospace.name}", lifespan=lifespan, docs_url=None, redoc_url=None
    )

    api = APIRouter(dependencies=[Depends(require(biospace.tokens, "read"))])

    def not_found(what: str):
        return JSONResponse({"detail": f"{what} not found"}, 404)

    def bad(msg: str):
        return JSONResponse({"detail": msg}, 422)

    @api.get("/health")
    async def health():
        return {
            "status": "ok",
            "biospace": biospace.name,
            "services": len(biospace.bots),
            "peers": sum(p.ok for p in biospace.peers.values()),
            "streams": {
                "max_per_token": biospace.streams.per_token,
                "refused": biospace.streams.refused,
            },
            "discovery": {
                **biospace.discovery,
                "ignored": getattr(biospace._browser, "ignored", 0),
                "dropped_datagrams": getattr(biospace._browser, "dropped", 0),
            },
        }

    @api.get("/v1/services")
    async def services(scope: str = "all"):
        if scope not in ("all", "local"):
            return bad(f"scope: {scope!r} is not one of 'all', 'local'")
        return biospace.services(scope)

    @api.get("/v1/peers")
    async def peers():
        return [
            {
                "url": p.url,
                "name": p.name,
                "ok": p.ok,
                "last_ok": p.last_ok,
                "services": len(p.services),
                "error": p.error,
            }
            for p in biospace.peers.values()
        ]

    async def forward(request: Request, sid: str, rest: str, counted: str | None = None):
        """Relay a request for a service hosted by a peer to that peer; a stream's response
        gives the stream of token ``counted`` back when it ends (``StreamCap``)."""
        base = biospace.remote_url(sid)
        if base is None:
            return not_found(f"service {sid!r}")
        url = f"{base}/v1/services/{quote(sid, safe='')}{rest}"
        headers = {"Authorization": request.headers.get("authorization", "")}
        if "last-event-id" in request.headers:
            headers["Last-Event-ID"] = request.headers["last-event-id"]
        if rest == "/stream":
            client = httpx.AsyncClient(
                timeout=httpx.Timeout(5.0, read=None), trust_env=False, verify=biospace.verify
            )
            try:
                upstream = await client.send(
                    client.build_request("GET", url, params=request.query_params, headers=headers),
                    stream=True,
                )
            except _NET_ERRORS:
                await client.aclose()
                return JSONResponse(
                    {"detail": f"service {sid!r}: its Biospace is unreachable"}, 502
                )

            async def relay():
                stop = biospace.open_stream(request)
                chunks = upstream.aiter_raw().__aiter__()
                closing = asyncio.ensure_future(biospace.closing.wait())
                revoked = asyncio.ensure_future(stop.wait())
                try:
                    while True:  # until the peer ends it, this Biospace stops, or the token goes
                        nxt = asyncio.ensure_future(chunks.__anext__())
                        await asyncio.wait(
                            {nxt, closing, revoked}, return_when=asyncio.FIRST_COMPLETED
                        )
                        if not nxt.done():
                            nxt.cancel()
                            with contextlib.suppress(BaseException):
                                await nxt
                            return
                        try:
                            chunk = nxt.result()
                        except (StopAsyncIteration, *_NET_ERRORS):
                            return
                        yield chunk
                finally:
                    closing.cancel()
                    revoked.cancel()
                    biospace.close_stream(stop)
                    await upstream.aclose()
                    await client.aclose()

            if counted is not None:
                return biospace.streams.response(
                    counted, relay(), status_code=upstream.status_code,
                    media_type="text/event-stream",
                )  # fmt: skip
            return StreamingResponse(
                relay(), status_code=upstream.status_code, media_type="text/event-stream"
            )
        try:
            r = await biospace._http.get(url, params=request.query_params, headers=headers)
        except _NET_ERRORS:
            return JSONResponse({"detail": f"service {sid!r}: its Biospace is unreachable"}, 502)
        return Response(r.content, r.status_code, media_type="application/json")

    def local_bot(sid: str) -> Biobot | None:
        entry = biospace.bots.get(sid)
        return entry[0] if entry else None

    @api.get("/v1/services/{sid}")
    async def service(sid: str):
        for s in biospace.services("all"):
            if s["id"] == sid:
                return s
        return not_found(f"service {sid!r}")

    # the node's own bounds, checked here: a Biospace answers an invalid request with 422
    # itself, and never passes it on to a node or a peer
    @api.get("/v1/services/{sid}/things/{thing}/observations")
    async def observations(
        sid: str,
        thing: str,
        request: Request,
        since: Annotated[float | None, Query(allow_inf_nan=False)] = None,
        until: Annotated[float | None, Query(allow_inf_nan=False)] = None,
        after_id: Annotated[int | None, Query(ge=0, le=MAX_ID)] = None,
        limit: Annotated[int, Query(ge=1, le=MAX_PAGE)] = 500,
    ):
        bot = local_bot(sid)
        if bot is None:
            return await forward(request, sid, f"/things/{quote(thing, safe='')}/observations")
        try:
            body = await bot.observations(
                thing, since=since, until=until, after_id=after_id, limit=limit
            )
        except NodeRefused as exc:
            return JSONResponse({"detail": exc.detail}, exc.status)
        if body is None:
            return not_found(f"platform {thing!r} of service {sid!r}")
        # rendered on a worker thread, item by item: FastAPI's encoder would hold the event
        # loop for 2 s on a page of 5000
        data = await asyncio.to_thread(_render_page, {"service": sid, "thing": thing, **body})
        return Response(data, media_type="application/json")

    @api.get("/v1/services/{sid}/things/{thing}/latest")
    async def latest(sid: str, thing: str, request: Request):
        bot = local_bot(sid)
        if bot is None:
            return await forward(request, sid, f"/things/{quote(thing, safe='')}/latest")
        try:
            obs = await bot.latest(thing)
        except NodeRefused as exc:
            return JSONResponse({"detail": exc.detail}, exc.status)
        return obs if obs is not None else not_found(f"platform {thing!r} of service {sid!r}")

    @api.get("/v1/services/{sid}/stream")
    async def stream(
        sid: str,
        request: Request,
        thing: str | None = None,
        after_id: Annotated[int | None, Query(ge=0, le=MAX_ID)] = None,
        last_event_id: Annotated[int | None, Header(ge=0, le=MAX_ID)] = None,  # Last-Event-ID
    ):
        token = request.headers.get("authorization", "").partition(" ")[2].strip()
        if not biospace.streams.open(token):  # counted from here until its response ends
            return biospace.streams.refusal()
        bot = local_bot(sid)
        if bot is None:
            try:
                response = await forward(request, sid, "/stream", counted=token)
            except BaseException:
                biospace.streams.close(token)
                raise
            if not isinstance(response, StreamingResponse):  # an error: no stream was opened
                biospace.streams.close(token)
            return response
        if after_id is None:
            after_id = last_event_id

        async def events():
            stop = biospace.open_stream(request)
            items = bot.stream(thing, after_id).__aiter__()
            revoked = asyncio.ensure_future(stop.wait())
            nxt = None
            try:
                while True:  # until the Biobot ends the stream or the token is revoked
                    nxt = asyncio.ensure_future(items.__anext__())
                    await asyncio.wait({nxt, revoked}, return_when=asyncio.FIRST_COMPLETED)
                    if not nxt.done():
                        return
                    try:
                        kind, data = nxt.result()
                    except StopAsyncIteration:
                        return
                    if kind == "keepalive":
                        yield sse.COMMENT
                    else:
                        event_id = data.get("id") if kind == "observation" else None
                        yield sse.encode(kind, data, event_id)
            finally:
                revoked.cancel()
                biospace.close_stream(stop)
                if nxt is not None and not nxt.done():  # the generator is running in it
                    nxt.cancel()
                    with contextlib.suppress(BaseException):
                        await nxt
                with contextlib.suppress(RuntimeError):
                    await items.aclose()

        return biospace.streams.response(
            token,
            events(),
            media_type="text/event-stream",
            headers={"Cache-Control": "no-store", "X-Accel-Buffering": "no"},
        )

    @app.get("/v1/prove", include_in_schema=False)
    async def prove(challenge: str = ""):
        """No token: a peer asks this before it sends one (``iot/trust.py``)."""
        address = address_of(biospace.url) if biospace.url else ""
        body = answer(biospace.config.deployment_key, "biospace", biospace.name, address,
                      challenge)  # fmt: skip
        return JSONResponse(body) if body is not None else not_found("proof")

    app.include_router(api)
    app.add_middleware(BodyLimit)  # no endpoint takes a body: 16 KiB at most, else 413

    @app.get("/", include_in_schema=False)
    async def index():
        return FileResponse(WEB_DIR / "index.html", headers={"Cache-Control": "no-store"})

    app.mount("/static", StaticFiles(directory=WEB_DIR), name="static")
    return app


def _render_page(page: dict) -> bytes:
    """A page of observations as JSON, one ``json.dumps`` per item (so that the thread lets
    the event loop run between them)."""
    import json

    items = page.pop("items")
    head = json.dumps(page, separators=(",", ":"), allow_nan=False).encode()
    body = b",".join(json.dumps(o, separators=(",", ":"), allow_nan=False).encode() for o in items)
    return head[:-1] + (b"," if len(head) > 2 else b"") + b'"items":[' + body + b"]}"


def serve(config: BiospaceConfig, host: str = "127.0.0.1", port: int = 0):
    """Start a Biospace on ``host:port`` in a background thread; returns ``(biospace, server)``
    (``server.stop()`` ends it)."""
    from hotcold.iot.serving import ServerThread

    space = Biospace(config)
    server = ServerThread(create_app(space), host, port, on_stop=space.close_streams, tls=space.tls)
    space.serve_at(server.url, server.port)
    server.start()
    return space, server
