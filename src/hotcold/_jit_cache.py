"""Numba's on-disk cache, keyed by the package's compiled sources.

Numba's own cache checks only the source file of each compiled function; a function that
inlines or calls compiled code from another module keeps its stale machine code after that
module is edited. So the package points numba at a cache folder named by a hash of every
module that holds shared compiled code (the ``njit`` modules) and of every package module
they import (constants such as registry codes are frozen into the compiled code): any edit
in them selects a fresh folder. Folders unused for ``STALE_DAYS`` days are removed.

Followers' modules are plug-ins (they say so with a line ``__hotcold_plugin__ = True``) and
are left out of that hash: their code is compiled into entry points generated for the
followers a run uses (``hotcold.policies.codegen``), whose files are named by a hash of the
sources they compile (:func:`dependency_closure`). An edit to one follower's module thus
recompiles the entry points that use it, and nothing else.

The folder is ``$HOTCOLD_CACHE_DIR`` or ``$XDG_CACHE_HOME/hotcold`` (``~/.cache/hotcold``),
then ``numba-<hash>``. A ``NUMBA_CACHE_DIR`` set by the user is respected as the parent.
The chosen parent is exported as ``$HOTCOLD_CACHE_DIR``, so that child processes, which
inherit the ``NUMBA_CACHE_DIR`` set here, use the same folder.
This runs at ``import hotcold`` and does not import numba. The digest is remembered beside
the modules' modification times and sizes (``sources-*.json`` in the cache folder's parent),
so a start reads the modules only after one of them changed; so are the followers' digests
(``closures-*.json``).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import sys
import time
from collections.abc import Callable
from pathlib import Path

__all__ = [
    "closure_digest",
    "compiled_sources",
    "configure",
    "dependency_closure",
    "folder",
    "is_cold",
    "memo_digest",
    "sources_digest",
]

_PACKAGE = Path(__file__).resolve().parent
STALE_DAYS = 14  # a cache folder unused this long is removed when a new one is made
_IMPORT = re.compile(r"^\s*(?:from|import)\s+hotcold((?:\.\w+)*)", re.MULTILINE)
_PLUGIN = re.compile(r"^__hotcold_plugin__ = True", re.MULTILINE)


def _modules(root: Path) -> tuple[dict[Path, str], dict[str, Path]]:
    texts = {p: p.read_text(encoding="utf-8") for p in root.rglob("*.py")}
    by_name = {}
    for p in texts:
        parts = p.relative_to(root).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        by_name[".".join(("hotcold", *parts))] = p
    return texts, by_name


def _imports(text: str, by_name: dict[str, Path]) -> list[Path]:
    out = []
    for m in _IMPORT.finditer(text):
        dep = by_name.get("hotcold" + m.group(1))
        if dep is not None:
            out.append(dep)
    return out


def dependency_closure(files: set[Path] | list[Path], root: Path = _PACKAGE) -> list[Path]:
    """``files`` and every package module they import, transitively (plug-ins included),
    sorted: the sources a follower's generated entry points compile."""
    texts, by_name = _modules(root)
    todo = [Path(f).resolve() for f in files]
    seen: set[Path] = set()
    while todo:
        p = todo.pop()
        if p in seen:
            continue
        seen.add(p)
        text = texts.get(p)
        if text is None:
            try:
                text = p.read_text(encoding="utf-8")
            except OSError:
                continue
        todo.extend(d for d in _imports(text, by_name) if d not in seen)
    return sorted(seen)


def compiled_sources(root: Path = _PACKAGE) -> list[Path]:
    """The package modules whose text ends up in shared compiled code, sorted: every
    module that holds compiled code and every module it imports, plug-ins left out."""
    texts, by_name = _modules(root)
    plugins = {p for p, t in texts.items() if _PLUGIN.search(t)}
    todo = [p for p, t in texts.items() if "njit" in t and p not in plugins]
    seen: set[Path] = set()
    while todo:
        p = todo.pop()
        if p in seen:
            continue
        seen.add(p)
        todo.extend(d for d in _imports(texts[p], by_name) if d not in seen and d not in plugins)
    return sorted(seen)


def _hash_files(files: list[Path], name: Callable[[Path], str]) -> str:
    # a short hash of each file's name (as ``name`` gives it) and contents, in order
    h = hashlib.sha256()
    for p in files:
        h.update(name(p).encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def _memo_file(base: Path, kind: str, root: Path) -> Path:
    return base / f"{kind}-{hashlib.sha256(str(root).encode()).hexdigest()[:12]}.json"


def _remember(memo: Path, data: dict) -> None:
    tmp = memo.with_suffix(f".{os.getpid()}.tmp")
    try:
        tmp.write_text(json.dumps(data))
        os.replace(tmp, memo)
    except OSError:
        pass  # a read-only cache: the digest is computed again next time


def closure_digest(
    files: set[Path] | list[Path], root: Path = _PACKAGE, base: Path | None = None
) -> str:
    """A short hash of :func:`dependency_closure` of ``files`` (their paths and contents).

    Remembered, as :func:`memo_digest` is, in ``base`` (default: the cache folder's parent;
    none without a writable cache) beside the modification times and sizes of the package's
    modules and of ``files``: the modules are read again only after one of them changed."""
    files = sorted(Path(f).resolve() for f in files)
    if base is None and _FOLDER is not None:
        base = _FOLDER.parent
    try:
        own = [[str(f), (st := f.stat()).st_mtime_ns, st.st_size] for f in files]
    except OSError:
        own = None
    if base is None or own is None:  # nothing to remember it by
        return _hash_files(dependency_closure(files, root), str)
    memo = _memo_file(base, "closures", root)
    key = "\n".join(map(str, files))
    stats = _stats(root)
    closures: dict = {}
    try:
        saved = json.loads(memo.read_text())
        if saved["stats"] == stats:
            closures = dict(saved["closures"])
            entry = closures.get(key)
            if entry is not None and entry[0] == own:
                return entry[1]
    except (OSError, ValueError, KeyError, TypeError, IndexError):
        closures = {}
    digest = _hash_files(dependency_closure(files, root), str)
    closures[key] = [own, digest]
    _remember(memo, {"stats": stats, "closures": closures})
    return digest


def sources_digest(root: Path = _PACKAGE) -> str:
    """A short hash of :func:`compiled_sources` (their paths and contents)."""
    return _hash_files(compiled_sources(root), lambda p: str(p.relative_to(root)))


def _prune(keep: Path) -> None:
    """Remove the caches of sources not used for ``STALE_DAYS`` days. Caches of other
    checkouts in use (a second work tree, a CI clone) are kept: each run touches its own."""
    cutoff = time.time() - STALE_DAYS * 86400
    remembered = [*keep.parent.glob("sources-*.json"), *keep.parent.glob("closures-*.json")]
    for old in remembered:  # digests remembered for old checkouts
        try:
            if old.stat().st_mtime < cutoff:
                old.unlink()
        except OSError:
            continue
    for old in keep.parent.glob("numba-*"):
        try:
            if old != keep and old.stat().st_mtime < cutoff:
                shutil.rmtree(old, ignore_errors=True)
        except OSError:
            continue


_FOLDER: Path | None = None


def folder() -> Path | None:
    """The cache folder of the current compiled sources (``None``: no writable cache)."""
    return _FOLDER


def is_cold() -> bool:
    """Whether nothing is cached yet for the current sources (the next run compiles)."""
    return _FOLDER is None or not any(_FOLDER.rglob("*.nbi"))


def _stats(root: Path = _PACKAGE) -> list[list]:
    # every package module's path, modification time and size: what the digest depends on
    # (read with os.scandir and sorted as strings: a start does this for 140 modules, and
    # sorting pathlib paths took longer than reading the file system)
    out = []
    todo = [(str(root), "")]
    while todo:
        folder, rel = todo.pop()
        with os.scandir(folder) as entries:
            for e in entries:
                if e.is_dir(follow_symlinks=False):
                    todo.append((e.path, f"{rel}{e.name}/"))
                elif e.name.endswith(".py"):
                    st = e.stat()
                    out.append([f"{rel}{e.name}", st.st_mtime_ns, st.st_size])
    out.sort(key=lambda row: row[0].split("/"))
    return out


def memo_digest(base: Path, root: Path = _PACKAGE) -> str:
    """:func:`sources_digest`, remembered in ``base`` beside the modules' modification times
    and sizes: it is computed again (every module read) only when one of them changed."""
    stats = _stats(root)
    memo = _memo_file(base, "sources", root)
    try:
        saved = json.loads(memo.read_text())
        if saved["stats"] == stats:
            return saved["digest"]
    except (OSError, ValueError, KeyError, TypeError):
        pass
    digest = sources_digest(root)
    _remember(memo, {"stats": stats, "digest": digest})
    return digest


def configure() -> Path | None:
    """Point numba's cache at the folder of the current compiled sources; return it."""
    base = os.environ.get("HOTCOLD_CACHE_DIR") or os.environ.get("NUMBA_CACHE_DIR")
    if not base:
        xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        base = os.path.join(xdg, "hotcold")
    try:
        Path(base).mkdir(parents=True, exist_ok=True)
        folder = Path(base) / f"numba-{memo_digest(Path(base))}"
        if not folder.is_dir():
            folder.mkdir(parents=True, exist_ok=True)
            _prune(folder)
        else:
            os.utime(folder)  # in use: keep it from being pruned
    except OSError:
        return None  # no writable cache: numba compiles in memory (correct, only slower)
    global _FOLDER
    _FOLDER = folder
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    # child processes (Dask's workers, a test's subprocess) inherit both variables: the
    # parent they name here keeps them on this folder, not on a new one nested inside it
    os.environ["HOTCOLD_CACHE_DIR"] = str(base)
    numba_config = sys.modules.get("numba.core.config")
    if numba_config is not None:  # numba was imported first: tell it directly
        numba_config.CACHE_DIR = str(folder)
    return folder
