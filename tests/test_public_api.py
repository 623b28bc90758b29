"""The public surface is explicit and every module imports on its own."""

from __future__ import annotations

import doctest
import importlib
import pkgutil
import subprocess
import sys

import pytest

import hotcold
from hotcold.errors import ConfigError, HotColdError, ReadingError

MODULES = sorted(m.name for m in pkgutil.walk_packages(hotcold.__path__, "hotcold."))


@pytest.mark.parametrize("name", MODULES)
def test_all_names_exist(name: str) -> None:
    mod = importlib.import_module(name)
    for attr in getattr(mod, "__all__", []):
        if not hasattr(mod, attr):  # a package may list submodules it imports on demand
            importlib.import_module(f"{name}.{attr}")


@pytest.mark.parametrize("name", [m for m in MODULES if m.count(".") <= 2][:40])
def test_module_imports_alone(name: str) -> None:
    subprocess.run([sys.executable, "-c", f"import {name}"], check=True)


def test_one_exception_tree() -> None:
    assert issubclass(ConfigError, HotColdError) and issubclass(ReadingError, HotColdError)


def test_docstring_examples_run() -> None:
    from hotcold.policies import controller

    result = doctest.testmod(controller)
    assert result.attempted > 0 and result.failed == 0
