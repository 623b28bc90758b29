"""Files holding vitals, token hashes or keys are 0600 whatever the umask (issue 18, item 6)."""

from __future__ import annotations

import os
import stat

import pytest

from hotcold.iot.node import NodeConfig, start_node
from iot_helpers import KEY1, KEYS, Sender, wait_until

pytestmark = pytest.mark.skipif(os.name != "posix", reason="file modes are POSIX")


def mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.fixture(params=[0o022, 0o000], ids=["umask022", "umask000"])
def umask(request):
    old = os.umask(request.param)
    try:
        yield request.param
    finally:
        os.umask(old)


def test_a_node_creates_its_database_wal_and_shm_0600(tmp_path, umask) -> None:
    db = tmp_path / "node.db"
    with start_node(NodeConfig(db=db, keys=KEYS)) as n:
        s = Sender("P1", KEY1, n.udp_address, seq=1)
        s.send(3)
        wait_until(lambda: n.node.store.has_seq("P1", 3), what="three packets stored")
        files = {p.name: mode(p) for p in tmp_path.iterdir()}
        assert {"node.db", "node.db-wal", "node.db-shm"} <= set(files), files
        assert set(files.values()) == {0o600}, files


def test_a_token_database_made_by_the_command_is_0600(tmp_path, umask, capsys) -> None:
    from hotcold.cli import run

    db = tmp_path / "biospace-tokens.db"
    assert run(["tokens", "create", "alice", "--db", str(db)]) == 0
    capsys.readouterr()
    modes = {p.name: mode(p) for p in tmp_path.iterdir()}
    assert modes and set(modes.values()) == {0o600}, modes


def test_an_existing_world_readable_database_is_tightened(tmp_path, umask) -> None:
    from hotcold.iot.auth import TokenStore
    from hotcold.iot.store import SqliteStore

    db = tmp_path / "old.db"
    SqliteStore(db).close()
    for p in tmp_path.iterdir():
        os.chmod(p, 0o644)  # as an earlier version left it
    store = SqliteStore(db)
    tokens = TokenStore(db)
    try:
        tokens.create("bob")
        modes = {p.name: mode(p) for p in tmp_path.iterdir()}
        assert set(modes.values()) == {0o600}, modes
    finally:
        tokens.close()
        store.close()


def test_key_files_are_0600_even_over_a_leftover_tmp(tmp_path, umask) -> None:
    from hotcold.iot.keys import add_platform, load_keys

    keys = tmp_path / "keys.json"
    leftover = tmp_path / "keys.json.tmp"  # a crash between write and rename
    leftover.write_text("{}")
    os.chmod(leftover, 0o644)
    add_platform(keys, "P1")
    assert mode(keys) == 0o600
    add_platform(keys, "P2")
    assert mode(keys) == 0o600 and set(load_keys(keys)) == {"P1", "P2"}


def test_private_writes_are_0600_and_exclusive_when_asked(tmp_path, umask) -> None:
    from hotcold.iot.files import write_private

    token_file = tmp_path / "admin.token"
    token_file.write_text("old")
    os.chmod(token_file, 0o644)
    write_private(token_file, "hct_x\n")
    assert mode(token_file) == 0o600 and token_file.read_text() == "hct_x\n"
    with pytest.raises(FileExistsError):
        write_private(token_file, "again", exclusive=True)


def test_a_database_path_that_is_a_directory_is_one_clear_error(tmp_path) -> None:
    from hotcold.errors import ConfigError
    from hotcold.iot.store import SqliteStore

    with pytest.raises(ConfigError, match=str(tmp_path)):
        SqliteStore(tmp_path)
