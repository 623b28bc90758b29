"""Entry points generated per set of followers, and what their cache keys cover."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import hotcold
from hotcold import _jit_cache
from hotcold.policies import codegen, get_follower
from hotcold.policies.follower import follower_names

PACKAGE = Path(hotcold.__file__).resolve().parent


@pytest.fixture()
def copy(tmp_path: Path) -> Path:
    root = tmp_path / "hotcold"
    shutil.copytree(PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__", "*.nb?"))
    return root


def _append(path: Path, text: str = "\n# an edit\n") -> None:
    path.write_text(path.read_text() + text)


def test_an_edit_to_a_follower_leaves_the_shared_cache_folder_alone(copy: Path) -> None:
    before = _jit_cache.sources_digest(copy)
    _append(copy / "policies" / "gradient.py")
    _append(copy / "policies" / "trilateration.py")
    assert _jit_cache.sources_digest(copy) == before
    _append(copy / "radio.py")  # shared compiled code: a new folder
    assert _jit_cache.sources_digest(copy) != before


def test_every_follower_module_is_a_plug_in_and_no_shared_module_imports_one(copy: Path) -> None:
    def files_of(modules: set[str]) -> set[Path]:
        return {
            copy.joinpath(*m.split(".")[1:]).with_suffix(".py")
            for m in modules
            if m.startswith("hotcold.")
        }

    # a follower's module is the one of its compiled step
    files = files_of({get_follower(n).step.py_func.__module__ for n in follower_names()})
    assert len(files) == 7  # hotcold adaptive trilateration static particle gradient optimised
    for f in files:
        assert "\n__hotcold_plugin__ = True" in f.read_text(), f
    shared = set(_jit_cache.compiled_sources(copy))
    assert not shared & files
    # options kept in a module of their own (Hot-Cold's, read by the help without numba)
    # are no shared compiled source either: an edit to them re-keys no other follower
    options = files_of({get_follower(n).options.__module__ for n in follower_names()})
    assert copy / "policies" / "hotcold_options.py" in options
    assert not shared & options
    assert copy / "policies" / "core.py" in shared and copy / "sim" / "kernel.py" in shared


def test_a_followers_key_covers_the_modules_it_compiles_and_no_other(copy: Path) -> None:
    closure = _jit_cache.dependency_closure({copy / "policies" / "adaptive.py"}, copy)
    names = {p.relative_to(copy).as_posix() for p in closure}
    # adaptive Hot-Cold compiles Hot-Cold's window logic and the estimators
    assert {"policies/adaptive.py", "policies/hotcold.py", "estimators.py"} <= names
    assert "policies/gradient.py" not in names and "policies/particle.py" not in names
    hot = {
        p.relative_to(copy).as_posix()
        for p in _jit_cache.dependency_closure({copy / "policies" / "hotcold.py"}, copy)
    }
    assert "policies/adaptive.py" not in hot and "policies/trilateration.py" not in hot


def test_generated_modules_name_only_their_follower_and_are_reused() -> None:
    hot, tri = get_follower("hotcold"), get_follower("trilateration")
    one = codegen.kernel_module(hot, {True})
    assert codegen.kernel_module(hot, {True}) is one
    text = Path(one.__file__).read_text()
    assert "loop_function('hotcold', False)" in text and "trilateration" not in text
    assert "_cycles_general" not in text  # only the loop a run needs
    both = codegen.kernel_module(hot, {True, False})
    assert Path(both.__file__).name != Path(one.__file__).name
    both_text = Path(both.__file__).read_text()
    assert "loop_function('hotcold', True)" in both_text and "in_open_field" in both_text
    other = Path(codegen.kernel_module(tri, {True}).__file__).read_text()
    assert "loop_function('trilateration', False)" in other and "'hotcold'" not in other
    # each follower's loop is a module of its own, shared by every block that uses it
    loop = codegen.loop_module(hot, False)
    assert "registered_step('hotcold')" in Path(loop.__file__).read_text()
    assert codegen.loop_module(hot, False) is loop


BOUND_NAMES = """
from hotcold.policies import codegen, get_follower
hot = get_follower("hotcold")
for paths in ({True}, {False}, {True, False}):
    print(codegen.kernel_module(hot, paths)._seed.py_func.__qualname__)
print(codegen.batch_module(hot)._batch.py_func.__qualname__)
"""


def test_bound_copies_are_named_by_the_module_that_binds_them() -> None:
    """Numba names compiled code by module, qualified name, a per-process counter and the
    argument types; the kernels of one follower's three loop sets bind one template with
    the same argument types, so their copies must differ by name, and by the same name in
    every process (cached code compiled by several processes is linked into one)."""
    import subprocess
    import sys

    hot = get_follower("hotcold")
    kernels = [codegen.kernel_module(hot, p) for p in ({True}, {False}, {True, False})]
    names = [k._seed.py_func.__qualname__ for k in kernels]
    assert len(set(names)) == 3
    for kernel, name in zip(kernels, names, strict=True):
        assert name == "simulate_seed__" + kernel.__name__.rpartition(".")[2]
    batch = codegen.batch_module(hot)._batch.py_func.__qualname__
    assert batch == "decide_batch__" + codegen.batch_module(hot).__name__.rpartition(".")[2]
    other = subprocess.run(
        [sys.executable, "-c", BOUND_NAMES], capture_output=True, text=True, check=True
    ).stdout.split()
    assert other == [*names, batch]


def test_a_steps_own_code_is_not_cached_apart_from_its_entry_points() -> None:
    # a cache=True step would be keyed by its own file alone and could keep stale code of
    # the modules it calls; its code is cached inside the generated entry points instead
    for name in follower_names():
        step = get_follower(name).step
        assert type(step._cache).__name__ == "NullCache", name


def test_a_templates_text_is_what_inspect_reads() -> None:
    """The engine's loop is generated from its template's text, read from the file's lines
    without tokenising: the same text as ``inspect.getsource`` for every top-level function
    of the modules that hold templates or steps (so the generated files stay the same)."""
    import importlib
    import inspect

    names = ["hotcold.sim.kernel", "hotcold.policies.core", "hotcold.policies.codegen"]
    names += ["hotcold.policies.hotcold", "hotcold.policies.gradient", "hotcold.sim.motion"]
    checked = 0
    for name in names:
        module = importlib.import_module(name)
        for obj in vars(module).values():
            fn = getattr(obj, "py_func", obj)
            if inspect.isfunction(fn) and fn.__module__ == name and "." not in fn.__qualname__:
                assert codegen._function_source(fn) == inspect.getsource(fn), fn.__qualname__
                checked += 1
    assert checked >= 30  # (40 when written)


def test_a_source_digest_is_read_once_a_process_for_each_state_of_its_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    mine = tmp_path / "mine.py"
    mine.write_text("from hotcold.policies import mechanics\n\nX = 1\n")
    plain = _jit_cache.closure_digest
    calls: list[list[Path]] = []

    def counting(files, *args, **kwargs):
        calls.append(sorted(files))
        return plain(files, *args, **kwargs)

    monkeypatch.setattr(_jit_cache, "closure_digest", counting)
    first = codegen._digest({mine})
    assert first == plain({mine})
    # the second call reads nothing of the package: the file is as it was
    assert codegen._digest({mine}) == first and len(calls) == 1
    mine.write_text("from hotcold.policies import mechanics\n\nX = 2  # edited\n")
    second = codegen._digest({mine})  # the file changed: its digest is made again
    assert len(calls) == 2 and second != first and second == plain({mine})
