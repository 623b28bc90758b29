"""The end-user system: find a Biospace, discover the services, read and follow their data.

An end-user system talks to one Biospace only; through it, it reaches every service of the
federation (the Biospace relays requests for services that its peers host).

>>> # c = BiospaceClient("http://127.0.0.1:8710", token)
>>> # for s in c.services(): print(s["id"], [t["id"] for t in s["things"]])
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import quote

import httpx

from hotcold.errors import ConfigError, HotColdError
from hotcold.iot.discovery import BIOSPACE_SERVICE, DEFAULT_REALM, LOOPBACK, parse_peer_url
from hotcold.iot.sse import Event, parse_lines

__all__ = [
    "AccessDenied",
    "BiospaceClient",
    "NotFound",
    "Unreachable",
    "find_biospace",
    "flatten",
    "read_token",
]

TOKEN_ENV = "HOTCOLD_TOKEN"
BIOSPACE_ENV = "HOTCOLD_BIOSPACE"


class AccessDenied(HotColdError):
    """The Biospace refused the token (401) or its scope (403)."""


class Unreachable(HotColdError):
    """No Biospace answers at the given address, or none was found."""


class NotFound(HotColdError):
    """No service offers the platform or resource asked for."""


def read_token(token_file: Path | None) -> str:
    """The token from ``token_file`` (first line) or else from ``$HOTCOLD_TOKEN``."""
    if token_file is not None:
        try:
            text = Path(token_file).read_text(encoding="utf-8")
        except OSError as exc:
            raise ConfigError(f"--token-file {token_file}: {exc.strerror or exc}") from None
        token = text.strip().splitlines()[0].strip() if text.strip() else ""
        if not token:
            raise ConfigError(f"--token-file {token_file}: the file is empty")
        return token
    token = os.environ.get(TOKEN_ENV, "").strip()
    if not token:
        raise ConfigError(
            f"no token: pass --token-file FILE or set ${TOKEN_ENV} (a token is never taken "
            "from the command line, where it would show in process lists and shell history)"
        )
    return token


def find_biospace(
    url: str | None, *, realm: str = DEFAULT_REALM, wait_s: float = 2.0, interfaces=LOOPBACK
) -> str:
    """``url``, else ``$HOTCOLD_BIOSPACE``, else the first Biospace DNS-SD finds in ``realm``."""
    url = url or os.environ.get(BIOSPACE_ENV) or None
    if url:
        return parse_peer_url(url, what="--biospace")
    import threading

    from hotcold.iot.discovery import Browser

    found: list[str] = []
    event = threading.Event()

    def added(peer) -> None:
        found.append(peer.url)
        event.set()

    with Browser([BIOSPACE_SERVICE], added, lambda p: None, realm=realm, interfaces=interfaces):
        event.wait(wait_s)
    if not found:
        raise Unreachable(
            f"no Biospace found by DNS-SD in realm {realm!r} within {wait_s:g} s; pass "
            f"--biospace URL or set ${BIOSPACE_ENV}"
        )
    return found[0]


class BiospaceClient:
    """A Biospace's REST API, synchronously."""

    def __init__(self, url: str, token: str, *, timeout_s: float = 5.0, verify=True) -> None:
        self.url = parse_peer_url(url, what="--biospace")
        self._http = httpx.Client(
            base_url=self.url,
            headers={"Authorization": f"Bearer {token}"},
            timeout=httpx.Timeout(timeout_s),
            trust_env=False,
            verify=verify,  # an https Biospace's CA (hotcold.iot.tls.client_verify)
        )

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> BiospaceClient:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _get(self, path: str, **params):
        try:
            r = self._http.get(path, params={k: v for k, v in params.items() if v is not None})
        except httpx.HTTPError as exc:
            raise Unreachable(f"the Biospace at {self.url} does not answer: {exc}") from None
        self._check(r, path)
        return r.json()

    def _check(self, r: httpx.Response, what: str) -> None:
        if r.status_code == 401:
            raise AccessDenied(f"the Biospace at {self.url} refused the token (401)")
        if r.status_code == 403:
            raise AccessDenied(f"the Biospace at {self.url} does not allow this token {what}")
        if r.status_code == 404:
            raise NotFound(f"{what}: not found at {self.url}")
        if r.status_code >= 400:
            try:
                detail = r.json().get("detail")
            except ValueError:
                detail = r.text[:200]
            raise Unreachable(
                f"{what}: the Biospace at {self.url} answered {r.status_code}: {detail}"
            )

    def health(self) -> dict:
        return self._get("/health")

    def services(self) -> list[dict]:
        return self._get("/v1/services")

    def find(self, platform: str) -> dict:
        """The service that offers ``platform``: a live one before a stale one, local first."""
        offers = [s for s in self.services() if any(t["id"] == platform for t in s["things"])]
        if not offers:
            raise NotFound(f"no service in the federation offers platform {platform!r}")
        offers.sort(key=lambda s: (s.get("stale", False), not s.get("local", False)))
        return offers[0]

    def latest(self, sid: str, thing: str) -> dict:
        return self._get(
            f"/v1/services/{quote(sid, safe='')}/things/{quote(thing, safe='')}/latest"
        )

    def observations(
        self,
        sid: str,
        thing: str,
        *,
        since: float | None = None,
        until: float | None = None,
        page: int = 1000,
    ) -> Iterator[dict]:
        """Every observation of ``thing`` in [since, until), page by page (``after_id``)."""
        after = None
        path = f"/v1/services/{quote(sid, safe='')}/things/{quote(thing, safe='')}/observations"
        for _ in range(1_000_000):  # bounded: at most 1e9 observations
            body = self._get(path, since=since, until=until, after_id=after, limit=page)
            yield from body["items"]
            after = body.get("next_after_id")
            if not after or not body["items"]:
                return

    def stream(
        self,
        sid: str,
        thing: str | None = None,
        *,
        after_id: int | None = None,
        retry_s: float = 1.0,
        reconnect: bool = True,
    ) -> Iterator[Event]:
        """The live stream (``observation`` and ``status`` events), resumed after a break."""
        last = after_id
        path = f"/v1/services/{quote(sid, safe='')}/stream"
        while True:
            headers = {"Last-Event-ID": str(last)} if last is not None else {}
            try:
                with self._http.stream(
                    "GET",
                    path,
                    params={"thing": thing} if thing else None,
                    headers=headers,
                    timeout=httpx.Timeout(5.0, read=None),
                ) as r:
                    if r.status_code != 200:
                        r.read()
                        self._check(r, path)
                    for ev in parse_lines(r.iter_lines()):
                        if ev.event == "observation" and ev.id:
                            last = int(ev.id)
                        yield ev
                        if ev.event in ("retired",):
                            return
            except httpx.HTTPError as exc:
                if not reconnect:
                    raise Unreachable(f"the stream from {self.url} broke: {exc}") from None
            if not reconnect:
                return
            time.sleep(retry_s)


READING_COLUMNS = (
    "heart_rate_bpm",
    "spo2_pct",
    "body_temp_c",
    "breathing_rate_bpm",
    "airflow",
    "skin_conductance_us",
    "skin_resistance_kohm",
    "body_position",
    "ecg_mv",
)
COLUMNS = (
    "id",
    "thing",
    "seq",
    "time",
    "received",
    "rssi_dbm",
    *READING_COLUMNS,
    "robot_x",
    "robot_y",
    "target_x",
    "target_y",
    "verified_by",
    "provenance",
)


def flatten(obs: dict) -> dict:
    """One observation as one flat row (``COLUMNS``); ``ecg_mv`` as space-separated mV."""
    r = obs.get("readings") or {}
    row = {k: obs.get(k) for k in ("id", "thing", "seq", "time", "received", "rssi_dbm")}
    for k in READING_COLUMNS:
        v = r.get(k)
        row[k] = " ".join(f"{x:g}" for x in v) if k == "ecg_mv" and isinstance(v, list) else v
    for who in ("robot", "target"):
        p = obs.get(who) or {}
        row[f"{who}_x"], row[f"{who}_y"] = p.get("x"), p.get("y")
    row["verified_by"], row["provenance"] = obs.get("verified_by"), obs.get("provenance")
    return row
