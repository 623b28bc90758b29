"""Server-sent events: the wire format (``event:``, ``id:``, ``data:`` lines) both ways."""

from __future__ import annotations

import json
from collections.abc import AsyncIterator, Iterable, Iterator
from dataclasses import dataclass

__all__ = ["Event", "encode", "parse_lines", "aparse_lines"]


@dataclass(frozen=True)
class Event:
    event: str
    data: str
    id: str | None = None

    def json(self):
        return json.loads(self.data)


def encode(event: str, data: object, id: str | int | None = None) -> bytes:
    """One event as bytes; ``data`` is written as compact JSON on one line."""
    head = f"event: {event}\n" + (f"id: {id}\n" if id is not None else "")
    return (head + "data: " + json.dumps(data, separators=(",", ":")) + "\n\n").encode()


COMMENT = b": keep-alive\n\n"


class _Parser:
    def __init__(self) -> None:
        self.event, self.data, self.id = "message", [], None

    def feed(self, line: str) -> Event | None:
        line = line.rstrip("\r\n")
        if not line:
            if not self.data:
                self.event = "message"
                return None
            ev = Event(self.event, "\n".join(self.data), self.id)
            self.event, self.data = "message", []
            return ev
        if line.startswith(":"):
            return None
        field, _, value = line.partition(":")
        value = value[1:] if value.startswith(" ") else value
        if field == "event":
            self.event = value
        elif field == "data":
            self.data.append(value)
        elif field == "id":
            self.id = value
        return None


def parse_lines(lines: Iterable[str]) -> Iterator[Event]:
    """Events from an iterable of text lines (e.g. ``httpx.Response.iter_lines()``)."""
    parser = _Parser()
    for line in lines:
        ev = parser.feed(line)
        if ev is not None:
            yield ev


async def aparse_lines(lines: AsyncIterator[str]) -> AsyncIterator[Event]:
    """Events from an async iterable of text lines (``httpx.Response.aiter_lines()``)."""
    parser = _Parser()
    async for line in lines:
        ev = parser.feed(line)
        if ev is not None:
            yield ev
