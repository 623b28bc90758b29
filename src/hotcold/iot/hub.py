"""Fan-out of stored observations to live stream subscribers.

Each observation is serialised once into its SSE frame; every subscriber has a bounded queue
of frames. A subscriber that falls behind by more than its queue is not slowed down nor are
frames dropped silently: it is marked ``overflowed`` and its stream re-reads from the store
after the last id it sent, so a slow client sees every observation exactly once.
"""

from __future__ import annotations

import asyncio
import json
from dataclasses import dataclass, field

from hotcold.iot.store import Observation

__all__ = ["Frame", "Hub", "Subscription", "sse_frame"]


@dataclass(frozen=True, slots=True)
class Frame:
    id: int
    thing: str
    data: bytes  # the complete SSE frame


def sse_frame(ob: Observation) -> Frame:
    data = json.dumps(ob.to_json(), separators=(",", ":"), allow_nan=False)
    return Frame(ob.id, ob.thing, f"event: observation\nid: {ob.id}\ndata: {data}\n\n".encode())


@dataclass(eq=False)
class Subscription:
    thing: str | None
    queue: asyncio.Queue = field(default_factory=lambda: asyncio.Queue(maxsize=Hub.QUEUE_FRAMES))
    overflowed: bool = False


class Hub:
    """Subscribers of one event loop; ``publish`` must be called on that loop."""

    QUEUE_FRAMES = 4096

    def __init__(self) -> None:
        self._subs: set[Subscription] = set()
        self.new_data = asyncio.Event()  # set on every publish (the relay waits on it)

    def subscribe(self, thing: str | None = None) -> Subscription:
        sub = Subscription(thing)
        self._subs.add(sub)
        return sub

    def unsubscribe(self, sub: Subscription) -> None:
        self._subs.discard(sub)

    @property
    def subscribers(self) -> int:
        return len(self._subs)

    def publish(self, observations: list[Observation]) -> None:
        if not observations:
            return
        frames = [sse_frame(ob) for ob in observations]
        for sub in self._subs:
            if sub.overflowed:
                continue
            for f in frames:
                if sub.thing is not None and f.thing != sub.thing:
                    continue
                try:
                    sub.queue.put_nowait(f)
                except asyncio.QueueFull:
                    sub.overflowed = True
                    break
        self.new_data.set()
        self.new_data = asyncio.Event()
