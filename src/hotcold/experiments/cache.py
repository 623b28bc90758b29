"""Results of a study reused by a later run of the same code with the same options.

A result is stored under ``DIR/.cache/<name>.pkl`` together with its key: a digest of
hotcold's own source (every ``.py`` file of the package, so any change of the code is a
different key) and of the options that produced it. :func:`cached` returns the stored
result when the key matches and computes (and stores) it otherwise. The files are written
by this process only (temporary file, then atomic rename) and read back by the same code.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import pickle
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

__all__ = ["cached", "code_digest"]

T = TypeVar("T")


@functools.cache
def code_digest() -> str:
    """A digest of every ``.py`` file of the installed hotcold package (path and bytes)."""
    import hotcold

    root = Path(hotcold.__file__).parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(b"\0")
        h.update(path.read_bytes())
    return h.hexdigest()[:20]


def _key(options: Any) -> str:
    blob = json.dumps([code_digest(), options], sort_keys=True, default=repr)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def cached(folder: str | Path, name: str, options: Any, compute: Callable[[], T]) -> tuple[T, bool]:
    """``(result, reused)``: the stored result of ``name`` if this code stored it with the
    same ``options`` (JSON-able) under ``folder``, else ``compute()``, stored."""
    path = Path(folder) / f"{name}.pkl"
    key = _key(options)
    if path.exists():
        try:
            with open(path, "rb") as fh:
                stored_key, value = pickle.load(fh)
            if stored_key == key:
                return value, True
        except (OSError, EOFError, pickle.UnpicklingError, ValueError, AttributeError):
            pass  # unreadable or from other code: compute it again
    value = compute()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        pickle.dump((key, value), fh)
    os.replace(tmp, path)
    return value, False
