"""Files that hold vitals, keys or tokens: created readable and writable by their owner only.

Every such file is created with mode 0600 whatever the process's umask (a umask only takes
bits away, so ``os.open(..., 0o600)`` can never give more), and an existing one that others
may read is tightened to 0600 when it is opened:

* the SQLite databases (the node's store and token tables, a Biospace's token database) and
  their ``-wal`` and ``-shm`` files: the database is created here, before SQLite opens it, and
  SQLite gives the WAL and SHM files the mode of their database (its unix VFS copies it);
  :func:`secure_sqlite` also tightens the two after the database is opened, as a second line;
* key files (``keys.add_platform``) and token files (``--admin-token-file``): written by
  :func:`write_private`, which also tightens a file left over at the same path.
"""

from __future__ import annotations

import contextlib
import os
import stat
from pathlib import Path

from hotcold.errors import ConfigError

__all__ = ["PRIVATE", "not_a_database", "secure_sqlite", "tighten", "write_private"]

PRIVATE = 0o600
SQLITE_SIDE_FILES = ("-wal", "-shm", "-journal")


def tighten(path: str | os.PathLike) -> None:
    """Make an existing file 0600 if group or others have any access to it (a missing file,
    or one that is not ours to change, is left as it is)."""
    if os.name != "posix":
        return
    with contextlib.suppress(FileNotFoundError, PermissionError):
        st = os.stat(path)
        if stat.S_ISREG(st.st_mode) and st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
            os.chmod(path, PRIVATE)


def secure_sqlite(path: str | os.PathLike, what: str = "database") -> Path:
    """Create the SQLite file ``path`` (mode 0600) unless it exists; tighten it and its side
    files to 0600. Call before ``sqlite3.connect`` and, for the side files, once after the
    journal mode is set. A path that cannot be a database file (a directory, a missing
    folder) is a ``ConfigError`` naming it."""
    path = Path(path)
    if str(path) == ":memory:":
        return path
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, PRIVATE)
    except OSError as exc:
        raise ConfigError(f"{what} {path}: {exc.strerror or exc}") from None
    try:
        if os.name == "posix":
            st = os.fstat(fd)
            if st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
                with contextlib.suppress(PermissionError):
                    os.fchmod(fd, PRIVATE)
    finally:
        os.close(fd)
    for suffix in SQLITE_SIDE_FILES:
        tighten(path.with_name(path.name + suffix))
    return path


def write_private(path: str | os.PathLike, text: str, *, exclusive: bool = False) -> None:
    """Write ``text`` to ``path`` as a 0600 file, durably (fsync). ``exclusive``: refuse a
    path that exists (``FileExistsError``)."""
    flags = os.O_WRONLY | os.O_CREAT | (os.O_EXCL if exclusive else os.O_TRUNC)
    fd = os.open(path, flags, PRIVATE)
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        if os.name == "posix":
            os.fchmod(fh.fileno(), PRIVATE)  # a file left over at the path keeps its mode
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())


def not_a_database(db, path, what: str = "database") -> None:
    """Put the just-opened SQLite connection ``db`` in WAL mode; a file that is not an SQLite
    database (``file is not a database``) closes it and is one ConfigError naming the file."""
    import sqlite3

    try:
        db.execute("PRAGMA journal_mode=WAL")
    except sqlite3.DatabaseError as exc:
        db.close()
        raise ConfigError(f"{what} {path} is not an SQLite database ({exc})") from None
