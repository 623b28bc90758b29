"""Numba's start-up, trimmed to loading cached code (``hotcold._numba_start``).

- A process that only loads cached code imports none of numba's compile-time registries (nor
  ``numpy.ma``) and gets bit-identical results to one that loads as numba does.
- A cached function that hashes (it links against the hash secret's symbols) loads and runs.
- After such a load, compiling new code still works (the refresh happens then).
- Every module of the installed numba that registers C symbols is one the shortcut handles.
- The runtime's own functions are loaded as kept object code; a damaged file is remade.
- The simulator runs without importing ``scipy.linalg``, and compiled BLAS still works.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numba
import pytest

from hotcold import _numba_start

CHECKED = _numba_start._checked_release()


def _python(code: str, env: dict | None = None, cwd: Path | None = None) -> str:
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
        env=env,
        cwd=cwd,
    ).stdout


RUN = """
import json, sys
# (numba.np.arraymath and numba.np.arrayobj too: no cached environment of the simulator's
# names them, serial or parallel, and they are imported only when something needs them)
REGISTRIES = ("numba.typed.typeddict", "numba.np.random.generator_methods",
              "numba.np.polynomial.polynomial_functions", "cffi", "numba.np.arraymath",
              "numba.np.arrayobj")
{before}
from hotcold.sim.config import SimConfig
from hotcold.sim.engine import simulate
r = simulate([SimConfig(cycles=300)], [1, 2, 3])
many = simulate([SimConfig(cycles=300)], range(1, 251))  # on the worker threads
masked_before = "numpy.ma" in sys.modules
import numpy as np
import numba
from numba.core import errors
try:  # a masked array is still refused, once numpy.ma exists
    numba.typeof(np.ma.array([1.0, 2.0]))
    refused = False
except errors.NumbaTypeError:
    refused = True
print(json.dumps({{
    "kpis": {{k: [float(x) for x in v] for k, v in r.runs.to_dict("list").items()}},
    "parallel": {{k: [float(x) for x in v] for k, v in many.runs.to_dict("list").items()}},
    "registries": sorted(m for m in REGISTRIES if m in sys.modules),
    "masked_before": masked_before,
    "masked_refused": refused,
}}))
"""
NUMBAS_OWN = "import hotcold._numba_start as s; s._started = True  # numba's own load"


@pytest.mark.skipif(not CHECKED, reason=f"numba {numba.__version__} loads as numba does")
def test_a_cached_load_skips_the_registries_and_changes_no_result():
    _python(RUN.format(before=""))  # compile, if the cache is cold
    trimmed = json.loads(_python(RUN.format(before="")))
    numbas = json.loads(_python(RUN.format(before=NUMBAS_OWN)))
    assert trimmed["registries"] == []
    # typing the records did not import numpy.ma, and a masked array is refused as before
    assert trimmed["masked_before"] is False and numbas["masked_before"] is True
    assert trimmed["masked_refused"] is True and numbas["masked_refused"] is True
    assert numbas["registries"] != []  # numba's own load imports them: the check can fail
    assert trimmed["kpis"] == numbas["kpis"]
    assert trimmed["parallel"] == numbas["parallel"]
    assert len(trimmed["kpis"]) > 3 and len(trimmed["parallel"]["seed"]) == 250


HASHING_MODULE = """
import numpy as np
from numba import njit

@njit(cache=True)
def distinct(a):
    s = set()
    for x in a:
        s.add(x)
    return len(s), hash("hot-cold")
"""

CALL = """
import hotcold.rng  # installs the trimmed cached load
import sys
sys.path.insert(0, ".")
import numpy as np
import hashmod
print(*hashmod.distinct(np.array([3, 1, 3, 2, 1])))
from numba import njit

@njit
def joined(n):  # compiled after the trimmed load: needs the registries
    d = dict()
    for i in range(n):
        d[i] = str(i)
    return len(d)

print("compiled", joined(4))
"""


def test_a_cached_function_that_hashes_loads_and_new_code_still_compiles(tmp_path):
    (tmp_path / "hashmod.py").write_text(HASHING_MODULE)
    # a cache of the test's own (the package points numba at a folder under it)
    env = {**os.environ, "HOTCOLD_CACHE_DIR": str(tmp_path / "cache"), "PYTHONHASHSEED": "7"}
    first = _python(CALL, env=env, cwd=tmp_path).split()
    assert list((tmp_path / "cache").rglob("*distinct*.nbi")), "the function was not cached"
    second = _python(CALL, env=env, cwd=tmp_path).split()
    assert first[0] == second[0] == "3"
    assert first[1] == second[1]  # the same hash secret: the symbols were registered
    assert second[-2:] == ["compiled", "4"]


RUNTIME = """
import sys
import numpy as np
import hotcold
from numba import njit
from numba.core.registry import cpu_target
from hotcold._numba_start import _runtime_file, start_runtime

ctx = cpu_target.target_context
start_runtime(ctx)

@njit
def made(n):  # compiled after the runtime started: arrays counted by its functions
    out = []
    for i in range(n):
        out.append(np.arange(i))
    return sum([len(x) for x in out])

print(made(5), _runtime_file(ctx.codegen()).stat().st_size)
"""


@pytest.mark.skipif(not CHECKED, reason=f"numba {numba.__version__} loads as numba does")
def test_the_runtimes_functions_are_kept_as_object_code_and_a_damaged_file_is_remade(tmp_path):
    env = {**os.environ, "HOTCOLD_CACHE_DIR": str(tmp_path)}
    first = _python(RUNTIME, env=env).split()  # compiles the runtime's functions, keeps them
    (kept,) = tmp_path.glob("numba-*/nrt-*.bin")
    second = _python(RUNTIME, env=env).split()  # loads them
    assert first == second and first[0] == "10" and int(first[1]) > 1000
    good = kept.read_bytes()
    flipped = bytearray(good)
    flipped[len(good) // 2] ^= 0x10  # one bit of the machine code
    for damaged in (b"", b"\x01" * 12, good[:100], bytes(flipped)):
        kept.write_bytes(damaged)
        assert _python(RUNTIME, env=env).split() == first  # compiled again, and kept again
        assert kept.read_bytes() == good


def _symbol_modules() -> set[str]:
    root = Path(numba.__file__).parent
    found = set()
    for p in root.rglob("*.py"):
        rel = p.relative_to(root)
        if "tests" in rel.parts:
            continue
        if re.search(r"\badd_symbol\(", p.read_text(encoding="utf-8", errors="replace")):
            found.add(".".join(("numba", *rel.with_suffix("").parts)))
    return found


@pytest.mark.skipif(not CHECKED, reason=f"numba {numba.__version__} loads as numba does")
def test_every_module_of_numba_that_registers_symbols_is_handled():
    assert _symbol_modules() == set(_numba_start.SYMBOL_MODULES)


BLAS = """
import sys
import numpy as np
from hotcold.sim.config import SimConfig
from hotcold.sim.engine import simulate

simulate([SimConfig(cycles=20)], [1])
print("after simulate:", "scipy.linalg" in sys.modules)

import numba
import numba.np.arraymath as arraymath

@numba.njit
def products(a, b):
    return np.dot(a, b), np.correlate(a, b)[0]

print("blas flag:", arraymath._HAVE_BLAS)
print("products:", products(np.arange(3.0), np.ones(3)))
print("after dot:", "scipy.linalg" in sys.modules)
"""


def test_simulator_runs_without_scipy_linalg_and_blas_still_works():
    out = _python(BLAS)
    assert "after simulate: False" in out
    assert "blas flag: True" in out  # numba's own answer, restored
    assert "products: (3.0, 3.0)" in out
    assert "after dot: True" in out  # BLAS loaded when compiled code first needed it
