"""Files that hold vitals, keys or tokens: created readable and writable by their owner only.

Every such file is created with mode 0600 whatever the process's umask (a umask only takes
bits away, so ``os.open(..., 0o600)`` can never give more), and an existing one that others
may read is tightened to 0600 when it is opened:

* the SQLite databases (the node's store and token tables, a Biospace's token database) and
  their ``-wal`` and ``-shm`` files: the database is created here, before SQLite opens it, and
  SQLite gives the WAL and SHM files the mode of their database (its unix VFS copies it);
  :func:`secure_sqlite` also tightens the two after the database is opened, as a second line;
* key files (``keys.add_platform``) and token files (``--admin-token-file``): written by
  :func:`write_private`, whole or not at all (a temporary file beside it, moved into place).

A write that fails (a full disk) is one line, ``no space left on PATH`` (:class:`WriteFailed`),
and leaves no temporary file behind.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import stat
from pathlib import Path

from hotcold.errors import ConfigError, HotColdError

__all__ = [
    "PRIVATE",
    "WriteFailed",
    "atomic_output",
    "disk_full",
    "not_a_database",
    "remove_quietly",
    "secure_sqlite",
    "tighten",
    "write_failed",
    "write_file",
    "write_private",
]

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
        if disk_full(exc):
            raise write_failed(path, exc) from None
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


class WriteFailed(HotColdError):
    """A file could not be written (a full disk, a read-only file system ...): one line
    naming the file; nothing of it is left behind."""


def disk_full(exc: BaseException) -> bool:
    """Whether ``exc`` says the disk (or the quota) is full: ``ENOSPC``/``EDQUOT``, SQLite's
    ``database or disk is full``, or a library's OSError that only says so in words."""
    import sqlite3

    if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return True
    if isinstance(exc, sqlite3.Error):
        return getattr(exc, "sqlite_errorcode", None) == 13 or "disk is full" in str(exc)
    return isinstance(exc, OSError) and "no space left" in str(exc).lower()


def write_failed(path: str | os.PathLike, exc: BaseException) -> WriteFailed:
    """The one-line error of a failed write of ``path``: ``no space left on PATH`` for a full
    disk (or quota), else ``cannot write PATH: <reason>``."""
    if disk_full(exc):
        return WriteFailed(f"no space left on {path}")
    return WriteFailed(f"cannot write {path}: {getattr(exc, 'strerror', None) or exc}")


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike):
    """Yield a temporary path beside ``path`` to write; moved into place when the block ends
    without an error, removed when it fails (an OSError becomes :func:`write_failed`'s)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        remove_quietly(tmp)
        raise write_failed(path, exc) from None
    except BaseException:
        remove_quietly(tmp)
        raise


def remove_quietly(*paths: str | os.PathLike) -> None:
    """Remove files if they exist (a clean-up after a failure: its own errors are moot)."""
    for p in paths:
        with contextlib.suppress(OSError):
            os.unlink(p)


def write_file(
    path: str | os.PathLike, data: str | bytes, *, mode: int = PRIVATE, exclusive: bool = False
) -> None:
    """Write ``path`` whole or not at all: into a temporary file beside it (created with
    ``mode``; ``PRIVATE`` whatever the umask), synced, then moved into place (``exclusive``:
    linked, which refuses a path that exists with ``FileExistsError``). A failure (a full
    disk: :func:`write_failed`) removes the temporary file and leaves ``path`` as it was."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)
    except OSError as exc:
        raise write_failed(path, exc) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            if os.name == "posix" and mode == PRIVATE:
                os.fchmod(fh.fileno(), PRIVATE)
            fh.write(data.encode("utf-8") if isinstance(data, str) else data)
            fh.flush()
            os.fsync(fh.fileno())
        if exclusive:
            try:
                os.link(tmp, path)  # atomic, and never over an existing file
            except FileExistsError:
                raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), str(path)) from None
            os.unlink(tmp)
        else:
            os.replace(tmp, path)
    except FileExistsError:
        remove_quietly(tmp)
        raise
    except OSError as exc:
        remove_quietly(tmp)
        raise write_failed(path, exc) from None
    except BaseException:
        remove_quietly(tmp)
        raise


def write_private(path: str | os.PathLike, text: str, *, exclusive: bool = False) -> None:
    """Write ``text`` to ``path`` as a 0600 file, durably and whole (:func:`write_file`).
    ``exclusive``: refuse a path that exists (``FileExistsError``)."""
    write_file(path, text, mode=PRIVATE, exclusive=exclusive)


def open_sqlite(path: str | os.PathLike, what: str, init) -> tuple:
    """Open (or create) the SQLite database ``path`` (0600, WAL: :func:`secure_sqlite`,
    :func:`not_a_database`) and run ``init(db)`` on it (its schema); return ``(db, path)``.
    A full disk is one line (``no space left on PATH``: :class:`WriteFailed`), and a
    database this call created is removed again, with its side files."""
    import sqlite3

    created = str(path) != ":memory:" and not os.path.exists(path)
    path = secure_sqlite(path, what)
    db = None
    try:
        db = sqlite3.connect(str(path), isolation_level=None, check_same_thread=False,
                             timeout=30.0)  # fmt: skip
        not_a_database(db, path, what)
        secure_sqlite(path, what)  # the WAL and SHM files exist now
        init(db)
    except BaseException as exc:
        if db is not None:
            with contextlib.suppress(sqlite3.Error):
                db.close()
        if created:
            remove_quietly(path, *(f"{path}{s}" for s in SQLITE_SIDE_FILES))
        if isinstance(exc, (sqlite3.Error, OSError)) and disk_full(exc):
            raise write_failed(path, exc) from None
        raise
    return db, path


def not_a_database(db, path, what: str = "database") -> None:
    """Put the just-opened SQLite connection ``db`` in WAL mode; a file that is not an SQLite
    database (``file is not a database``) closes it and is one ConfigError naming the file."""
    import sqlite3

    try:
        db.execute("PRAGMA journal_mode=WAL")
    except sqlite3.DatabaseError as exc:
        db.close()
        raise ConfigError(f"{what} {path} is not an SQLite database ({exc})") from None
