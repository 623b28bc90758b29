"""Bounds on what one HTTP request may cost the node or the Biospace.

* :class:`BodyLimit`, an ASGI middleware on every endpoint of both: a request whose body is
  larger than its path's limit gets ``413 {"detail": "request body too large: ..."}``. A
  ``Content-Length`` over the limit is refused before a byte of the body is read; a body sent
  without one (chunked) is counted as it arrives and refused as soon as it passes the limit,
  so no more than the limit is ever held in memory.
* :func:`parse_ingest`, the validation of a ``POST /v1/ingest`` body, made to run on a worker
  thread, never on the event loop: strict JSON (``NaN`` and ``Infinity`` are refused, not
  stored or echoed), the item count checked before any item is validated, then the items one
  by one, so that the thread gives the interpreter back to the event loop between items (a
  single validation call on a whole batch would hold it for the whole batch).
* :class:`StreamCap`, the most streams (SSE) one token may hold open at once on a node or a
  Biospace: one more gets ``429 {"detail": "too many open streams for this token: at most N
  at once ..."}`` (and ``Retry-After``) before any of its body is sent.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable

from fastapi import HTTPException
from fastapi.responses import JSONResponse, StreamingResponse

from hotcold.errors import ConfigError, HotColdError, ReadingError
from hotcold.iot.auth import DEFAULT_STREAMS_PER_TOKEN

__all__ = [
    "DEFAULT_MAX_BODY",
    "INGEST_MAX_BODY",
    "BodyLimit",
    "BodyTooLarge",
    "DEFAULT_STREAMS_PER_TOKEN",
    "StreamCap",
    "IngestInvalid",
    "parse_ingest",
]

#: the most any request without a documented body may carry [bytes]
DEFAULT_MAX_BODY = 16 * 1024
#: ``POST /v1/ingest``: 1000 observations of 100 ECG samples each are about 1.1 MiB as JSON
INGEST_MAX_BODY = 2 * 1024 * 1024


class BodyTooLarge(HTTPException, HotColdError):
    """A request body over the endpoint's limit: answered 413."""

    def __init__(self, limit: int) -> None:
        super().__init__(413, detail=f"request body too large: at most {limit} bytes here")


class BodyLimit:
    """ASGI middleware: at most ``limits.get(path, default)`` bytes of request body."""

    def __init__(self, app, default: int = DEFAULT_MAX_BODY, limits: dict | None = None):
        self.app = app
        self.default = int(default)
        self.limits = dict(limits or {})

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = self.limits.get(scope.get("path", ""), self.default)
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = limit + 1
                if declared > limit:
                    await _refuse(send, limit)
                    return
        seen = 0
        started = False

        async def counted() -> dict:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > limit:
                    raise BodyTooLarge(limit)
            return message

        async def sending(message: dict) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, counted, sending)
        except BodyTooLarge:
            if started:
                raise
            await _refuse(send, limit)


async def _refuse(send, limit: int) -> None:
    body = json.dumps({"detail": BodyTooLarge(limit).detail}).encode()
    await send(
        {
            "type": "http.response.start",
            "status": 413,
            "headers": [
                (b"content-type", b"application/json"),
                (b"content-length", str(len(body)).encode()),
                (b"connection", b"close"),
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})


class IngestInvalid(ReadingError):
    """An ingest body that is refused (422); ``errors`` in FastAPI's ``detail`` shape."""

    def __init__(self, errors: list[dict]) -> None:
        super().__init__(errors[0]["msg"] if errors else "invalid")
        self.errors = errors


def _no_constant(name: str):
    raise ValueError(f"{name} is not a JSON number")


def _finite(text: str) -> float:
    value = float(text)
    if value in (float("inf"), float("-inf")):
        raise ValueError(f"{text} is out of a float's range")
    return value


def parse_ingest(
    body: bytes, max_items: int, validate_one: Callable[[object], object]
) -> list[object]:
    """The validated items of an ingest body ``{"observations": [...]}`` (on a worker
    thread). Raises :class:`IngestInvalid` naming the first problem(s)."""
    try:
        doc = json.loads(body, parse_constant=_no_constant, parse_float=_finite)
    except RecursionError:
        raise IngestInvalid([_error(["body"], "json_invalid", "nested too deeply")]) from None
    except ValueError as exc:  # UnicodeDecodeError and JSONDecodeError included
        raise IngestInvalid([_error(["body"], "json_invalid", f"not JSON: {exc}")]) from None
    if not isinstance(doc, dict):
        raise IngestInvalid([_error(["body"], "model_type", "must be an object")])
    extra = sorted(set(doc) - {"observations"})
    if extra:
        raise IngestInvalid([_error(["body", extra[0]], "extra_forbidden", "not permitted")])
    items = doc.get("observations")
    if not isinstance(items, list):
        raise IngestInvalid([_error(["body", "observations"], "list_type", "must be a list")])
    if len(items) > max_items:
        raise IngestInvalid(
            [
                _error(
                    ["body", "observations"],
                    "too_long",
                    f"at most {max_items} observations per request, not {len(items)}",
                )
            ]
        )
    out, errors = [], []
    for i, item in enumerate(items):
        try:
            out.append(validate_one(item))
        except IngestInvalid as exc:
            for e in exc.errors:
                errors.append({**e, "loc": ["body", "observations", i, *e["loc"]]})
            if len(errors) >= 20:
                break
        except ValueError as exc:  # pydantic.ValidationError is a ValueError
            for e in _pydantic_errors(exc):
                errors.append({**e, "loc": ["body", "observations", i, *e["loc"]]})
            if len(errors) >= 20:
                break
    if errors:
        raise IngestInvalid(errors[:20])
    return out


def _error(loc: list, kind: str, msg: str) -> dict:
    return {"type": kind, "loc": loc, "msg": msg}


def _pydantic_errors(exc: ValueError) -> list[dict]:
    errors = getattr(exc, "errors", None)
    if errors is None:
        return [_error([], "value_error", str(exc))]
    # never the input (it may be large, or a NaN that JSON cannot carry)
    return [
        {"type": e["type"], "loc": list(e["loc"]), "msg": e["msg"]}
        for e in errors(include_url=False, include_input=False, include_context=False)
    ]


class StreamCap:
    """Counts the open streams of every token (on one event loop) and refuses one over
    ``per_token``. ``open`` is called in the handler, before the response: a stream is counted
    from the moment it is granted, so a burst of requests cannot pass the check together."""

    def __init__(self, per_token: int = DEFAULT_STREAMS_PER_TOKEN) -> None:
        if isinstance(per_token, bool) or not isinstance(per_token, int) or per_token < 1:
            raise ConfigError(
                f"max_streams_per_token: must be a whole number >= 1, got {per_token!r}"
            )
        self.per_token = per_token
        self._open: Counter[str] = Counter()
        self.refused = 0  # streams refused for their token's cap

    def count(self, token: str) -> int:
        return self._open[token]

    def refusal(self) -> JSONResponse:
        self.refused += 1
        detail = (
            f"too many open streams for this token: at most {self.per_token} at once "
            "(close one, or use another token)"
        )
        return JSONResponse({"detail": detail}, 429, headers={"Retry-After": "1"})

    def open(self, token: str) -> bool:
        """Count one more stream of ``token``; False (nothing counted) over the cap."""
        if self._open[token] >= self.per_token:
            return False
        self._open[token] += 1
        return True

    def close(self, token: str) -> None:
        self._open[token] -= 1
        if self._open[token] <= 0:
            del self._open[token]

    def response(self, token: str, body, **kwargs) -> StreamingResponse:
        """A streaming response of ``body`` that gives the stream of ``token`` back when it
        ends, however it ends (finished, client gone, server stopping)."""
        return _CountedStream(body, release=lambda: self.close(token), **kwargs)


class _CountedStream(StreamingResponse):
    def __init__(self, content, *, release: Callable[[], None], **kwargs) -> None:
        super().__init__(content, **kwargs)
        self._release = release

    async def __call__(self, scope, receive, send) -> None:
        try:
            await super().__call__(scope, receive, send)
        finally:
            release, self._release = self._release, None
            if release is not None:
                release()
