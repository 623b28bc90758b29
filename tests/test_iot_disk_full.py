"""A full disk where the IoT commands write (issue 18, item 7): one line, ``no space left on
PATH``, exit status 2, and no temporary or partial file left behind. The disk fills up by an
injected ``OSError(ENOSPC)`` (from ``fsync``, where a full disk reports itself on file
systems that allocate late), or, for SQLite, by its own ``database or disk is full``."""

from __future__ import annotations

import errno
import logging
import os
import sqlite3
import time

import pytest

from hotcold.cli import run
from hotcold.iot.files import WriteFailed, write_private
from hotcold.iot.node import NodeConfig, start_node
from hotcold.iot.store import SqliteStore
from iot_helpers import KEYS, Sender, health, wait_until


def no_space(fd: int) -> None:
    """``os.fsync`` on a full disk."""
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.fixture
def full_disk(monkeypatch):
    """Every fsync from now on finds the disk full."""
    monkeypatch.setattr(os, "fsync", no_space)


def listing(folder) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def test_a_private_file_is_written_whole_or_not_at_all(tmp_path, full_disk) -> None:
    (tmp_path / "token").write_text("the old one\n")
    before = listing(tmp_path)
    with pytest.raises(WriteFailed, match=f"^no space left on {tmp_path / 'token'}$"):
        write_private(tmp_path / "token", "hct_new\n")
    with pytest.raises(WriteFailed, match="^no space left on"):
        write_private(tmp_path / "fresh", "hct_new\n", exclusive=True)
    assert listing(tmp_path) == before  # unchanged, and no temporary file


@pytest.mark.parametrize(
    "argv",
    [
        ["keys", "add", "{tmp}/keys.json", "P2"],
        ["keys", "deployment", "{tmp}/deployment.json"],
        ["keys", "tls", "--out", "{tmp}/pki", "--name", "node"],
    ],
    ids=["keys add", "keys deployment", "keys tls"],
)
def test_a_key_command_on_a_full_disk_says_so_in_one_line(
    argv, tmp_path, monkeypatch, capsys
) -> None:
    if argv[1] == "tls":
        pytest.importorskip("cryptography")
    assert run(["keys", "add", str(tmp_path / "keys.json"), "P1"]) == 0
    before = listing(tmp_path)
    capsys.readouterr()

    monkeypatch.setattr(os, "fsync", no_space)
    assert run([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"hotcold: error: no space left on {tmp_path}/"), err
    assert listing(tmp_path) == before  # keys.json as it was, nothing new
    assert not (tmp_path / "pki").exists()  # keys tls: not even its folder


class FullConnection:
    """An SQLite connection on a disk with no room for a new table (SQLite's own error)."""

    def __init__(self, db) -> None:
        self._db = db

    def execute(self, sql, *args):
        if sql.lstrip().upper().startswith("CREATE"):
            raise sqlite3.OperationalError("database or disk is full")
        return self._db.execute(sql, *args)

    def close(self) -> None:
        self._db.close()


def test_a_database_that_cannot_be_created_is_one_line_and_removed(tmp_path, monkeypatch,
                                                                    capsys) -> None:  # fmt: skip
    real = sqlite3.connect
    monkeypatch.setattr(sqlite3, "connect", lambda *a, **k: FullConnection(real(*a, **k)))
    db = tmp_path / "node.db"
    with pytest.raises(WriteFailed, match=f"^no space left on {db}$"):
        SqliteStore(db)
    assert list(tmp_path.iterdir()) == []  # the database and its WAL and SHM files gone
    assert run(["tokens", "create", "reader", "--db", str(db)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"hotcold: error: no space left on {db}"]
    assert list(tmp_path.iterdir()) == []


def test_a_node_whose_disk_fills_up_says_so_in_one_line_and_goes_on(tmp_path, caplog) -> None:
    caplog.set_level(logging.ERROR, logger="hotcold.iot.node")
    with start_node(NodeConfig(db=tmp_path / "n.db", keys=KEYS)) as n:
        sender = Sender("P1", KEYS["P1"], n.udp_address, seq=int(time.time() * 1000))
        sender.send(3)
        wait_until(lambda: n.node.accepted == 3, 10, "the first three stored")
        store = n.node.store
        with store._lock:  # the database may grow no more: SQLite's "database or disk is full"
            pages = store._db.execute("PRAGMA page_count").fetchone()[0]
            store._db.execute(f"PRAGMA max_page_count = {pages}")
        sender.send(50)
        wait_until(lambda: n.node.accepted + n.node.store_failures == 53, 10, "all 53 handled")
        assert n.node.store_failures > 0
        (line,) = [r.getMessage() for r in caplog.records if r.name == "hotcold.iot.node"]
        assert (
            line.startswith("could not store ")
            and f": no space left on {tmp_path / 'n.db'} (" in line
        ), line
        assert all(r.exc_info is None for r in caplog.records)  # one line, no traceback
        assert store.count() == n.node.accepted
        assert health(n.url, n.admin_token)["store_failures"] == n.node.store_failures


def test_a_node_that_cannot_save_its_admin_token_stops_and_leaves_no_database(
    tmp_path, monkeypatch, capsys
) -> None:
    """The first start's admin token goes to --admin-token-file; on a full disk it would be a
    token nobody has: the node stops, and the database it made is removed."""
    from hotcold.iot.keys import add_platform

    add_platform(tmp_path / "keys.json", "P1", key=KEYS["P1"])
    before = listing(tmp_path)

    monkeypatch.setattr(os, "fsync", no_space)
    db, token_file = tmp_path / "node.db", tmp_path / "admin.token"
    argv = ["node", "--db", str(db), "--keys", str(tmp_path / "keys.json"), "--http",
            "127.0.0.1:0", "--listen-udp", "127.0.0.1:0", "--no-announce",
            "--admin-token-file", str(token_file)]  # fmt: skip
    assert run(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"hotcold: error: no space left on {token_file}"]
    assert listing(tmp_path) == before  # no node.db, no -wal/-shm, no token file
