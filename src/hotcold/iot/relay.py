"""Store-and-forward relaying of a node's observations to an upstream node (the MANET hop).

The node's own store is the durable outbox: every observation it holds (received over the
air or ingested from a downstream node) has an increasing id, and the relay keeps one
acknowledged cursor per upstream (``relay:<url>`` in the store's cursors). A round:

1. read up to ``batch`` observations with ``id > cursor`` (oldest first);
2. ``POST <upstream>/v1/ingest`` them; the upstream stores each ``(thing, seq)`` at most once
   (UNIQUE) and answers 200 only after its transaction committed;
3. on 200, move the cursor to the last id sent and store it (durably).

If the link is down, step 2 fails and is retried with back-off (0.1 s doubling to
``max_backoff_s``), the cursor stays, nothing is skipped. If the relay dies between 2 and 3,
the batch is sent again and the upstream drops the duplicates. Hence: nothing accepted is lost
while a link is down and nothing is duplicated when it returns. Chains (A → B → C) and even
cycles work, since a duplicate is not stored again and so not forwarded again.

Each observation goes up as stored, with ``verified_by`` (the node that checked its
platform's HMAC, which the upstream keeps only when the relay's token has scope ``relay``: an
ingest token's claim is dropped) and the upstream records the token that posted it
(``relayed_by``); one posted to this node with no check behind it stays
``relayed-unverified`` upstream. ``verified_only`` forwards only what some node verified.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from dataclasses import dataclass
from pathlib import Path

__all__ = ["RelayConfig", "Relay", "read_token_file"]

log = logging.getLogger("hotcold.iot.relay")


def read_token_file(path: str | Path) -> str:
    """The token in a file (its first line); a token is never given on a command line."""
    from hotcold.errors import ConfigError

    try:
        token = Path(path).read_text(encoding="utf-8").strip().splitlines()[0].strip()
    except (OSError, IndexError) as exc:
        raise ConfigError(
            f"token file {path}: {getattr(exc, 'strerror', None) or 'empty'}"
        ) from None
    return token


@dataclass(frozen=True)
class RelayConfig:
    upstream: str  # base URL of the upstream node, e.g. http://127.0.0.1:8081
    token: str  # a token of the upstream with scope relay (ingest: arrives unverified)
    batch: int = 500  # observations per POST (<= models.MAX_INGEST_BATCH)
    max_backoff_s: float = 2.0
    timeout_s: float = 10.0
    verify: object = True  # httpx's verify: an https upstream's CA (tls.client_verify)
    verified_only: bool = False  # forward only observations some node verified (verified_by)


class Relay:
    """Forwards everything in ``node``'s store to one upstream (run on the node's loop)."""

    def __init__(self, node, config: RelayConfig) -> None:
        self.node = node
        self.config = config
        self.cursor_name = f"relay:{config.upstream.rstrip('/')}"
        self.cursor = node.store.get_cursor(self.cursor_name)
        self.sent = 0  # observations acknowledged by the upstream (this run)
        self.withheld = 0  # relayed-unverified observations not forwarded (verified_only)
        self.failures = 0  # failed rounds (link down, upstream error)
        self.connected = False

    async def run(self) -> None:
        import httpx

        cfg = self.config
        headers = {"Authorization": f"Bearer {cfg.token}"}
        backoff = 0.1
        async with httpx.AsyncClient(
            base_url=cfg.upstream,
            headers=headers,
            timeout=cfg.timeout_s,
            verify=cfg.verify,
            trust_env=False,
        ) as client:
            while True:
                wake = self.node.hub.new_data
                batch = await self.node.read(self.node.store.after, self.cursor, limit=cfg.batch)
                if not batch:
                    with contextlib.suppress(TimeoutError):
                        await asyncio.wait_for(wake.wait(), 1.0)
                    continue
                send = batch
                if cfg.verified_only:
                    send = [ob for ob in batch if ob.verified_by is not None]
                    if not send:  # nothing of it may go up: move on past it
                        self.withheld += len(batch)
                        self.cursor = batch[-1].id
                        await self.node.read(
                            self.node.store.set_cursor, self.cursor_name, self.cursor
                        )
                        continue
                body = {"observations": [ob.to_json() for ob in send]}
                try:
                    r = await client.post("/v1/ingest", json=body)
                    ok = r.status_code == 200
                    if not ok:
                        log.warning("upstream %s answered %d", cfg.upstream, r.status_code)
                except httpx.HTTPError as exc:
                    ok = False
                    log.debug("upstream %s unreachable: %s", cfg.upstream, exc)
                self.connected = ok
                if not ok:
                    self.failures += 1
                    await asyncio.sleep(backoff)
                    backoff = min(backoff * 2, cfg.max_backoff_s)
                    continue
                backoff = 0.1
                self.cursor = batch[-1].id
                await self.node.read(self.node.store.set_cursor, self.cursor_name, self.cursor)
                self.sent += len(send)
                self.withheld += len(batch) - len(send)
