"""The SQLite observation store and the token store."""

from __future__ import annotations

import sqlite3

import pytest

from hotcold.errors import ConfigError
from hotcold.iot.auth import TokenStore
from hotcold.iot.store import Observation, ObservationStore, SqliteStore

READINGS = {
    "heart_rate_bpm": 70.0,
    "spo2_pct": 98.0,
    "body_temp_c": 36.8,
    "breathing_rate_bpm": 14.0,
    "airflow": 0.25,
    "skin_conductance_us": 5.0,
    "skin_resistance_kohm": 200.0,
    "ecg_mv": [0.1, 0.2, -0.05],
    "body_position": "upright",
}


def ob(thing: str, seq: int, **over) -> Observation:
    base = dict(
        thing=thing,
        seq=seq,
        time=1000.0 + seq / 2,
        received=1000.1 + seq / 2,
        rssi_dbm=-60.5,
        readings=dict(READINGS, heart_rate_bpm=60.0 + seq % 100),
        robot=(1.0, 2.0),
        target=None,
    )
    base.update(over)
    return Observation(**base)


@pytest.fixture
def store(tmp_path):
    s = SqliteStore(tmp_path / "node.db")
    yield s
    s.close()


def test_implements_the_interface_and_uses_wal(store, tmp_path) -> None:
    assert isinstance(store, ObservationStore)
    mode = sqlite3.connect(tmp_path / "node.db").execute("PRAGMA journal_mode").fetchone()[0]
    assert mode == "wal"


def test_round_trip_and_ids_increase(store) -> None:
    stored = store.insert([ob("P1", 1), ob("P2", 1), ob("P1", 2)])
    assert [o.id for o in stored] == sorted(o.id for o in stored) and stored[0].id >= 1
    back = store.query("P1")
    assert [(o.seq, o.readings, o.robot, o.target, o.rssi_dbm) for o in back] == [
        (1, ob("P1", 1).readings, (1.0, 2.0), None, -60.5),
        (2, ob("P1", 2).readings, (1.0, 2.0), None, -60.5),
    ]
    assert store.latest("P1").seq == 2 and store.latest("nope") is None
    assert store.count() == 3 and store.last_id() == stored[-1].id
    assert store.max_seqs() == {"P1": 2, "P2": 1}


def test_a_thing_seq_pair_is_stored_once(store) -> None:
    first = store.insert([ob("P1", 1), ob("P1", 2)])
    again = store.insert([ob("P1", 2, rssi_dbm=-1.0), ob("P1", 3), ob("P1", 3)])
    assert len(first) == 2 and [o.seq for o in again] == [3]
    assert store.count() == 3 and store.query("P1")[1].rssi_dbm == -60.5  # not overwritten
    assert store.has_seq("P1", 2) and not store.has_seq("P1", 4)


def test_ids_are_not_reused_after_deletion(store, tmp_path) -> None:
    last = store.insert([ob("P1", 1), ob("P1", 2)])[-1].id
    sqlite3.connect(tmp_path / "node.db").execute(
        "DELETE FROM observations WHERE seq = 2"
    ).connection.commit()
    assert store.insert([ob("P1", 3)])[0].id > last  # AUTOINCREMENT: never reused


def test_a_failing_batch_stores_nothing(store) -> None:
    bad = ob("P1", 2, readings={k: v for k, v in READINGS.items() if k != "spo2_pct"})
    with pytest.raises(KeyError):
        store.insert([ob("P1", 1), bad])
    assert store.count() == 0
    assert len(store.insert([ob("P1", 1)])) == 1  # the store is usable afterwards


def test_query_filters_and_pages(store) -> None:
    store.insert([ob("P1", s) for s in range(10)] + [ob("P2", 0)])
    assert [o.seq for o in store.query("P1", since=1002.0, until=1003.0)] == [4, 5, 6]
    page = store.query("P1", limit=4)
    nxt = store.query("P1", after_id=page[-1].id, limit=4)
    assert [o.seq for o in page + nxt] == list(range(8))
    everything = store.after(0, limit=1000)
    assert len(everything) == 11 and [o.thing for o in store.after(0, thing="P2")] == ["P2"]
    assert [t.thing for t in store.things()] == ["P1", "P2"]
    assert store.things()[0].count == 10 and store.things()[0].last_seen == pytest.approx(1004.6)


def test_cursors_persist(tmp_path) -> None:
    s = SqliteStore(tmp_path / "c.db", synchronous="NORMAL")
    assert s.get_cursor("relay") == 0
    s.set_cursor("relay", 41)
    s.set_cursor("relay", 42)
    s.close()
    assert SqliteStore(tmp_path / "c.db").get_cursor("relay") == 42


def test_observation_json_round_trip() -> None:
    o = ob("P1", 7, target=(3.5, -1.0))
    j = o.to_json()
    assert j["robot"] == {"x": 1.0, "y": 2.0} and j["target"] == {"x": 3.5, "y": -1.0}
    assert Observation.from_json(j) == o


def test_tokens_hashed_scoped_revocable(tmp_path) -> None:
    db = tmp_path / "node.db"
    tokens = TokenStore(db)
    admin = tokens.ensure_admin()
    assert admin is not None and admin.startswith("hct_") and tokens.ensure_admin() is None
    reader = tokens.create("alice", ["read"])
    p = tokens.verify(reader)
    assert p.name == "alice" and p.allows("read") and not p.allows("ingest")
    assert tokens.verify(admin).allows("ingest")
    raw = sqlite3.connect(db).execute("SELECT * FROM tokens").fetchall()
    assert reader not in repr(raw) and admin not in repr(raw)  # only digests are kept
    assert tokens.verify(reader[:-1] + ("A" if reader[-1] != "A" else "B")) is None
    assert tokens.verify(None) is None and tokens.verify("") is None
    assert tokens.revoke("alice") and not tokens.revoke("alice")
    assert tokens.verify(reader) is None
    assert [t.name for t in tokens.list()] == ["admin", "alice"] and tokens.list()[1].revoked
    with pytest.raises(ConfigError, match="exists"):
        tokens.create("alice")
    with pytest.raises(ConfigError, match="scopes"):
        tokens.create("bob", ["write"])
    with pytest.raises(ConfigError, match="name"):
        tokens.create("bad name")


def test_the_wal_is_checkpointed_off_the_commit_path_and_truncated_on_close(tmp_path) -> None:
    s = SqliteStore(tmp_path / "w.db", synchronous="NORMAL")
    auto = s._db.execute("PRAGMA wal_autocheckpoint").fetchone()[0]
    assert auto == 0  # no commit waits for a checkpoint
    s.insert([ob("P1", i) for i in range(3000)])
    wal = tmp_path / "w.db-wal"
    assert wal.stat().st_size > 0
    s.close()
    assert not wal.exists() or wal.stat().st_size == 0
    assert SqliteStore(tmp_path / "w.db").count() == 3000
