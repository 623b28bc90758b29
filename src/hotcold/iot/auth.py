"""Bearer tokens for the node's REST API: per end user, stored hashed, revocable, scoped.

A token is ``hct_`` followed by 43 URL-safe characters (32 random bytes). Only its SHA-256
is stored (a fast hash is enough for 256 bits of entropy: there is nothing to brute-force), in
the ``tokens`` table of the node's database, with a unique name, its scopes and, once revoked,
the revocation time. Scopes:

``read``
    every ``GET`` endpoint (things, datastreams, observations, latest, stream, health).
``ingest``
    ``POST /v1/ingest`` for the platforms the token is bound to. What it posts is stored as
    ``relayed-unverified``: a ``verified_by`` in its body is dropped, since nothing tells the
    node that the poster checked a platform's HMAC.
``relay``
    ``ingest``, and what it posts keeps its ``verified_by``: for a relaying node that checks
    the platforms' HMACs before it forwards (the deployment vouches for it by giving it this
    scope). Bound to platforms as an ingest token is.
``admin``
    everything.

On the first start of a node with no token, :meth:`TokenStore.ensure_admin` creates the token
``admin`` and returns it so that it is shown once; afterwards it can only be replaced
(``hotcold tokens create/revoke``). Tokens travel only in the ``Authorization: Bearer`` header,
never in a URL (so they are never in an access log); the node's access log is off.

A request without a valid token gets ``401 {"detail": "unauthorized"}`` whatever it asked
for, before the path's parameters are looked at, so the answer is the same for an existing and
a missing platform; a valid token without the scope gets ``403 {"detail": "forbidden"}``.
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import re
import secrets
import sqlite3
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from hotcold.errors import ConfigError
from hotcold.iot.files import disk_full, open_sqlite, write_failed

__all__ = [
    "ALL_THINGS",
    "SCOPES",
    "WRITE_SCOPES",
    "Principal",
    "TokenInfo",
    "TokenStore",
    "check_token",
    "require",
]

SCOPES = ("read", "ingest", "relay", "admin")
#: the scopes that write observations (bound to platforms)
WRITE_SCOPES = ("ingest", "relay")
#: how often the token of every open stream is checked again [s]: a revoked or expired
#: token's streams end within this period plus a check (documented: within 5 s)
REVALIDATE_S = 1.0
#: open streams one token may hold on one node or Biospace (``limits.StreamCap``; a dashboard
#: holds one per tab)
DEFAULT_STREAMS_PER_TOKEN = 8
TOKEN_PREFIX = "hct_"
_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._@-]{0,63}")
_TOKEN_RE = re.compile(r"hct_[A-Za-z0-9_-]{43}")


ALL_THINGS = "*"


@dataclass(frozen=True, slots=True)
class Principal:
    """Who made a request: the token's name, scopes and the platforms it may write (None:
    any, for an admin token or an ingest token bound to ``*``)."""

    name: str
    scopes: frozenset[str]
    things: frozenset[str] | None = None

    def allows(self, scope: str) -> bool:
        if "admin" in self.scopes or scope in self.scopes:
            return True
        return scope == "ingest" and "relay" in self.scopes  # a relay ingests

    def may_write(self, thing: str) -> bool:
        """Whether this token may store observations of platform ``thing``."""
        if "admin" in self.scopes:
            return True
        return self.allows("ingest") and (self.things is None or thing in self.things)

    def vouches(self) -> bool:
        """Whether what this token posts keeps the ``verified_by`` it names (a relaying node
        trusted to check HMACs, or an admin); otherwise it is stored relayed-unverified."""
        return "admin" in self.scopes or "relay" in self.scopes


@dataclass(frozen=True, slots=True)
class TokenInfo:
    name: str
    scopes: tuple[str, ...]
    created: float
    revoked: float | None
    things: tuple[str, ...] | None = None  # None: any platform
    expires: float | None = None

    def state(self, now: float | None = None) -> str:
        if self.revoked:
            return "revoked"
        if self.expires is not None and self.expires <= (time.time() if now is None else now):
            return "expired"
        return "live"


def _digest(token: str) -> bytes:
    return hashlib.sha256(token.encode("utf-8")).digest()


def check_token(
    name: str,
    scopes: tuple[str, ...] | list[str],
    things: tuple[str, ...] | list[str] | None = None,
    expires: float | None = None,
) -> tuple[tuple[str, ...], tuple[str, ...] | None]:
    """Check a token's name, scopes, platforms and expiry (:meth:`TokenStore.create`'s
    arguments) before anything is written; return the scopes and platforms without repeats.
    A bad one is a ``ConfigError`` naming it."""
    from hotcold.iot.keys import PLATFORM_ID_RE

    if not isinstance(name, str) or not _NAME_RE.fullmatch(name):
        raise ConfigError(
            f"token name {name!r} is invalid: 1-64 of A-Z a-z 0-9 . _ @ -, "
            "starting with a letter or digit"
        )
    scopes = tuple(dict.fromkeys(scopes))
    bad = [s for s in scopes if s not in SCOPES]
    if bad or not scopes:
        raise ConfigError(f"token scopes {list(scopes)!r} invalid: choose from {SCOPES}")
    if things is not None:
        things = tuple(dict.fromkeys(things))
        wrong = [t for t in things if t != ALL_THINGS and not PLATFORM_ID_RE.fullmatch(t)]
        if wrong or not things:
            raise ConfigError(f"--thing {wrong[0] if wrong else ''!r}: not a platform id")
        if not set(WRITE_SCOPES) & set(scopes):
            raise ConfigError("--thing: only an ingest or relay token is bound to platforms")
    elif set(WRITE_SCOPES) & set(scopes) and "admin" not in scopes:
        raise ConfigError(
            "an ingest or relay token must name the platforms it may write: --thing ID "
            "(repeatable), or --thing '*' for any"
        )
    if expires is not None and not expires > time.time():
        raise ConfigError("--expires: the token would be expired already")
    return scopes, things


class TokenStore:
    """The tokens of one node, in the ``tokens`` table of an SQLite file."""

    def __init__(self, path: str | Path) -> None:
        self._lock = threading.Lock()

        def schema(db) -> None:
            db.execute(
                "CREATE TABLE IF NOT EXISTS tokens (name TEXT PRIMARY KEY, digest BLOB NOT "
                "NULL UNIQUE, scopes TEXT NOT NULL, created REAL NOT NULL, revoked REAL)"
            )
            # added columns (a database of an earlier version gains them, NULL: its tokens
            # stay unbound and never expire): the platforms an ingest token may write, expiry
            columns = {row[1] for row in db.execute("PRAGMA table_info(tokens)")}
            for column in ("things TEXT", "expires REAL"):
                if column.split()[0] not in columns:
                    with contextlib.suppress(sqlite3.OperationalError):  # added by a neighbour
                        db.execute(f"ALTER TABLE tokens ADD COLUMN {column}")

        # 0600 (and so its WAL and SHM files); a full disk: one line, nothing left behind
        self._db, self.path = open_sqlite(path, "token database", schema)

    def create(
        self,
        name: str,
        scopes: tuple[str, ...] | list[str] = ("read",),
        *,
        things: tuple[str, ...] | list[str] | None = None,
        expires: float | None = None,
    ) -> str:
        """A new token named ``name`` with ``scopes``; returns the token (the only time it is
        seen: only its hash is kept). A name in use (even revoked) is refused.

        ``things``: the platform ids an ``ingest`` token may write (required for one, ``["*"]``
        for any); ``expires``: the Unix time at which the token stops being valid."""
        scopes, things = check_token(name, scopes, things, expires)
        stored_things = (
            None if things is None else ALL_THINGS if ALL_THINGS in things else " ".join(things)
        )
        token = TOKEN_PREFIX + secrets.token_urlsafe(32)
        with self._lock:
            try:
                self._db.execute(
                    "INSERT INTO tokens (name, digest, scopes, created, things, expires) "
                    "VALUES (?, ?, ?, ?, ?, ?)",
                    (name, _digest(token), " ".join(scopes), time.time(), stored_things, expires),
                )
            except sqlite3.IntegrityError:
                raise ConfigError(f"a token named {name!r} exists already") from None
            except sqlite3.Error as exc:
                if disk_full(exc):  # one line, and no token: the insert was rolled back
                    raise write_failed(self.path, exc) from None
                raise
        return token

    def ensure_admin(self) -> str | None:
        """Create the token ``admin`` (scope admin) when the store has no token at all; return
        it, or None when tokens exist already."""
        with self._lock:
            n = self._db.execute("SELECT COUNT(*) FROM tokens").fetchone()[0]
        return self.create("admin", ("admin",)) if n == 0 else None

    def revoke(self, name: str) -> bool:
        """Revoke the token ``name`` (at once: it is checked on every request, and every
        ``REVALIDATE_S`` for every open stream); False when there is no such live token."""
        with self._lock:
            cur = self._db.execute(
                "UPDATE tokens SET revoked = ? WHERE name = ? AND revoked IS NULL",
                (time.time(), name),
            )
        return cur.rowcount == 1

    def list(self) -> list[TokenInfo]:
        with self._lock:
            rows = self._db.execute(
                "SELECT name, scopes, created, revoked, things, expires FROM tokens "
                "ORDER BY created"
            ).fetchall()
        return [TokenInfo(n, tuple(s.split()), c, r, _things(t), e) for n, s, c, r, t, e in rows]

    def verify(self, token: str | None) -> Principal | None:
        """The principal of a live (not revoked, not expired) token, or None."""
        if not token or not _TOKEN_RE.fullmatch(token):
            return None
        digest = _digest(token)
        with self._lock:
            row = self._db.execute(
                "SELECT name, digest, scopes, things, expires FROM tokens "
                "WHERE digest = ? AND revoked IS NULL",
                (digest,),
            ).fetchone()
        if row is None or not hmac.compare_digest(row[1], digest):
            return None
        if row[4] is not None and row[4] <= time.time():
            return None
        things = _things(row[3])
        return Principal(row[0], frozenset(row[2].split()), None if things is None else
                         frozenset(things))  # fmt: skip

    def invalid(self, tokens) -> set[str]:
        """Those of ``tokens`` that are no longer valid (revoked, expired or unknown)."""
        return {t for t in tokens if self.verify(t) is None}

    def close(self) -> None:
        with self._lock:
            self._db.close()


def _things(text: str | None) -> tuple[str, ...] | None:
    return None if text is None or text == ALL_THINGS else tuple(text.split())


def require(tokens: TokenStore, scope: str):
    """A FastAPI dependency that admits a request whose bearer token has ``scope``; it returns
    the ``Principal`` (401 without a valid token, 403 without the scope)."""
    from fastapi import Depends, HTTPException
    from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

    if scope not in SCOPES:
        raise ValueError(f"unknown scope {scope!r}")
    bearer = HTTPBearer(auto_error=False, description="a node token: Authorization: Bearer hct_...")

    def dependency(
        credentials: HTTPAuthorizationCredentials | None = Depends(bearer),  # noqa: B008
    ) -> Principal:
        principal = None
        if credentials is not None and credentials.scheme.lower() == "bearer":
            principal = tokens.verify(credentials.credentials)
        if principal is None:
            raise HTTPException(
                status_code=401, detail="unauthorized", headers={"WWW-Authenticate": "Bearer"}
            )
        if not principal.allows(scope):
            raise HTTPException(status_code=403, detail="forbidden")
        return principal

    return dependency
