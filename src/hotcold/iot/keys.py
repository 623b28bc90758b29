"""Per-platform HMAC keys, provisioned in a key file (never in code).

A key file is JSON, readable by its owner only (mode 0600; a file that others may read is
refused, as ssh refuses a private key)::

    {"format": "hotcold-keys/1", "platforms": {"P1": "<64 hex digits>", ...}}

The sensor node loads the keys of every platform it accepts; a platform needs only its own.
``hotcold keys add FILE ID`` creates the file or adds a fresh random key to it.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import stat
from pathlib import Path

from hotcold.iot.errors import KeyFileError
from hotcold.iot.files import write_private

__all__ = ["KEY_BYTES", "PLATFORM_ID_RE", "add_platform", "check_platform_id", "load_keys"]

FORMAT = "hotcold-keys/1"
KEY_BYTES = 32  # HMAC-SHA256 keys [bytes]; shorter keys are refused
#: a platform id: 1-32 characters, letters, digits, '.', '_', '-', starting alphanumeric
PLATFORM_ID_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,31}")


def check_platform_id(platform_id: str) -> str:
    """Return ``platform_id`` if it is a valid platform id, else raise ``KeyFileError``."""
    if not isinstance(platform_id, str) or not PLATFORM_ID_RE.fullmatch(platform_id):
        raise KeyFileError(
            f"platform id {platform_id!r} is invalid: 1-32 of A-Z a-z 0-9 . _ -, "
            "starting with a letter or digit"
        )
    return platform_id


def load_keys(path: str | os.PathLike) -> dict[str, bytes]:
    """The keys of a key file, by platform id. Raises ``KeyFileError`` naming what is wrong."""
    path = Path(path)
    try:
        mode = path.stat().st_mode
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise KeyFileError(f"key file {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise KeyFileError(f"key file {path} is not a text (JSON) file") from None
    if os.name == "posix" and mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise KeyFileError(
            f"key file {path} is accessible by other users (mode {stat.S_IMODE(mode):04o}); "
            f"run: chmod 600 {path}"
        )
    try:
        doc = json.loads(text)
    except ValueError as exc:
        raise KeyFileError(f"key file {path} is not valid JSON: {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise KeyFileError(f"key file {path}: 'format' must be {FORMAT!r}")
    platforms = doc.get("platforms")
    if not isinstance(platforms, dict):
        raise KeyFileError(f"key file {path}: 'platforms' must be an object of id -> hex key")
    keys: dict[str, bytes] = {}
    for pid, hexkey in platforms.items():
        check_platform_id(pid)
        try:
            key = bytes.fromhex(hexkey) if isinstance(hexkey, str) else b""
        except ValueError:
            key = b""
        if len(key) < KEY_BYTES:
            raise KeyFileError(
                f"key file {path}: the key of platform {pid!r} must be at least "
                f"{KEY_BYTES} bytes in hex ({2 * KEY_BYTES} hex digits)"
            )
        keys[pid] = key
    return keys


def add_platform(path: str | os.PathLike, platform_id: str, key: bytes | None = None) -> bytes:
    """Add ``platform_id`` with a fresh random key (or ``key``) to the key file at ``path``,
    creating the file (mode 0600) when it does not exist; return the key.

    An id already in the file is refused (a key is never silently replaced)."""
    path = Path(path)
    check_platform_id(platform_id)
    keys = load_keys(path) if path.exists() else {}
    if platform_id in keys:
        raise KeyFileError(f"key file {path} already has a key for platform {platform_id!r}")
    key = secrets.token_bytes(KEY_BYTES) if key is None else bytes(key)
    if len(key) < KEY_BYTES:
        raise KeyFileError(f"a platform key must be at least {KEY_BYTES} bytes")
    keys[platform_id] = key
    doc = {"format": FORMAT, "platforms": {pid: k.hex() for pid, k in sorted(keys.items())}}
    write_private(path, json.dumps(doc, indent=2) + "\n")  # 0600, whole or not at all
    return key
