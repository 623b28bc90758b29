"""Numba's start-up, trimmed to what loading cached machine code needs.

Four costs of numba's start are spent on what a run that only loads cached code does not
need, and it skips them:

- **The registry refresh.** Before it loads the first cached function, numba refreshes its
  typing and target contexts: it imports every implementation registry (its string, array,
  set, random, typed-container and linear-algebra modules, cffi's C parser) and installs
  them. That is 0.3-0.4 s of a 1.3 s ``hotcold simulate --runs 1`` here, and loading machine
  code uses none of it: the registries type and lower code that is being compiled. Of what
  the refresh does, loading needs only what registers C symbols that compiled code links
  against: the runtime (NRT) and the hash secret (``numba.cpython.hashing``). Every other
  ``llvmlite.binding.add_symbol`` in numba runs when numba itself is imported, when the CPU
  context is made, or in a cached function's own re-initialisers (the threading layer of a
  ``parallel=True`` function), all of which still run. So a cached load here starts the
  runtime, imports the hash module, and loads; only when the cache has no entry (the
  function is about to be compiled) does it refresh first, exactly as numba does.
  ``SYMBOL_MODULES`` lists the modules of the installed numba that register symbols, and a
  test checks the list against numba's source, so a numba release that adds one fails that
  test rather than a run. The shortcut is taken only for the numba releases whose source
  was checked (``CHECKED_RELEASES``); others load as numba does.
- **The BLAS probe.** When numba imports its array-math registry it probes for BLAS by
  importing ``scipy.linalg`` (0.1-0.25 s here), only to decide how ``np.correlate`` and
  ``np.convolve`` compile. No compiled code of the package uses BLAS or LAPACK. So the
  registry is imported with the probe answered "not yet", and numba's answer is then
  restored: the flag is set to whether SciPy is installed, exactly what the probe would have
  found, and the linear-algebra functions load SciPy's BLAS themselves when compiled code
  first needs them. An import hook does this whenever the module is imported: when a
  cached function's environment names it (numba imports it to rebuild the environment),
  when numba refreshes its registries before a compilation, or when a user imports it. A
  run that loads only cached code whose environments do not name it never imports it.
- **numpy.ma.** Typing an array of records (numba types those in Python, for every call of
  an entry point) first asks whether it is a masked array, and that question imports
  ``numpy.ma``. Before ``numpy.ma`` is imported no value can be a masked array, so numba's
  typing module is given a view of numpy that answers with a class of which nothing is an
  instance until then, and with numpy's own afterwards (a test checks that a masked array
  is still refused).
- **The runtime's functions.** Starting numba's runtime compiles its own few functions
  (reference counting, the unresolved-symbol abort) with LLVM in every process, 40 ms here.
  They are kept as object code in the cache folder, keyed by numba's and llvmlite's
  versions and the CPU, checked by a hash, and loaded as any cached function is
  (:func:`start_runtime`); a missing or damaged file is compiled again.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import os
import sys
import types
from typing import Any

__all__ = [
    "CHECKED_RELEASES",
    "SYMBOL_MODULES",
    "defer_blas_probe",
    "start",
    "start_runtime",
]

_PROBED = ("scipy.linalg", "scipy.linalg.cython_blas")

CHECKED_RELEASES = ((0, 68),)  # numba releases whose symbol registrations were read
# numba's modules that call ``llvmlite.binding.add_symbol``, and when each runs for a load
SYMBOL_MODULES = {
    "numba.core.base": "imported with numba",
    "numba.core.externals": "when the CPU context is made",
    "numba.core.runtime.nrt": "start_runtime (as rtsys.initialize), before every cached load",
    "numba.cpython.hashing": "imported before every cached load",
    "numba.np.ufunc.parallel": "a parallel function's re-initialiser, run by its load",
}

_started = False


_ARRAYMATH = "numba.np.arraymath"


class _ProbeDeferringLoader(importlib.abc.Loader):
    """Runs numba's array-math module with the BLAS probe answered "not yet" (the probe's
    modules made unimportable while it runs), then gives the flag numba's own answer."""

    def __init__(self, loader: importlib.abc.Loader) -> None:
        self._loader = loader

    def create_module(self, spec):  # noqa: ANN001, ANN201 - the import system's protocol
        return self._loader.create_module(spec)

    def exec_module(self, module) -> None:  # noqa: ANN001
        module.__loader__ = module.__spec__.loader = self._loader  # as a plain import has it
        if any(m in sys.modules for m in _PROBED):  # SciPy's BLAS is loaded anyway
            self._loader.exec_module(module)
            return
        for name in _PROBED:
            sys.modules[name] = None  # type: ignore[assignment]  # import raises ImportError
        try:
            self._loader.exec_module(module)
        finally:
            for name in _PROBED:
                del sys.modules[name]
        module._HAVE_BLAS = importlib.util.find_spec("scipy") is not None


class _DeferBlasProbe(importlib.abc.MetaPathFinder):
    """Finds numba's array-math module, whoever imports it, with a loader that defers the
    probe: a cached function's environment that names it, numba's registry refresh before
    a compilation, or a user's import."""

    def find_spec(self, name, path=None, target=None):  # noqa: ANN001, ANN201
        if name != _ARRAYMATH:
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, path, target)
        if spec is None or spec.loader is None:
            return None
        spec.loader = _ProbeDeferringLoader(spec.loader)
        return spec


def defer_blas_probe() -> None:
    """From now on, numba's array-math module is imported without importing ``scipy.linalg``
    (whenever something imports it: nothing is imported here)."""
    if _ARRAYMATH in sys.modules or any(isinstance(f, _DeferBlasProbe) for f in sys.meta_path):
        return
    sys.meta_path.insert(0, _DeferBlasProbe())


class _NumpyBeforeMa:
    """numpy, as numba's ``typeof`` module sees it, until ``numpy.ma`` is imported.

    Typing an array of records (numba types those in Python) first asks whether it is a
    masked array, and ``np.ma`` imports ``numpy.ma`` (12 ms of a start). No value can be a
    masked array before that module is imported, so until then the question is answered
    with a class of which nothing is an instance; afterwards with numpy's own."""

    class _Ma:
        class MaskedArray:  # nothing is an instance of it
            pass

    def __init__(self, numpy: types.ModuleType) -> None:
        self._numpy = numpy

    def __getattr__(self, name: str) -> Any:
        if name == "ma" and "numpy.ma" not in sys.modules:
            return self._Ma
        return getattr(self._numpy, name)


def _runtime_file(codegen: Any) -> Any:
    """Where the runtime's compiled functions are kept for this numba, llvmlite and CPU
    (``None``: no writable cache)."""
    import hashlib

    import llvmlite
    import numba

    from hotcold import _jit_cache

    folder = _jit_cache.folder()
    if folder is None:
        return None
    key = repr((numba.__version__, llvmlite.__version__, codegen.magic_tuple()))
    return folder / f"nrt-{hashlib.sha256(key.encode()).hexdigest()[:16]}.bin"


def _read_runtime(path: Any) -> tuple | None:
    # the file: sha256 of the rest, the object code's length (8 bytes), object code, bitcode
    import hashlib

    try:
        raw = path.read_bytes()
    except OSError:
        return None
    if len(raw) < 40 or hashlib.sha256(raw[32:]).digest() != raw[:32]:
        return None  # missing, cut short or damaged: compiled again
    n = int.from_bytes(raw[32:40], "little")
    if not 0 < n < len(raw) - 40:
        return None
    return ("nrt", "object", (raw[40 : 40 + n], raw[40 + n :]))


def _write_runtime(path: Any, library: Any) -> None:
    import hashlib

    try:
        _, _, (objcode, bitcode) = library.serialize_using_object_code()
    except Exception:  # noqa: BLE001 - then it is compiled again next time, as numba does
        return
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        body = len(objcode).to_bytes(8, "little") + objcode + bitcode
        tmp.write_bytes(hashlib.sha256(body).digest() + body)
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)  # a read-only cache: compiled again next time


def start_runtime(ctx: Any) -> None:
    """``rtsys.initialize(ctx)``, numba's runtime started as numba 0.68 starts it (its C
    helpers registered as symbols, then its own compiled functions: reference counting and
    the unresolved-symbol abort), except that those functions are loaded as object code
    kept in the cache folder, as any cached function is, instead of being compiled by LLVM
    in every process (40 ms of a start here). They are compiled and kept on first use."""
    from llvmlite import binding as ll
    from numba.core import config
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.runtime import _nrt_python as _nrt
    from numba.core.runtime import nrtdynmod, rtsys

    if rtsys._init:
        return
    with global_compiler_lock:
        if rtsys._init:
            return
        if config.NRT_STATS:
            _nrt.memsys_enable_stats()
        for py_name, address in _nrt.c_helpers.items():
            ll.add_symbol(py_name if py_name.startswith("_") else "NRT_" + py_name, address)
        codegen = ctx.codegen()
        path = _runtime_file(codegen)
        library = None
        state = None if path is None else _read_runtime(path)
        if state is not None:
            try:
                library = codegen.unserialize_library(state)
            except Exception:  # noqa: BLE001 - a damaged file: compiled again, never trusted
                library = None
        if library is None:  # nrtdynmod.compile_nrt_functions, keeping the object code
            ir_module, library = nrtdynmod.create_nrt_module(ctx)
            library.enable_object_caching()
            library.add_ir_module(ir_module)
            library.finalize()
            if path is not None:
                _write_runtime(path, library)
        rtsys._library = library
        rtsys._init = True


def _checked_release() -> bool:
    import numba

    try:
        major, minor = (int(p) for p in numba.__version__.split(".")[:2])
    except ValueError:
        return False
    return (major, minor) in CHECKED_RELEASES


def start() -> None:
    """Make numba load cached functions without refreshing its registries (once)."""
    global _started
    if _started:
        return
    _started = True
    defer_blas_probe()  # whoever imports the array-math module (numba's own load included)
    if not _checked_release():
        return
    import numba.cpython.hashing  # noqa: F401  # registers the hash secret's symbols
    from numba.core.typing import typeof

    if isinstance(typeof.np, types.ModuleType):
        typeof.np = _NumpyBeforeMa(typeof.np)
    from numba.core import caching

    numbas_load = caching.Cache.load_overload

    def load_overload(self, sig, target_context):
        start_runtime(target_context)  # the runtime's symbols and functions (idempotent)
        with self._guard_against_spurious_io_errors():
            data = self._load_overload(sig, target_context)
        if data is not None:
            return data
        return numbas_load(self, sig, target_context)  # refresh, then look again (a race)

    caching.Cache.load_overload = load_overload
