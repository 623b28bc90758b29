"""Fan-out of stored observations to live stream subscribers.

Each observation is serialised once into its SSE frame; every subscriber has a bounded queue
of frames (a deque and an event: no future, task or timer per frame). A subscriber that falls
behind by more than its queue is not slowed down nor are frames dropped silently: it is marked
``overflowed`` and its stream re-reads from the store after the last id it sent, so a slow
client sees every observation exactly once. ``beat`` wakes every subscriber for its heartbeat
(one timer for all of them).
"""

from __future__ import annotations

import asyncio
import json
from collections import deque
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
    frames: deque = field(default_factory=deque)
    wake: asyncio.Event = field(default_factory=asyncio.Event)
    overflowed: bool = False
    beat: bool = False  # a heartbeat is due
    closed: bool = False  # the hub is closing: send what is queued, then end the stream
    token: str | None = None  # the bearer token the stream was opened with
    revoked: bool = False  # its token was revoked or expired: end the stream now

    def take(self) -> list[Frame]:
        """Every queued frame, oldest first (and clear the wake-up)."""
        self.wake.clear()
        out = list(self.frames)
        self.frames.clear()
        return out


class Hub:
    """Subscribers of one event loop; ``publish`` must be called on that loop."""

    QUEUE_FRAMES = 4096

    def __init__(self) -> None:
        self._subs: set[Subscription] = set()
        self.overflows = 0  # times a subscriber fell behind and was caught up from the store
        self.new_data = asyncio.Event()  # set on every publish (the relay waits on it)
        self.closed = False

    def subscribe(self, thing: str | None = None, token: str | None = None) -> Subscription:
        sub = Subscription(thing, closed=self.closed, token=token)
        if self.closed:  # a request that raced the node's stop: its stream ends at once
            sub.wake.set()
        self._subs.add(sub)
        return sub

    def unsubscribe(self, sub: Subscription) -> None:
        self._subs.discard(sub)

    @property
    def subscribers(self) -> int:
        return len(self._subs)

    def publish(self, observations: list[Observation], frames: list[Frame] | None = None) -> None:
        """Queue ``observations`` for every subscriber; ``frames``: their SSE frames, if the
        caller made them already (off the loop)."""
        if not observations:
            return
        if frames is None:
            frames = [sse_frame(ob) for ob in observations]
        for sub in self._subs:
            if sub.overflowed:
                continue
            mine = frames if sub.thing is None else [f for f in frames if f.thing == sub.thing]
            if not mine:
                continue
            if len(sub.frames) + len(mine) > self.QUEUE_FRAMES:
                sub.overflowed = True
                sub.frames.clear()
                self.overflows += 1
            else:
                sub.frames.extend(mine)
            sub.wake.set()
        self.new_data.set()
        self.new_data = asyncio.Event()

    def close(self) -> None:
        """End every subscriber's stream once its queued frames are sent (the node is
        stopping): clients see a complete response, not a connection cut at the server's
        shutdown timeout, and reconnect with their ``Last-Event-ID``."""
        self.closed = True
        for sub in self._subs:
            sub.closed = True
            sub.wake.set()

    def tokens(self) -> set[str]:
        """The tokens of the open streams."""
        return {sub.token for sub in self._subs if sub.token is not None}

    def revoke(self, dead: set[str]) -> int:
        """End every stream opened with a token in ``dead`` at once; the number ended."""
        n = 0
        for sub in self._subs:
            if sub.token in dead and not sub.revoked:
                sub.revoked = True
                sub.wake.set()
                n += 1
        return n

    async def run_revalidation(self, verify, period_s: float) -> None:
        """Every ``period_s``, check the token of every open stream (``verify(tokens)`` -> the
        set of those no longer valid, run off the loop) and end the streams of a revoked or
        expired one: a stream ends within ``period_s`` plus one check of its token revoked."""
        loop = asyncio.get_running_loop()
        while True:
            await asyncio.sleep(period_s)
            live = self.tokens()
            if live:
                dead = await loop.run_in_executor(None, verify, live)
                if dead:
                    self.revoke(dead)

    def beat(self) -> None:
        """Mark a heartbeat due on every subscriber and wake it."""
        for sub in self._subs:
            sub.beat = True
            sub.wake.set()

    async def run_heartbeat(self, period_s: float) -> None:
        while True:
            await asyncio.sleep(period_s)
            self.beat()
