"""A Biobot: the agent that serves the sensor-data service of one sensor node.

It reads the node over REST (``/health``, ``/v1/things``, ``/v1/things/{id}/observations``) and
relays the node's live stream (``/v1/stream``, resumed with ``Last-Event-ID`` after a break).
It keeps the last observations of every platform in memory, so that while the node is out of
reach it still serves the last known data, marked ``"stale": true``; when the node answers
again it catches up from the node's stream and serves live data again.

All of it runs on the Biospace's event loop; :meth:`Biobot.run` is the agent's life.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from collections import deque
from collections.abc import AsyncIterator
from urllib.parse import quote

import httpx

from hotcold.errors import HotColdError
from hotcold.iot.sse import aparse_lines

__all__ = ["Biobot", "NodeRefused"]

_NET_ERRORS = (httpx.HTTPError, OSError, ValueError)
NODE_PAGE = 1000  # the most a node returns per page (api.MAX_PAGE)


class NodeRefused(HotColdError):
    """The node refused a client's request (a 4xx other than 404): passed on as it is."""

    def __init__(self, status: int, detail) -> None:
        super().__init__(f"{status}: {detail}")
        self.status, self.detail = status, detail


def _check(r: httpx.Response) -> None:
    """Raise ``NodeRefused`` for a 4xx, ``httpx.HTTPStatusError`` for a 5xx."""
    if 400 <= r.status_code < 500:
        try:
            detail = r.json().get("detail")
        except (ValueError, AttributeError):
            detail = None
        if r.status_code in (401, 403):  # the Biospace's own token: not the client's doing
            raise NodeRefused(502, f"the node refused this Biospace's token ({r.status_code})")
        raise NodeRefused(r.status_code, detail or f"the node answered {r.status_code}")
    r.raise_for_status()


class Biobot:
    """The sensor-data service of the node at ``node_url``.

    ``service_id`` names the service in the registry; ``cache_size`` observations are kept per
    platform (2,000 = 1,000 s of readings at 0.5 s); ``health_s`` is the period [s] of the
    reachability check that marks the data stale.
    """

    def __init__(
        self,
        node_url: str,
        token: str,
        *,
        service_id: str,
        node_id: str | None = None,
        cache_size: int = 2000,
        health_s: float = 0.5,
        timeout_s: float = 2.0,
        read_timeout_s: float = 10.0,
        verify=True,  # httpx's verify: an https node's CA (hotcold.iot.tls.client_verify)
    ) -> None:
        self.node_url = node_url.rstrip("/")
        self.service_id = service_id
        self.node_id = node_id or service_id
        self.cache_size = int(cache_size)
        self.health_s = float(health_s)
        self._client = httpx.AsyncClient(
            base_url=self.node_url,
            headers={"Authorization": f"Bearer {token}"},
            timeout=httpx.Timeout(timeout_s, read=None),
            trust_env=False,
            verify=verify,
        )
        self._timeout_s = timeout_s  # the health check's: a node slower than this is stale
        # a client's read may take longer (a page of 5000 is five of the node's pages); it
        # changes nothing for anybody else, so it may wait for a busy node
        self._read_timeout_s = read_timeout_s
        self.things: dict[str, dict] = {}
        self._cache: dict[str, deque] = {}
        self.stale = True  # until the node has answered once
        self.last_contact: float | None = None
        self.created = time.time()
        self.health: dict = {}
        self.last_event_id: str | None = None
        self.received = 0
        self._subscribers: set[asyncio.Queue] = set()
        self._changed: asyncio.Event | None = None
        self._on_change = None

    # --- the service's description -------------------------------------------------------
    def describe(self) -> dict:
        return {
            "id": self.service_id,
            "node_id": self.node_id,
            "stale": self.stale,
            "last_contact": self.last_contact,
            "created": self.created,
            "things": [self._thing_view(t) for t in self.things.values()],
        }

    def _thing_view(self, thing: dict) -> dict:
        cache = self._cache.get(thing["id"])
        latest = cache[-1] if cache else None
        return {
            "id": thing["id"],
            "name": thing.get("name", thing["id"]),
            "last_seen": thing.get("last_seen"),
            "datastreams": thing.get("datastreams", []),
            "latest_time": latest.get("time") if latest else None,
        }

    def on_change(self, callback) -> None:
        """``callback()`` after the description changed (stale flag, platforms)."""
        self._on_change = callback

    def _changed_now(self) -> None:
        if self._on_change is not None:
            self._on_change()

    def _set_stale(self, stale: bool) -> None:
        if stale == self.stale:
            return
        self.stale = stale
        for q in list(self._subscribers):
            _offer(q, ("status", {"service": self.service_id, "stale": stale}))
        self._changed_now()

    # --- the agent's life ----------------------------------------------------------------
    async def run(self) -> None:
        """Check the node, follow its stream; never returns until cancelled."""
        try:
            await asyncio.gather(self._watch_health(), self._follow_stream())
        finally:
            await self._client.aclose()
            for q in list(self._subscribers):
                _offer(q, ("retired", {"service": self.service_id}))

    async def _watch_health(self) -> None:
        while True:
            try:
                r = await self._client.get("/health", timeout=self._timeout_s)
                r.raise_for_status()
                self.health = r.json()
                self.last_contact = time.time()
                await self._refresh_things()
                self._set_stale(False)
            except _NET_ERRORS:
                self._set_stale(True)
            await asyncio.sleep(self.health_s)

    async def _refresh_things(self) -> None:
        r = await self._client.get("/v1/things", timeout=self._timeout_s)
        r.raise_for_status()
        things = {t["id"]: t for t in r.json()}
        before = set(self.things)
        self.things.update(things)
        if set(self.things) != before:
            self._changed_now()

    async def _follow_stream(self) -> None:
        backoff = 0.1
        while True:
            try:
                if self.last_event_id is None:
                    await self._seed()
                headers = {"Last-Event-ID": self.last_event_id}
                async with self._client.stream("GET", "/v1/stream", headers=headers) as r:
                    r.raise_for_status()
                    backoff = 0.1
                    async for ev in aparse_lines(r.aiter_lines()):
                        if ev.event == "observation":
                            self._ingest(ev.json(), ev.id)
            except (*_NET_ERRORS, KeyError):
                self._set_stale(True)
            await asyncio.sleep(backoff)
            backoff = min(backoff * 2, 1.0)

    async def _seed(self) -> None:
        """Meet the node: its platforms' newest observations fill the cache, and the stream
        resumes after the newest of them (the node replays what came in between)."""
        await self._refresh_things()
        newest = 0
        for thing in list(self.things):
            r = await self._client.get(
                f"/v1/things/{quote(thing, safe='')}/latest", timeout=self._timeout_s
            )
            if r.status_code == 404:
                continue
            r.raise_for_status()
            obs = r.json()
            self._ingest(obs, str(obs["id"]))
            newest = max(newest, int(obs["id"]))
        self.last_event_id = str(newest)  # 0: the whole (empty) store

    def _ingest(self, obs: dict, event_id: str | None) -> None:
        thing = obs.get("thing")
        if not isinstance(thing, str):
            return
        self.last_event_id = event_id or str(obs.get("id"))
        self.last_contact = time.time()
        self.received += 1
        cache = self._cache.get(thing)
        if cache is None:
            cache = self._cache[thing] = deque(maxlen=self.cache_size)
            self.things.setdefault(thing, {"id": thing, "name": thing, "datastreams": []})
            self._changed_now()
        cache.append(obs)
        self.things[thing]["last_seen"] = obs.get("received") or obs.get("time")
        if self.stale:
            self._set_stale(False)
        for q in list(self._subscribers):
            _offer(q, ("observation", obs))

    # --- serving -------------------------------------------------------------------------
    async def observations(
        self,
        thing: str,
        *,
        since: float | None = None,
        until: float | None = None,
        after_id: int | None = None,
        limit: int = 500,
    ) -> dict | None:
        """Observations of one platform, from the node (live) or the cache (``stale``); None
        for a platform that neither the node nor the cache knows.

        ``limit`` may exceed the node's page (``NODE_PAGE``): the node is read page by page
        until ``limit`` observations or its last page. A read on behalf of a client never
        changes the service's stale flag (only the health check does): an answer the node
        refuses (4xx) is passed on as ``NodeRefused``, and a node that fails to answer gets
        this one request served from the cache, marked stale."""
        if not self.stale:
            try:
                return await self._read_pages(thing, since, until, after_id, limit)
            except _NET_ERRORS:
                pass  # answered from the cache below; the health check decides for everybody
        if thing not in self._cache:
            return None
        items = [
            o
            for o in self._cache.get(thing, ())
            if (since is None or o.get("time", 0) >= since)
            and (until is None or o.get("time", 0) <= until)
            and (after_id is None or o.get("id", 0) > after_id)
        ][:limit]
        nxt = items[-1]["id"] if len(items) == limit and items else None
        return {"items": items, "next_after_id": nxt, "stale": True}

    async def _read_pages(self, thing, since, until, after_id, limit) -> dict | None:
        path = f"/v1/things/{quote(thing, safe='')}/observations"
        items: list = []
        after, nxt = after_id, None
        for _ in range(-(-limit // NODE_PAGE)):  # bounded: ceil(limit / NODE_PAGE) pages
            want = min(NODE_PAGE, limit - len(items))
            params = {"since": since, "until": until, "after_id": after, "limit": want}
            r = await self._client.get(
                path,
                params={k: v for k, v in params.items() if v is not None},
                timeout=self._read_timeout_s,
            )
            if r.status_code == 404:
                return None
            _check(r)
            body = await asyncio.to_thread(json.loads, r.content)  # 1000 items: off the loop
            if not isinstance(body, dict):
                raise ValueError("the node's page is not an object")
            page = body.get("items", [])
            items += page
            nxt = body.get("next_after_id")
            if nxt is None or not page or len(items) >= limit:
                break
            after = nxt
        return {
            "items": items,
            "next_after_id": nxt if len(items) >= limit else None,
            "stale": False,
        }

    async def latest(self, thing: str) -> dict | None:
        """The platform's newest observation, with ``stale`` saying where it came from."""
        cache = self._cache.get(thing)
        if not self.stale:
            try:
                r = await self._client.get(
                    f"/v1/things/{quote(thing, safe='')}/latest", timeout=self._read_timeout_s
                )
                if r.status_code == 404:
                    return None
                _check(r)
                return {**r.json(), "stale": False}
            except _NET_ERRORS:
                pass  # from the cache; the health check decides for everybody
        return {**cache[-1], "stale": True} if cache else None

    async def stream(
        self, thing: str | None, after_id: int | None, *, keepalive_s: float = 10.0
    ) -> AsyncIterator[tuple]:
        """``(event, data)`` pairs: cached observations after ``after_id``, then live ones.

        ``("keepalive", None)`` comes after ``keepalive_s`` without news; the stream ends after
        a ``"retired"`` or ``"closing"`` item.
        """
        q: asyncio.Queue = asyncio.Queue(maxsize=1000)
        self._subscribers.add(q)
        try:
            yield ("status", {"service": self.service_id, "stale": self.stale})
            if after_id is not None:
                backlog = [
                    o
                    for name, cache in self._cache.items()
                    if thing is None or name == thing
                    for o in cache
                    if o.get("id", 0) > after_id
                ]
                for o in sorted(backlog, key=lambda o: o.get("id", 0)):
                    yield ("observation", o)
                    after_id = o.get("id", after_id)
            while True:
                try:
                    kind, data = await asyncio.wait_for(q.get(), keepalive_s)
                except TimeoutError:
                    yield ("keepalive", None)
                    continue
                if kind == "observation":
                    if thing is not None and data.get("thing") != thing:
                        continue
                    if after_id is not None and data.get("id", 0) <= after_id:
                        continue
                yield (kind, data)
                if kind in ("retired", "closing"):
                    return
        finally:
            self._subscribers.discard(q)

    def close_streams(self) -> None:
        """End every open stream (the Biospace is shutting down); call on the event loop."""
        for q in list(self._subscribers):
            _offer(q, ("closing", {"service": self.service_id}))


def _offer(q: asyncio.Queue, item) -> None:
    """Put without blocking; a subscriber that cannot keep up loses its oldest item."""
    with contextlib.suppress(asyncio.QueueFull):
        if q.full():
            q.get_nowait()
        q.put_nowait(item)
