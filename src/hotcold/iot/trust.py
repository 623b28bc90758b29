"""Trust in discovery: a peer proves it belongs to the deployment before it is used.

A DNS-SD announcement says only that *something* on the network claims a name in a realm
(the realm is not a secret: it is in every announcement's TXT record). Before a Biospace
uses a node or a peer Biospace it found, and before it sends it any credential, it asks it to
prove that it holds the deployment's secret, a 32-byte key shared by the deployment's nodes
and Biospaces (``hotcold keys deployment FILE``, a 0600 file like a key file):

    verifier -> GET /v1/prove?challenge=<64 hex digits, fresh random>    (no Authorization)
    prover   <- {"kind": "node" | "biospace", "id": NAME, "proof": HEX}

    proof = HMAC-SHA256(key, "hotcold-prove/1" | kind | id | ADDRESS | challenge)

``ADDRESS`` is ``host:port`` of the URL the verifier connected to, which the prover computes
from the address it serves on: a fake peer that passes a challenge on to a genuine one gets a
proof for the genuine one's address, which does not match its own. A random challenge per
attempt makes a recorded answer useless. A peer that fails (no answer, a wrong proof, a
different id than announced) is ignored and counted (``/health``: ``discovery``).
"""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import re
import secrets
import stat
from pathlib import Path
from urllib.parse import urlsplit

from hotcold.errors import ConfigError

__all__ = [
    "DEPLOYMENT_KEY_BYTES",
    "create_deployment_key",
    "load_deployment_key",
    "proof",
    "verify_peer",
]

DEPLOYMENT_KEY_BYTES = 32
FORMAT = "hotcold-deployment/1"
CHALLENGE_RE = re.compile(r"[0-9a-f]{64}")
PROVE_PATH = "/v1/prove"


def proof(key: bytes, kind: str, name: str, address: str, challenge: bytes) -> str:
    """The answer to ``challenge`` of the ``kind`` peer ``name`` serving at ``address``."""
    msg = b"\x00".join(
        (b"hotcold-prove/1", kind.encode(), name.encode(), address.encode(), challenge)
    )
    return hmac.new(key, msg, hashlib.sha256).hexdigest()


def address_of(url: str) -> str:
    """``host:port`` of an http(s) URL (the port made explicit)."""
    parts = urlsplit(url)
    port = parts.port or (443 if parts.scheme == "https" else 80)
    return f"{parts.hostname}:{port}"


async def verify_peer(url: str, kind: str, key: bytes, name: str | None = None, *,
                      timeout_s: float = 2.0, verify=True) -> str | None:  # fmt: skip
    """Challenge the ``kind`` peer at ``url``; its id if it proved it holds ``key`` (and, if
    ``name`` is given, that it is ``name``), else None. Sends no credential."""
    import httpx

    challenge = secrets.token_bytes(32)
    try:
        async with httpx.AsyncClient(timeout=timeout_s, trust_env=False, verify=verify) as client:
            r = await client.get(
                url.rstrip("/") + PROVE_PATH, params={"challenge": challenge.hex()}
            )
        body = r.json() if r.status_code == 200 else None
    except (httpx.HTTPError, OSError, ValueError):
        return None
    if not isinstance(body, dict):
        return None
    got_id, got_kind, got = body.get("id"), body.get("kind"), body.get("proof")
    if not all(isinstance(v, str) for v in (got_id, got_kind, got)) or got_kind != kind:
        return None
    if name is not None and got_id != name:
        return None
    want = proof(key, kind, got_id, address_of(url), challenge)
    return got_id if hmac.compare_digest(want, got) else None


def answer(key: bytes | None, kind: str, name: str, address: str, challenge: str):
    """The body of ``GET /v1/prove`` (a dict), or None where this server has no deployment
    key or the challenge is not 64 lower-case hex digits."""
    if key is None or not isinstance(challenge, str) or not CHALLENGE_RE.fullmatch(challenge):
        return None
    return {
        "kind": kind,
        "id": name,
        "proof": proof(key, kind, name, address, bytes.fromhex(challenge)),
    }


def load_deployment_key(path: str | os.PathLike) -> bytes:
    """The key of a deployment key file (JSON, mode 0600); ``ConfigError`` naming the file."""
    path = Path(path)
    try:
        mode = path.stat().st_mode
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"deployment key {path}: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise ConfigError(f"deployment key {path} is not valid JSON: {exc}") from None
    if os.name == "posix" and mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise ConfigError(
            f"deployment key {path} is accessible by other users (mode "
            f"{stat.S_IMODE(mode):04o}); run: chmod 600 {path}"
        )
    try:
        if doc.get("format") != FORMAT:
            raise ValueError
        key = bytes.fromhex(doc["key"])
        if len(key) < DEPLOYMENT_KEY_BYTES:
            raise ValueError
    except (AttributeError, KeyError, TypeError, ValueError):
        raise ConfigError(
            f"deployment key {path}: must be {{'format': {FORMAT!r}, 'key': "
            f"<{2 * DEPLOYMENT_KEY_BYTES} hex digits>}}"
        ) from None
    return key


def create_deployment_key(path: str | os.PathLike) -> bytes:
    """Write a fresh random deployment key to ``path`` (mode 0600; an existing file is
    refused, a key is never replaced silently); return it."""
    from hotcold.iot.files import write_private

    key = secrets.token_bytes(DEPLOYMENT_KEY_BYTES)
    doc = json.dumps({"format": FORMAT, "key": key.hex()}, indent=2) + "\n"
    try:
        write_private(path, doc, exclusive=True)
    except FileExistsError:
        raise ConfigError(f"deployment key {path} exists already") from None
    except OSError as exc:
        raise ConfigError(f"deployment key {path}: {exc.strerror or exc}") from None
    return key
