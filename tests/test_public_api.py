"""The public surface is explicit and every module imports on its own."""

from __future__ import annotations

import doctest
import importlib
import os
import pkgutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest

import hotcold
from hotcold.errors import ConfigError, HotColdError, ReadingError

# hotcold.__main__ runs the command line when imported (python -m hotcold)
MODULES = sorted(
    m.name
    for m in pkgutil.walk_packages(hotcold.__path__, "hotcold.")
    if m.name != "hotcold.__main__"
)


@pytest.mark.parametrize("name", MODULES)
def test_all_names_exist(name: str) -> None:
    mod = importlib.import_module(name)
    for attr in getattr(mod, "__all__", []):
        if not hasattr(mod, attr):  # a package may list submodules it imports on demand
            importlib.import_module(f"{name}.{attr}")


# the optional hardware libraries (extras xbee, ble, ev3): their adapters import them only
# when an adapter is made, so every module must import without them, installed or not
HARDWARE_LIBRARIES = ("bleak", "digi", "ev3dev2")


def _import_alone(name: str) -> tuple[str, subprocess.CompletedProcess]:
    # a None in sys.modules makes `import bleak` (or `import digi.xbee...`) raise ImportError
    code = f"import sys\nsys.modules.update(dict.fromkeys({HARDWARE_LIBRARIES!r}))\nimport {name}"
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False
    )
    return name, res


def test_module_imports_alone() -> None:
    """Every module of the package imports in a fresh interpreter of its own, with none of the
    optional hardware libraries (a few interpreters at a time)."""
    assert len(MODULES) > 40 and "hotcold.runtime.adapters.xbee" in MODULES
    with ThreadPoolExecutor(max_workers=min(4, max(2, os.cpu_count() or 2))) as pool:
        results = list(pool.map(_import_alone, MODULES))
    failed = {
        name: (res.stderr.strip().splitlines() or [f"exit status {res.returncode}"])[-1]
        for name, res in results
        if res.returncode != 0
    }
    assert not failed, "modules that do not import on their own:\n" + "\n".join(
        f"  {name}: {why}" for name, why in failed.items()
    )


def test_one_exception_tree() -> None:
    assert issubclass(ConfigError, HotColdError) and issubclass(ReadingError, HotColdError)


def test_docstring_examples_run() -> None:
    from hotcold.policies import controller

    result = doctest.testmod(controller)
    assert result.attempted > 0 and result.failed == 0


def test_every_error_class_of_the_package_is_a_hotcold_error() -> None:
    found = []
    for name in MODULES:
        mod = importlib.import_module(name)
        for value in vars(mod).values():
            if (
                isinstance(value, type)
                and issubclass(value, BaseException)
                and value.__module__.startswith("hotcold")
            ):
                found.append(value)
                assert issubclass(value, HotColdError), value
    assert len({e.__name__ for e in found}) >= 4  # ConfigError, ReadingError, SweepError, ...


def test_the_registry_names_the_choices_everywhere() -> None:
    from typing import get_args

    from hotcold import registry

    cli_simulate = importlib.import_module("hotcold.cli.simulate")
    from hotcold.experiments.grid import Grid
    from hotcold.mobility import MobilityConfig
    from hotcold.policies import PolicyConfig
    from hotcold.sim import SimConfig

    def choices(model, field: str) -> set[str]:
        ann = model.model_fields[field].annotation
        while get_args(ann) and not all(isinstance(a, str) for a in get_args(ann)):
            ann = next(a for a in get_args(ann) if a is not type(None))
        return set(get_args(ann))

    from hotcold.policies.follower import follower_names
    from hotcold.policies.hotcold import HotColdConfig
    from hotcold.policies.trilateration import TrilaterationConfig

    followers = set(follower_names())
    assert {"hotcold", "trilateration", "static", "adaptive"} <= followers
    assert choices(HotColdConfig, "estimator") == set(registry.ESTIMATORS)
    assert choices(HotColdConfig, "variant") == set(registry.HOTCOLD_VARIANTS)
    assert choices(TrilaterationConfig, "design") == set(registry.TRILATERATION_DESIGNS)
    assert choices(PolicyConfig, "on_signal_loss") == set(registry.SIGNAL_LOSS_RULES)
    assert choices(MobilityConfig, "model") == set(registry.MOBILITY_MODELS)
    assert choices(SimConfig, "cycle_order") == set(registry.CYCLE_ORDERS)
    assert Grid(policy=sorted(followers)).policy == sorted(followers)
    with pytest.raises(ValueError, match="unknown follower 'nope'"):
        Grid(policy=["nope"])
    assert choices(Grid, "preset") == set(registry.PRESETS)
    from typer.testing import CliRunner

    from hotcold.cli import app

    # words only: a follower another test registered first lengthens the list, which then wraps
    shown = " ".join(
        CliRunner().invoke(app, ["simulate", "--help"], terminal_width=200).output.split()
    )
    # the help lists every follower of the package (one registered later in this process, by
    # another test or a --policy-module, comes after the help was made: "or one that ...")
    from hotcold.policies.follower import get_follower

    builtin = {
        n for n in followers if get_follower(n).step.py_func.__module__.startswith("hotcold.")
    }
    assert {"hotcold", "trilateration", "static", "adaptive", "gradient"} <= builtin
    assert all(name in shown for name in builtin), shown
    assert "or one that --policy-module registers" in shown
    assert {p.value for p in cli_simulate.Radio} == set(registry.PRESETS)
    for name in registry.PRESETS:
        assert isinstance(SimConfig.preset(name), SimConfig)
    with pytest.raises(ConfigError, match="unknown preset"):
        SimConfig.preset("nope")


def test_the_command_line_help_loads_no_simulator() -> None:
    code = (
        "import sys; from hotcold.cli import app; "
        "from typer.testing import CliRunner; "
        "[CliRunner().invoke(app, a) for a in (['--help'], ['simulate', '--help'], "
        "['sweep', '--help'], ['reproduce', '--help'], ['analyze', '--help'], "
        "['testbed', '--help'])]; "
        "print(' '.join(m for m in ('numba', 'pandas', 'dask', 'matplotlib', 'pyarrow') "
        "if m in sys.modules))"
    )
    # no follower module of the user's (one would be imported, numba with it)
    env = {k: v for k, v in os.environ.items() if k != "HOTCOLD_POLICY_MODULES"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env
    )
    assert out.stdout.strip() == ""


def test_the_simulator_and_the_experiments_import_neither_the_runtime_nor_the_iot_layer():
    """Dependencies point down: the batch engine, the testbed and the studies never load the
    robot runtime (hardware adapters) or the IoT layer (web services)."""
    code = (
        "import sys\n"
        "import hotcold.sim.engine, hotcold.testbed.runner, hotcold.experiments.reproduce\n"
        "import hotcold.experiments.compare, hotcold.experiments.tune\n"
        "print(sorted(m for m in sys.modules if m.startswith(('hotcold.runtime', 'hotcold.iot'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
