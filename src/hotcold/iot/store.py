"""Durable storage of observations: the ``ObservationStore`` interface and its SQLite backend.

An *observation* is one accepted packet as the node saw it: the readings, the platform's
sequence number and clock, the node's receive time, the RSSI it measured and, where known, the
robot's and the target's positions. Every stored observation gets an ``id`` from a
monotonically increasing counter that is never reused (SQLite ``AUTOINCREMENT``); the live
stream uses it as the SSE event id and clients resume after it.

Guarantees every backend gives (``tests/test_iot_store.py`` checks the SQLite one):

- ``insert`` stores a batch in one transaction: all of it or none of it;
- an observation is stored at most once per ``(thing, seq)`` (a UNIQUE constraint; a
  duplicate is skipped, not an error), so re-sending is always safe (idempotent ingest);
- once ``insert`` has returned, the observations survive a crash of the process (SQLite in WAL
  mode; ``synchronous=FULL`` by default also survives a power cut);
- ids increase in commit order, so "every observation with id > n" is a complete resume point;
- named *cursors* (an integer per name, e.g. a relay's acknowledged position) are stored with
  the same durability.

A server database (PostgreSQL: ``BIGSERIAL`` id, the same UNIQUE constraint,
``INSERT ... ON CONFLICT DO NOTHING RETURNING id``) can stand behind the same interface.
"""

from __future__ import annotations

import contextlib
import json
import sqlite3
import threading
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Protocol, runtime_checkable

from hotcold.iot.files import disk_full, open_sqlite, write_failed
from hotcold.iot.packet import VITALS

__all__ = ["Observation", "ObservationStore", "SqliteStore", "ThingSummary"]


@dataclass(frozen=True, slots=True)
class Observation:
    """One stored observation (``id`` is 0 before it is stored)."""

    thing: str
    seq: int
    time: float  # the platform's clock [Unix s]
    received: float  # the receiving node's clock [Unix s]
    rssi_dbm: float | None
    readings: dict = field(hash=False)  # the Readings as a dict (packet.Readings.as_dict)
    robot: tuple[float, float] | None = None  # [m]
    target: tuple[float, float] | None = None  # [m]
    id: int = 0
    #: the node that checked the platform's HMAC (None: nobody did, as far as is known)
    verified_by: str | None = None
    #: the ingest token that posted it to this store (None: received here over the air)
    relayed_by: str | None = None

    @property
    def provenance(self) -> str:
        """``verified`` (its HMAC checked by the node that received it, and, if relayed,
        forwarded as such), or ``relayed-unverified`` (posted by a token with no node's
        check behind it, or stored by a version that did not record one)."""
        return "verified" if self.verified_by is not None else "relayed-unverified"

    def to_json(self) -> dict:
        """The REST contract's Observation object."""
        return {
            "id": self.id,
            "thing": self.thing,
            "seq": self.seq,
            "time": self.time,
            "received": self.received,
            "rssi_dbm": self.rssi_dbm,
            "readings": self.readings,
            "robot": None if self.robot is None else {"x": self.robot[0], "y": self.robot[1]},
            "target": None if self.target is None else {"x": self.target[0], "y": self.target[1]},
            "verified_by": self.verified_by,
            "relayed_by": self.relayed_by,
            "provenance": self.provenance,
        }

    @classmethod
    def from_json(cls, d: dict) -> Observation:
        """The inverse of :meth:`to_json` for an already validated object (``id`` dropped)."""
        robot, target = d.get("robot"), d.get("target")
        return cls(
            thing=d["thing"],
            seq=int(d["seq"]),
            time=float(d["time"]),
            received=float(d["received"]),
            rssi_dbm=None if d.get("rssi_dbm") is None else float(d["rssi_dbm"]),
            readings=dict(d["readings"]),
            robot=None if robot is None else (float(robot["x"]), float(robot["y"])),
            target=None if target is None else (float(target["x"]), float(target["y"])),
            verified_by=d.get("verified_by"),
            relayed_by=d.get("relayed_by"),
        )


@dataclass(frozen=True, slots=True)
class ThingSummary:
    thing: str
    last_seen: float  # the receive time of its newest observation [Unix s]
    count: int


@runtime_checkable
class ObservationStore(Protocol):
    """What the node, the REST API and the relay need from a database."""

    def insert(self, observations: Sequence[Observation]) -> list[Observation]:
        """Store a batch in one transaction; return the stored ones with their ids, in id order
        (duplicates of a stored ``(thing, seq)`` are skipped and not returned)."""
        ...

    def query(
        self,
        thing: str,
        *,
        since: float | None = None,
        until: float | None = None,
        after_id: int | None = None,
        limit: int = 100,
    ) -> list[Observation]:
        """A thing's observations with ``since <= time <= until`` and ``id > after_id``, by id."""
        ...

    def after(
        self, after_id: int, *, thing: str | None = None, limit: int = 1000
    ) -> list[Observation]:
        """Observations with ``id > after_id`` (of one thing, or all), by id."""
        ...

    def latest(self, thing: str) -> Observation | None: ...

    def things(self) -> list[ThingSummary]: ...

    def max_seqs(self) -> dict[str, int]:
        """The highest stored sequence number of every thing."""
        ...

    def has_seq(self, thing: str, seq: int) -> bool: ...

    def count(self) -> int: ...

    def last_id(self) -> int:
        """The id of the newest stored observation (0 when none)."""
        ...

    def get_cursor(self, name: str) -> int: ...

    def set_cursor(self, name: str, value: int) -> None: ...

    def close(self) -> None: ...


_SCALARS = tuple(v.name for v in VITALS)
_COLUMNS = (
    "id, thing, seq, time, received, rssi_dbm, robot_x, robot_y, target_x, target_y, "
    + ", ".join(_SCALARS)
    + ", body_position, ecg_mv, verified_by, relayed_by"
)
#: columns added after the first schema: (name, type), added to an older database on open
_ADDED_COLUMNS = (("verified_by", "TEXT"), ("relayed_by", "TEXT"))
_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS observations (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    thing TEXT NOT NULL,
    seq INTEGER NOT NULL,
    time REAL NOT NULL,
    received REAL NOT NULL,
    rssi_dbm REAL,
    robot_x REAL, robot_y REAL, target_x REAL, target_y REAL,
    {", ".join(f"{name} REAL NOT NULL" for name in _SCALARS)},
    body_position TEXT NOT NULL,
    ecg_mv TEXT NOT NULL,
    verified_by TEXT,
    relayed_by TEXT,
    UNIQUE (thing, seq)
);
CREATE INDEX IF NOT EXISTS observations_thing_time ON observations (thing, time);
CREATE TABLE IF NOT EXISTS cursors (name TEXT PRIMARY KEY, value INTEGER NOT NULL);
"""


class SqliteStore:
    """``ObservationStore`` on one SQLite file (WAL mode), safe to call from several threads.

    ``synchronous``: ``"FULL"`` (default: a committed batch survives a power cut) or
    ``"NORMAL"`` (survives a crash of the process, not of the machine; faster).
    """

    CHECKPOINT_S = 1.0  # period of the background WAL checkpoint [s]

    def __init__(self, path: str | Path, *, synchronous: str = "FULL") -> None:
        if synchronous not in ("FULL", "NORMAL"):
            raise ValueError("synchronous must be 'FULL' or 'NORMAL'")
        self._lock = threading.Lock()

        def schema(db) -> None:
            db.execute(f"PRAGMA synchronous={synchronous}")
            # the WAL is copied back into the database by a thread of its own (a PASSIVE
            # checkpoint never blocks a writer), not by whichever commit crosses 1000 pages:
            # that commit would wait for the copy and its fsyncs, a stall of the whole stream
            db.execute("PRAGMA wal_autocheckpoint=0")
            db.execute("PRAGMA foreign_keys=ON")
            db.execute("BEGIN IMMEDIATE")
            try:
                for stmt in filter(str.strip, _SCHEMA.split(";")):
                    db.execute(stmt)
                have = {r[1] for r in db.execute("PRAGMA table_info(observations)")}
                for name, kind in _ADDED_COLUMNS:
                    if name not in have:
                        db.execute(f"ALTER TABLE observations ADD COLUMN {name} {kind}")
                db.execute("COMMIT")
            except BaseException:
                db.execute("ROLLBACK")
                raise

        # created 0600 (the WAL and SHM files inherit it); a full disk: one line, and a
        # database this call created is removed again
        self._db, self.path = open_sqlite(path, "database", schema)
        self._closed = threading.Event()
        self._checkpointer = threading.Thread(
            target=self._checkpoint_loop, name="hotcold-store-checkpoint", daemon=True
        )
        self._checkpointer.start()

    def _checkpoint_loop(self) -> None:
        db = sqlite3.connect(str(self.path), isolation_level=None, timeout=30.0)
        try:
            while not self._closed.wait(self.CHECKPOINT_S):
                # busy or closing: the next round tries again
                with contextlib.suppress(sqlite3.Error):
                    db.execute("PRAGMA wal_checkpoint(PASSIVE)").fetchall()
        finally:
            db.close()

    # -- writing ---------------------------------------------------------------------------
    def insert(self, observations: Sequence[Observation]) -> list[Observation]:
        if not observations:
            return []
        placeholders = ", ".join("?" * (len(_SCALARS) + 13))
        sql = f"INSERT OR IGNORE INTO observations ({_COLUMNS[4:]}) VALUES ({placeholders})"
        stored: list[Observation] = []
        with self._lock:
            cur = self._db.cursor()
            cur.execute("BEGIN IMMEDIATE")
            try:
                for ob in observations:
                    r = ob.readings
                    robot = ob.robot or (None, None)
                    target = ob.target or (None, None)
                    cur.execute(
                        sql,
                        (
                            ob.thing,
                            ob.seq,
                            ob.time,
                            ob.received,
                            ob.rssi_dbm,
                            *robot,
                            *target,
                            *(r[name] for name in _SCALARS),
                            r["body_position"],
                            json.dumps(list(r["ecg_mv"])),
                            ob.verified_by,
                            ob.relayed_by,
                        ),
                    )
                    if cur.rowcount == 1:
                        stored.append(replace(ob, id=cur.lastrowid))
                cur.execute("COMMIT")
            except BaseException as exc:
                with contextlib.suppress(sqlite3.Error):  # SQLite may have rolled back itself
                    cur.execute("ROLLBACK")
                if isinstance(exc, sqlite3.Error) and disk_full(exc):
                    raise write_failed(self.path, exc) from None
                raise
        return stored

    def set_cursor(self, name: str, value: int) -> None:
        with self._lock:
            self._db.execute(
                "INSERT INTO cursors (name, value) VALUES (?, ?) "
                "ON CONFLICT (name) DO UPDATE SET value = excluded.value",
                (name, int(value)),
            )

    # -- reading ---------------------------------------------------------------------------
    def _select(
        self, where: str, params: Iterable, limit: int, order: str = "id"
    ) -> list[Observation]:
        sql = f"SELECT {_COLUMNS} FROM observations {where} ORDER BY {order} LIMIT ?"
        with self._lock:
            rows = self._db.execute(sql, (*params, int(limit))).fetchall()
        return [_row(row) for row in rows]

    def query(self, thing, *, since=None, until=None, after_id=None, limit=100):
        clauses, params = ["thing = ?"], [thing]
        if since is not None:
            clauses.append("time >= ?")
            params.append(float(since))
        if until is not None:
            clauses.append("time <= ?")
            params.append(float(until))
        if after_id is not None:
            clauses.append("id > ?")
            params.append(int(after_id))
        return self._select("WHERE " + " AND ".join(clauses), params, limit)

    def after(self, after_id, *, thing=None, limit=1000):
        if thing is None:
            return self._select("WHERE id > ?", [int(after_id)], limit)
        return self._select("WHERE id > ? AND thing = ?", [int(after_id), thing], limit)

    def latest(self, thing):
        rows = self._select("WHERE thing = ?", [thing], 1, order="seq DESC")
        return rows[0] if rows else None

    def things(self):
        with self._lock:
            rows = self._db.execute(
                "SELECT thing, MAX(received), COUNT(*) FROM observations GROUP BY thing "
                "ORDER BY thing"
            ).fetchall()
        return [ThingSummary(t, float(last), int(n)) for t, last, n in rows]

    def max_seqs(self):
        with self._lock:
            rows = self._db.execute("SELECT thing, MAX(seq) FROM observations GROUP BY thing")
            return {t: int(s) for t, s in rows.fetchall()}

    def has_seq(self, thing, seq):
        with self._lock:
            row = self._db.execute(
                "SELECT 1 FROM observations WHERE thing = ? AND seq = ?", (thing, int(seq))
            ).fetchone()
        return row is not None

    def count(self):
        with self._lock:
            return int(self._db.execute("SELECT COUNT(*) FROM observations").fetchone()[0])

    def last_id(self):
        with self._lock:
            row = self._db.execute("SELECT MAX(id) FROM observations").fetchone()
        return int(row[0] or 0)

    def get_cursor(self, name):
        with self._lock:
            row = self._db.execute("SELECT value FROM cursors WHERE name = ?", (name,)).fetchone()
        return int(row[0]) if row else 0

    def close(self):
        self._closed.set()
        if self._checkpointer.is_alive():
            self._checkpointer.join(5.0)
        with self._lock:
            with contextlib.suppress(sqlite3.Error):
                self._db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            self._db.close()


def _row(row: tuple) -> Observation:
    (oid, thing, seq, t, received, rssi, rx, ry, tx, ty, *rest) = row
    scalars, (position, ecg, verified_by, relayed_by) = rest[: len(_SCALARS)], rest[-4:]
    readings = dict(zip(_SCALARS, scalars, strict=True))
    readings["ecg_mv"] = json.loads(ecg)
    readings["body_position"] = position
    return Observation(
        id=int(oid),
        thing=thing,
        seq=int(seq),
        time=float(t),
        received=float(received),
        rssi_dbm=None if rssi is None else float(rssi),
        readings=readings,
        robot=None if rx is None else (float(rx), float(ry)),
        target=None if tx is None else (float(tx), float(ty)),
        verified_by=verified_by,
        relayed_by=relayed_by,
    )
