"""The compiled-code cache is keyed by every source that ends up in compiled code."""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
from pathlib import Path

import hotcold
from hotcold._jit_cache import (
    closure_digest,
    compiled_sources,
    dependency_closure,
    memo_digest,
    sources_digest,
)

PACKAGE = Path(hotcold.__file__).parent


def test_the_key_covers_compiled_modules_and_what_they_import(tmp_path: Path) -> None:
    root = tmp_path / "hotcold"
    shutil.copytree(PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__"))
    names = {str(p.relative_to(root)) for p in compiled_sources(root)}
    # modules with compiled functions, and the plain modules whose constants they freeze
    assert {"sim/kernel.py", "policies/core.py", "rng.py", "registry.py"} <= names
    assert "policies/decision.py" in names
    # followers are plug-ins: their generated entry points are keyed by their own sources
    assert "policies/hotcold.py" not in names and "policies/gradient.py" not in names
    assert "cli/simulate.py" not in names and "experiments/report.py" not in names
    before = sources_digest(root)
    # an edit in a module that compiled code only imports selects a new cache
    reg = root / "registry.py"
    reg.write_text(reg.read_text() + "\n# edited\n")
    edited = sources_digest(root)
    assert edited != before
    # an edit in the command line does not
    cli = root / "cli" / "simulate.py"
    cli.write_text(cli.read_text() + "\n# edited\n")
    assert sources_digest(root) == edited


def test_the_remembered_key_follows_every_edit(tmp_path: Path) -> None:
    root = tmp_path / "hotcold"
    shutil.copytree(PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__"))
    base = tmp_path / "cache"
    base.mkdir()
    first = memo_digest(base, root)
    assert first == sources_digest(root)
    assert len(list(base.glob("sources-*.json"))) == 1
    assert memo_digest(base, root) == first  # remembered: the same key
    reg = root / "registry.py"
    reg.write_text(reg.read_text() + "\n# edited\n")  # a new size and time
    assert memo_digest(base, root) == sources_digest(root) != first
    # a damaged memo is recomputed, never trusted
    memo = next(base.glob("sources-*.json"))
    memo.write_text("{not json")
    assert memo_digest(base, root) == sources_digest(root)
    memo.write_text('{"stats": [], "digest": "stale"}')
    assert memo_digest(base, root) == sources_digest(root)


def test_a_followers_remembered_digest_follows_every_edit_of_its_sources(tmp_path: Path) -> None:
    """A follower's sources (its own file outside the package and the package modules it
    imports): the remembered digest equals one computed from scratch after every edit."""
    root = tmp_path / "hotcold"
    shutil.copytree(PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__"))
    base = tmp_path / "cache"
    base.mkdir()
    mine = tmp_path / "my_follower.py"
    mine.write_text("from hotcold.policies.decision import HOT\n")

    def plain() -> str:  # the digest computed from scratch, as the test reads it
        h = hashlib.sha256()
        for f in sorted(dependency_closure([mine], root)):
            h.update(str(f).encode())
            h.update(f.read_bytes())
        return h.hexdigest()[:16]

    assert root / "policies" / "decision.py" in dependency_closure([mine], root)
    first = closure_digest({mine}, root, base)
    assert first == plain() and len(list(base.glob("closures-*.json"))) == 1
    assert closure_digest([mine], root, base) == first  # remembered
    mine.write_text(mine.read_text() + "# edited\n")  # the follower's own file
    second = closure_digest([mine], root, base)
    assert second == plain() != first
    dec = root / "policies" / "decision.py"  # a package module it imports
    dec.write_text(dec.read_text() + "\n# edited\n")
    third = closure_digest([mine], root, base)
    assert third == plain() != second
    cli = root / "cli" / "simulate.py"  # a module outside its sources
    cli.write_text(cli.read_text() + "\n# edited\n")
    assert closure_digest([mine], root, base) == third
    memo = next(base.glob("closures-*.json"))
    for damaged in ("{not json", '{"stats": [], "closures": {"x": 1}}', "[1, 2]"):
        memo.write_text(damaged)
        assert closure_digest([mine], root, base) == third  # recomputed, never trusted


def test_numba_is_pointed_at_the_keyed_folder(tmp_path: Path) -> None:
    code = (
        "import hotcold, numba.core.config as c, hotcold._jit_cache as j; "
        "print(c.CACHE_DIR); print(j.sources_digest())"
    )
    env = {"HOTCOLD_CACHE_DIR": str(tmp_path), "PATH": "/usr/bin:/bin"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    ).stdout.split()
    assert out[0] == str(tmp_path / f"numba-{out[1]}")
    assert (tmp_path / f"numba-{out[1]}").is_dir()


def test_child_processes_use_the_parents_folder(tmp_path: Path) -> None:
    """Dask's workers and other children inherit the NUMBA_CACHE_DIR that ``import
    hotcold`` sets; they must load the parent's compiled code, not nest a new folder."""
    show = "import hotcold, numba.core.config as c; print(c.CACHE_DIR)"
    code = (
        "import subprocess, sys, hotcold, numba.core.config as c; print(c.CACHE_DIR); "
        f"subprocess.run([sys.executable, '-c', {show!r}], check=True)"
    )
    # the default location, as on a machine where no cache variable is set
    env = {"XDG_CACHE_HOME": str(tmp_path), "PATH": "/usr/bin:/bin"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    ).stdout.split()
    assert len(out) == 2 and out[0] == out[1], out
    assert Path(out[0]).parent == tmp_path / "hotcold"
    assert [p.name for p in (tmp_path / "hotcold").glob("numba-*/numba-*")] == []
