"""The sensor node's REST API (FastAPI): the contract in ``docs/iot.md``.

Every route, ``/openapi.json`` included, requires ``Authorization: Bearer <token>``; the
token check runs before any parameter is looked at (``auth.require``).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from dataclasses import asdict, replace
from typing import Annotated

from fastapi import APIRouter, Depends, FastAPI, Header, HTTPException, Query, Request
from fastapi.responses import JSONResponse, Response, StreamingResponse

from hotcold.iot.auth import Principal, require
from hotcold.iot.hub import sse_frame
from hotcold.iot.limits import (
    DEFAULT_MAX_BODY,
    INGEST_MAX_BODY,
    BodyLimit,
    IngestInvalid,
    parse_ingest,
)
from hotcold.iot.models import (
    MAX_INGEST_BATCH,
    Datastream,
    Health,
    IngestBatch,
    IngestedObservation,
    IngestResult,
    ObservationModel,
    ObservationPage,
    StreamHealth,
    Thing,
    UdpHealth,
)
from hotcold.iot.packet import ECG_RATE_HZ, VITALS
from hotcold.iot.store import Observation
from hotcold.iot.trust import answer
from hotcold.iot.udpstats import udp_stats

__all__ = ["DATASTREAMS", "build_app"]

#: the datastreams of every platform
DATASTREAMS: tuple[Datastream, ...] = (
    *(Datastream(name=v.name, unit=v.unit, description=v.description) for v in VITALS),
    Datastream(
        name="ecg_mv",
        unit="mV",
        description=f"electrocardiogram samples at {ECG_RATE_HZ:g} Hz ending at the packet's time",
    ),
    Datastream(name="body_position", unit="class", description="body position (accelerometer)"),
    Datastream(name="rssi_dbm", unit="dBm", description="signal strength at the receiving node"),
)
_STREAM_NAMES = [d.name for d in DATASTREAMS]
MAX_PAGE = 1000
#: a stream writes at most once per this interval [s]: under load, each write to a socket
#: costs more than the events in it, so batching them bounds the node's CPU per event
COALESCE_S = 0.01
BACKLOG_PAGE = 500
NOT_FOUND = {404: {"description": "no such thing (for an authorised caller)"}}
AUTH_ERRORS = {
    401: {"description": "no valid bearer token"},
    403: {"description": "the token lacks the scope"},
}
_Since = Annotated[float | None, Query(allow_inf_nan=False, description="time >= since [Unix s]")]
_Until = Annotated[float | None, Query(allow_inf_nan=False, description="time <= until [Unix s]")]


def build_app(node) -> FastAPI:
    """The FastAPI application of a started ``node.SensorNode``."""
    from hotcold import __version__

    read = Depends(require(node.tokens, "read"))
    ingest = Depends(require(node.tokens, "ingest"))
    app = FastAPI(
        title="hotcold sensor node",
        version=__version__,
        description="Readings of the sensor platforms this node receives (the regional network).",
        openapi_url=None,
        docs_url=None,
        redoc_url=None,
    )
    router = APIRouter(responses=AUTH_ERRORS)

    async def known(thing: str) -> None:
        if thing not in node.last_seen:
            raise HTTPException(status_code=404, detail="no such thing")

    @router.get("/health", response_model=Health, dependencies=[read])
    async def health() -> Health:
        udp = None
        if node.udp_socket is not None:
            with contextlib.suppress(OSError):  # closed: the node is stopping
                udp = UdpHealth(**asdict(await node.read(udp_stats, node.udp_socket)))
        return Health(
            node_id=node.node_id,
            platforms=len(node.last_seen),
            stored=node.stored,
            rejected=dict(node.rejected),
            store_failures=node.store_failures,
            udp=udp,
            streams=StreamHealth(
                open=node.hub.subscribers,
                max_per_token=node.streams.per_token,
                refused=node.streams.refused,
            ),
        )

    @router.get("/v1/things", response_model=list[Thing], dependencies=[read])
    async def things() -> list[Thing]:
        return [
            Thing(id=t, name=t, last_seen=seen, datastreams=_STREAM_NAMES)
            for t, seen in sorted(node.last_seen.items())
        ]

    @router.get(
        "/v1/things/{thing}/datastreams",
        response_model=list[Datastream],
        dependencies=[read],
        responses=NOT_FOUND,
    )
    async def datastreams(thing: str) -> list[Datastream]:
        await known(thing)
        return list(DATASTREAMS)

    @router.get(
        "/v1/things/{thing}/observations",
        response_model=ObservationPage,
        dependencies=[read],
        responses=NOT_FOUND,
    )
    async def observations(
        thing: str,
        since: _Since = None,
        until: _Until = None,
        after_id: Annotated[int | None, Query(ge=0, le=2**63 - 1)] = None,
        limit: Annotated[int, Query(ge=1, le=MAX_PAGE)] = 100,
    ) -> ObservationPage:
        await known(thing)

        def page() -> bytes:  # on a worker thread: a page of 1000 is 100 ms of CPU
            rows = node.store.query(thing, since=since, until=until, after_id=after_id, limit=limit)
            # item by item: one json.dumps of the whole page would hold the interpreter (and
            # so the event loop) for its whole length
            items = b",".join(_dumps(r.to_json()) for r in rows)
            nxt = _dumps(rows[-1].id if len(rows) == limit else None)
            return b'{"items":[' + items + b'],"next_after_id":' + nxt + b"}"

        return Response(await node.read(page), media_type="application/json")

    @router.get(
        "/v1/things/{thing}/latest",
        response_model=ObservationModel,
        dependencies=[read],
        responses=NOT_FOUND,
    )
    async def latest(thing: str) -> dict:
        await known(thing)
        ob = await node.read(node.store.latest, thing)
        if ob is None:
            raise HTTPException(status_code=404, detail="no such thing")
        return ob.to_json()

    @router.get(
        "/v1/stream",
        response_class=StreamingResponse,
        dependencies=[read],
        responses={
            200: {
                "description": "server-sent events: `event: observation`, `id: <observation "
                "id>`, `data: <Observation JSON>`; a comment heartbeat every 15 s",
                "content": {"text/event-stream": {"schema": {"type": "string"}}},
            },
            429: {"description": "this token holds as many open streams as it may"},
        },
    )
    async def stream(
        request: Request,
        thing: Annotated[str | None, Query(description="only this platform")] = None,
        last_event_id: Annotated[
            int | None,
            Header(ge=0, le=2**63 - 1, description="resume after this id (Last-Event-ID)"),
        ] = None,
    ) -> StreamingResponse:
        token = request.headers.get("authorization", "").partition(" ")[2].strip()
        if not node.streams.open(token):
            return node.streams.refusal()
        return node.streams.response(
            token,
            _events(node, thing, last_event_id, token),
            media_type="text/event-stream",
            headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
        )

    @router.post(
        "/v1/ingest",
        response_model=IngestResult,
        openapi_extra={
            "requestBody": {
                "required": True,
                "content": {"application/json": {"schema": {"$ref": INGEST_SCHEMA_REF}}},
            }
        },
        responses={
            413: {"description": f"a body of more than {INGEST_MAX_BODY} bytes"},
            422: {"description": "an invalid body (nothing of it is stored)"},
        },
    )
    async def ingest_batch(
        request: Request,
        principal: Principal = ingest,  # noqa: B008 - FastAPI's dependency
    ) -> IngestResult:
        # the body (at most INGEST_MAX_BODY: BodyLimit) is validated on a worker thread, item
        # by item, never on the event loop: a full batch would hold the loop for 150 ms
        body = await request.body()
        try:
            obs = await node.validate(
                parse_ingest, body, MAX_INGEST_BATCH, _ingested_at(time.time())
            )
        except IngestInvalid as exc:
            return JSONResponse({"detail": exc.errors}, 422)
        foreign = sorted({ob.thing for ob in obs if not principal.may_write(ob.thing)})
        if foreign:  # the whole batch, before anything of it is stored
            return JSONResponse(
                {"detail": f"forbidden: this token may not write platform {foreign[0]!r}"}, 403
            )
        # recorded: which token posted them; the node that checked each one's HMAC
        # (``verified_by``) is kept only from a token the deployment trusts to check (scope
        # relay): an ingest token's claim is dropped, and what it posts is relayed-unverified
        vouched = principal.vouches()
        obs = [
            replace(ob, relayed_by=principal.name, verified_by=ob.verified_by if vouched else None)
            for ob in obs
        ]
        stored = await node.insert(obs)
        return IngestResult(accepted=len(stored), duplicates=len(obs) - len(stored))

    @app.get("/v1/prove", include_in_schema=False)
    async def prove(challenge: str = "") -> JSONResponse:
        """No token: a Biospace asks this before it sends one (``iot/trust.py``)."""
        body = answer(node.deployment_key, "node", node.node_id, node.prove_address, challenge)
        if body is None:
            return JSONResponse({"detail": "no proof here"}, 404)
        return JSONResponse(body)

    @app.get("/openapi.json", include_in_schema=False, dependencies=[read])
    async def openapi() -> JSONResponse:
        return JSONResponse(app.openapi())

    app.include_router(router)
    _document_ingest_body(app)
    app.add_middleware(BodyLimit, default=DEFAULT_MAX_BODY, limits={"/v1/ingest": INGEST_MAX_BODY})
    return app


INGEST_SCHEMA_REF = "#/components/schemas/IngestBatch"


def _dumps(value) -> bytes:
    return json.dumps(value, separators=(",", ":"), allow_nan=False).encode()


def _ingested_at(now: float):
    """The validation of one observation of an ingest body at the node's time ``now``: the
    model (``IngestedObservation``), then its seq and time no further ahead of the node's
    clock than a packet's may be (``node.SEQ_AHEAD_MS``)."""
    from hotcold.iot.node import SEQ_AHEAD_MS, seq_limit

    def validate(item) -> Observation:
        ob = Observation.from_json(IngestedObservation.model_validate(item).model_dump())
        ahead = f"more than {SEQ_AHEAD_MS // 3_600_000} h ahead of this node's clock"
        if ob.seq > seq_limit(now):
            raise IngestInvalid([{"type": "seq_ahead", "loc": ["seq"], "msg": ahead}])
        if ob.time > now + SEQ_AHEAD_MS / 1000:
            raise IngestInvalid([{"type": "time_ahead", "loc": ["time"], "msg": ahead}])
        return ob

    return validate


def _document_ingest_body(app: FastAPI) -> None:
    """Put ``IngestBatch`` (and the models it uses) into the schema's components: the ingest
    route reads its body itself (off the loop), so FastAPI does not know the model."""
    generate = app.openapi

    def openapi() -> dict:
        if app.openapi_schema is not None:
            return app.openapi_schema
        schema = generate()
        components = schema.setdefault("components", {}).setdefault("schemas", {})
        body = IngestBatch.model_json_schema(
            ref_template="#/components/schemas/{model}", mode="validation"
        )
        for name, sub in body.pop("$defs", {}).items():
            components.setdefault(name, sub)
        components["IngestBatch"] = body
        app.openapi_schema = schema
        return schema

    app.openapi = openapi  # type: ignore[method-assign]


async def _events(node, thing: str | None, last_event_id: int | None, token: str):
    """The SSE body: the backlog after ``last_event_id`` (from the store), then live frames,
    each id exactly once and in order; a comment heartbeat every ``node.heartbeat_s``, at which
    the token is checked again (a revoked token ends the stream)."""
    hub = node.hub
    sub = hub.subscribe(thing, token)
    try:
        yield b"retry: 1000\n: connected\n\n"
        last = 0
        if last_event_id is not None:
            last = last_event_id
            async for chunk, upto in _backlog(node, thing, last_event_id):
                yield chunk
                last = upto
        loop = asyncio.get_running_loop()
        sent_at = 0.0
        while True:
            # an overflow while the backlog was read sets no wake-up that is still pending (the
            # take below clears it, and the hub skips an overflowed subscriber): without this
            # check the stream slept until the next heartbeat (15 s)
            if not sub.overflowed:
                await sub.wake.wait()
            linger = sent_at + COALESCE_S - loop.time()
            if linger > 0:  # gather what arrives meanwhile into one write
                await asyncio.sleep(linger)
            if sub.revoked:  # its token was revoked or expired (Hub.run_revalidation)
                return
            if sub.overflowed:  # fell behind: what the queue lost is in the store
                sub.take()
                sub.overflowed = False
                async for chunk, upto in _backlog(node, thing, last):
                    yield chunk
                    last = upto
            out = []
            for f in sub.take():
                if f.id > last:
                    out.append(f.data)
                    last = f.id
            if sub.beat:
                sub.beat = False
                if node.tokens.verify(token) is None:
                    return
                out.append(b": heartbeat\n\n")
            if out:
                sent_at = loop.time()
                yield b"".join(out)
            if sub.closed:
                return
    finally:
        hub.unsubscribe(sub)


async def _backlog(node, thing: str | None, last: int):
    def page(after: int) -> tuple[bytes, int | None]:  # on a worker thread: 60 ms of CPU
        rows = node.store.after(after, thing=thing, limit=BACKLOG_PAGE)
        if not rows:
            return b"", None
        return b"".join(sse_frame(ob).data for ob in rows), rows[-1].id

    while True:
        chunk, upto = await node.read(page, last)
        if upto is None:
            return
        last = upto
        yield chunk, last
