"""Compiled entry points generated for the followers a run uses, cached by what they use.

The engine's loop (``hotcold.sim.kernel.run_cycles``) and the controller's batch step
(``hotcold.policies.core.decide_batch``) are templates: plain functions that call a global
``follower_step``. For each follower a run uses, this module writes a small module in which
the loop's text is compiled with ``follower_step`` resolved to that follower's step (and
``GENERAL``: the open field's loop or the general one; and, for a block of a compiled radio
model, ``sample`` to that model's radio stage, :func:`radio_sample`), and numba caches it there
(:func:`loop_module`); for a block of the follower's runs (the engine runs each follower's
configurations in blocks of their own), a module of entry points (``simulate_block`` /
``simulate_block_serial``) that take each run through the loop its path needs, the open
field's or the general one (:func:`kernel_module`); for the controller, ``step_batch`` per
follower (:func:`batch_module`). A run thus compiles the followers it uses and no other,
each loop once, and every follower's step is compiled into its own loop (inlined when it
asks for it, as Hot-Cold's does).

A generated module's file name is a hash of its text and of every source it compiles: the
template modules, each follower's module (and a compiled radio model's) and whatever package
modules those import (the
``hotcold._jit_cache`` digest of the shared compiled modules names the cache folder
itself). Numba caches the entry points beside that file, so an edit to one follower's module
gives the modules that use it new files and leaves every other one cached.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import itertools
import linecache
import os
import sys
import tempfile
import threading
import types
from pathlib import Path
from typing import Any

from hotcold.policies.follower import Follower, get_follower

__all__ = [
    "batch_module",
    "bind",
    "kernel_module",
    "radio_sample",
    "registered_step",
    "source_digest",
]

_LOCK = threading.RLock()
_COPIES = itertools.count(1)
_MODULES: dict[str, types.ModuleType] = {}
#: the source digests of this process (see _digest)
_DIGESTS: dict[tuple, str] = {}
_SAMPLES: dict[str, tuple[Any, Any]] = {}  # model name -> (its mean_rss, the bound stage)
_TMP: Path | None = None

_KERNEL_ARGS = (
    "c, r, k0, nk, targets, fading, ikey, segments, setting_records, run_records, aux, no_trace"
)
_BLOCK_ARGS = "k_start, k_end, chunk, world, seed_records, setting_records, run_records, scratch"
_BATCH_ARGS = (
    "params, state, buf, readings, x, y, heading, out_move, out_heading, out_halted, "
    "out_indication, aux, turning, out_window"
)


def bind(template: types.FunctionType, owner: str, /, **names: Any) -> types.FunctionType:
    """``template`` with its module's globals plus ``names``: the same code, resolving
    ``names`` (for example ``follower_step``) to the given objects when numba compiles it.

    ``owner``: the name of the generated module that binds it, which becomes part of the
    copy's qualified name (``simulate_seed__kernel_<hash>``). Numba names compiled code by
    module, qualified name, a counter of its own process and the argument types, and that
    name must be unique: cached code compiled by different processes is linked into one,
    and two definitions of one name are taken for the same function. Two copies of a
    template bound to different names (another follower, the other loop) have the same
    argument types, so only this part of the name tells them apart in every process."""
    scope = dict(template.__globals__)
    scope.update(names)
    # a code object of its own (code objects compare by content: the name makes it differ):
    # numba keeps what it derived from a function's bytecode, the globals it resolved
    # included, per code object, so two copies must not share one
    code = template.__code__.replace(co_name=f"{template.__name__}_{next(_COPIES)}")
    fn = types.FunctionType(
        code, scope, template.__name__, template.__defaults__, template.__closure__
    )
    fn.__qualname__ = f"{template.__qualname__}__{owner.rpartition('.')[2]}"
    fn.__doc__ = template.__doc__
    fn.__module__ = template.__module__
    return fn


def registered_step(name: str) -> Any:
    """The compiled step of the follower registered as ``name`` (generated modules call it
    at import to bind their templates)."""
    return get_follower(name).step


def radio_sample(name: str) -> Any:
    """The radio stage (``hotcold.radio.sample``) bound to the compiled mean RSS of the radio
    model registered as ``name`` (``hotcold.radio_models``): generated loops of blocks of
    that model call it, inlined, where the template calls ``sample``."""
    from numba import njit

    from hotcold import radio
    from hotcold.radio_models import get_radio_model

    mean, _ = get_radio_model(name).kernels()
    with _LOCK:
        known = _SAMPLES.get(name)
        if known is not None and known[0] is mean:
            return known[1]
        opts = {"nogil": True, "error_model": "numpy", "inline": "always"}
        # the copies are named by the model (model_mean_rss__radio_<name>), as bind says
        owner = f"radio_{name}"
        rss = njit(**opts)(bind(radio.model_mean_rss, owner, model_rss=mean))
        stage = njit(**opts)(bind(radio.sample.py_func, owner, radio_mean_rss=rss))
        _SAMPLES[name] = (mean, stage)
        return stage


def _model_modules(model: Any) -> tuple[set[Path], list[str]]:
    # the files and module names of a compiled radio model's functions
    fns = [getattr(f, "py_func", f) for f in model.kernels()]
    files = {f for f in map(_module_file, fns) if f is not None}
    return files, [f.__module__ for f in fns]


def _module_file(obj: Any) -> Path | None:
    target = getattr(obj, "py_func", obj)
    try:
        f = inspect.getsourcefile(target)
    except TypeError:
        return None
    return Path(f).resolve() if f else None


def source_digest(spec: Follower) -> str:
    """A hash of the sources a follower's compiled code depends on: the files of its step
    and of its options, and every package module they import (transitively)."""
    files = {f for f in (_module_file(spec.step), _module_file(spec.options)) if f is not None}
    return _digest(files)


def _digest(files: set[Path]) -> str:
    # closure_digest of ``files``, once a process for each state (time, size) of the files
    # themselves. The package's modules this process imported do not change under it, so
    # their digest stands as long as it runs (an edit made since is not the code that runs),
    # while a follower's file loaded again after an edit gets a new one. Before, every
    # simulate() call read the state of all the package's modules: about 1 ms a call.
    from hotcold._jit_cache import closure_digest

    state = []
    for f in sorted(files):
        try:
            st = f.stat()
            state.append((str(f), st.st_mtime_ns, st.st_size))
        except OSError:
            state.append((str(f), -1, -1))
    key = tuple(state)
    digest = _DIGESTS.get(key)
    if digest is None:
        digest = _DIGESTS[key] = closure_digest(files)
    return digest


def _folder() -> Path:
    global _TMP
    from hotcold import _jit_cache

    base = _jit_cache.folder()
    if base is not None:
        out = base / "generated"
        try:
            out.mkdir(parents=True, exist_ok=True)
            return out
        except OSError:
            pass
    if _TMP is None:  # no writable cache: a folder of this process (compiled in memory)
        _TMP = Path(tempfile.mkdtemp(prefix="hotcold-generated-"))
    return _TMP


def _load(kind: str, text: str, spec: Follower, radio_model: str | None = None) -> types.ModuleType:
    h = hashlib.sha256(text.encode())
    h.update(spec.name.encode())
    h.update(source_digest(spec).encode())
    # the modules the compiled code refers to by name (a script run as __main__ and the
    # same file loaded by --policy-module are two modules to the cache)
    h.update(getattr(spec.step, "py_func", spec.step).__module__.encode())
    h.update(spec.options.__module__.encode())
    if radio_model is not None:  # a compiled radio model's sources and modules, likewise
        from hotcold.radio_models import get_radio_model

        files, names = _model_modules(get_radio_model(radio_model))
        h.update(radio_model.encode())
        h.update(_digest(files).encode())
        for n in names:
            h.update(n.encode())
    key = f"{kind}_{h.hexdigest()[:20]}"
    with _LOCK:
        mod = _MODULES.get(key)
        if mod is not None:
            return mod
        path = _folder() / f"{key}.py"
        if not path.is_file():
            # written once, never replaced: numba's cache index is keyed by the file's time
            tmp = path.with_name(f".{key}.{os.getpid()}.{threading.get_ident()}.tmp")
            tmp.write_text(text, encoding="utf-8")
            try:
                os.link(tmp, path)
            except FileExistsError:
                pass  # another process wrote the same text first
            except OSError:
                os.replace(tmp, path)  # a file system without hard links
            finally:
                tmp.unlink(missing_ok=True)
        name = f"hotcold._generated.{key}"
        module_spec = importlib.util.spec_from_file_location(name, path)
        assert module_spec is not None and module_spec.loader is not None
        mod = importlib.util.module_from_spec(module_spec)
        sys.modules[name] = mod
        module_spec.loader.exec_module(mod)
        _MODULES[key] = mod
        return mod


_HEADER = '''"""Generated by hotcold.policies.codegen for: {what}. Do not edit: the file's name is a
hash of its text and of the sources it compiles."""

from __future__ import annotations

import numpy as np
from numba import get_thread_id, njit, prange

from hotcold.policies.codegen import bind, registered_step

#: what this module compiles, in a user's words (shown while it compiles: hotcold.compilation)
WHAT = {what_repr}
'''


def kernel_module(
    spec: Follower, paths: set[bool], radio_model: str | None = None
) -> types.ModuleType:
    """The engine's entry points for a block of the follower ``spec``, compiling its loop in
    the open field (``True`` in ``paths``: no world, one antenna, no trajectory) and/or in
    general (``False``); with ``radio_model`` (a compiled radio model's name: ``None`` for
    log-distance models, whose blocks get the same module as ever), its radio stage is that
    model's (:func:`radio_sample`)."""
    from hotcold.sim import kernel as K

    # the records, one by one, in the order of run_cycles' arguments
    records = ", ".join(
        [
            f"setting_records[{K.SETTING_FOLLOWER}][c]",
            f"run_records[{K.RUN_FOLLOWER}][r]",
            "c, r, k0, nk, targets, fading, ikey, segments",
            f"setting_records[{K.SETTING_SETTINGS}]",
            f"setting_records[{K.SETTING_RADIO}]",
            f"setting_records[{K.SETTING_SAFETY}]",
            f"setting_records[{K.SETTING_DRIVE}]",
            f"setting_records[{K.SETTING_METRICS}]",
            f"run_records[{K.RUN_TRAJ_ROWS}]",
            f"run_records[{K.RUN_BUF}]",
            f"run_records[{K.RUN_ROBOT}]",
            f"run_records[{K.RUN_SAFETY}]",
            f"run_records[{K.RUN_METRICS}]",
            f"run_records[{K.RUN_TRAJ}]",
            "aux, no_trace",
        ]
    )
    what = f"the simulator for {spec.name}"
    model_arg = ""
    if radio_model is not None:
        what += f" with the radio model {radio_model}"
        model_arg = f", {radio_model!r}"
    lines = [_HEADER.format(what=what, what_repr=repr(what))]
    lines.append("from hotcold.policies.codegen import loop_function")
    lines.append("from hotcold.sim import kernel as _k\n")
    for open_field in sorted(paths, reverse=True):
        tag = "open" if open_field else "general"
        lines.append(f"_cycles_{tag} = loop_function({spec.name!r}, {not open_field}{model_arg})")
    lines.append("\n\n@njit(nogil=True, error_model='numpy')")
    lines.append(f"def _advance_run({_KERNEL_ARGS}):")
    # literal positions: a tuple of records of several types is indexed by constants only
    if len(paths) == 1:
        tag = "open" if next(iter(paths)) else "general"
        lines.append(f"    _cycles_{tag}({records})")
    else:
        lines.append("    setting = setting_records[_k.SETTING_SETTINGS][c]")
        lines.append("    if _k.in_open_field(setting, run_records[_k.RUN_TRAJ_ROWS][r]):")
        lines.append(f"        _cycles_open({records})")
        lines.append("    else:")
        lines.append(f"        _cycles_general({records})")
    lines.append(
        "\n\n_seed = njit(nogil=True, error_model='numpy')("
        "bind(_k.simulate_seed, __name__, advance_run=_advance_run))"
    )
    lines.append(
        f"""

@njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def simulate_block({_BLOCK_ARGS}):
    for s in prange(seed_records[0].shape[0]):
        t = get_thread_id()  # the thread's own work arrays (in [0, get_num_threads()))
        # prange's index is unsigned: as int64 it selects the serial path's compiled seed
        # loop (one compilation of the pipeline instead of two)
        _seed(np.int64(s), k_start, k_end, chunk, world, seed_records, setting_records,
              run_records, (scratch[0][t], scratch[1][t], scratch[2][t], scratch[3]))


@njit(cache=True, nogil=True, error_model="numpy")
def simulate_block_serial({_BLOCK_ARGS}):
    work = (scratch[0][0], scratch[1][0], scratch[2][0], scratch[3])
    for s in range(seed_records[0].shape[0]):
        _seed(s, k_start, k_end, chunk, world, seed_records, setting_records, run_records,
              work)
"""
    )
    return _load("kernel", "\n".join(lines) + "\n", spec, radio_model)


def _last_line(code: types.CodeType) -> int:
    # the last line any of its instructions spans (a string literal's too), nested code's
    last = max((p[1] for p in code.co_positions() if p[1] is not None), default=0)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            last = max(last, _last_line(const))
    return max(last, code.co_firstlineno)


def _function_source(fn: Any) -> str:
    """The text of the top-level function ``fn``, as ``inspect.getsource`` gives it (tested):
    from its first decorator's line to the end of its block, read from the file's lines
    after its last instruction's (``inspect`` tokenises the block: 8 ms of every start for
    the engine's loop)."""
    code = fn.__code__
    lines = linecache.getlines(code.co_filename)
    start = code.co_firstlineno - 1
    end = _last_line(code)
    # lines up to the next one that starts a statement at the left margin (a closing bracket
    # there ends an expression, not the function)
    while end < len(lines) and (not lines[end].strip() or lines[end][0] in " \t#)]}"):
        end += 1
    while end > start + 1 and (not lines[end - 1].strip() or lines[end - 1][0] == "#"):
        end -= 1  # blank lines and comments after the block are not the function's
    return "".join(lines[start:end])


def loop_module(spec: Follower, general: bool, radio_model: str | None = None) -> types.ModuleType:
    """The engine's loop (``hotcold.sim.kernel.run_cycles``) for one follower, in the open
    field or in general: the template's text, its names resolved to the follower's step and
    ``GENERAL`` (and ``sample`` to a compiled radio model's stage, with ``radio_model``),
    compiled and cached on its own, so that every engine entry point that uses it (whatever
    the other followers of its block) reuses it."""
    from hotcold.sim import kernel

    template = _function_source(kernel.run_cycles)
    what = f"{spec.name}'s loop ({'general' if general else 'open field'})"
    radio_line = ""
    if radio_model is not None:
        what += f" with the radio model {radio_model}"
        radio_line = (
            "from hotcold.policies.codegen import radio_sample\n"
            f"sample = radio_sample({radio_model!r})\n"
        )
    text = (
        _HEADER.format(what=what, what_repr=repr(what))
        + "from hotcold.sim import kernel as _k\n\n"
        + "# the template's names (the stages it calls), then the ones bound here\n"
        + "globals().update({k: v for k, v in vars(_k).items() if not k.startswith('__')})\n"
        + f"follower_step = registered_step({spec.name!r})\n"
        + radio_line
        + f"GENERAL = {general}\n\n\n"
        + '@njit(cache=True, nogil=True, error_model="numpy")\n'
        + template
    )
    tag = "general" if general else "open"
    if radio_model is not None:
        tag += f"_{radio_model}"
    return _load(f"loop_{spec.name}_{tag}", text, spec, radio_model)


def loop_function(name: str, general: bool, radio_model: str | None = None) -> Any:
    """The compiled loop of the follower registered as ``name`` (:func:`loop_module`)."""
    return loop_module(get_follower(name), general, radio_model).run_cycles


def batch_module(spec: Follower) -> types.ModuleType:
    """The controller's ``step_batch`` for one follower (``hotcold.policies.core``)."""
    what = f"the controller's step for {spec.name}"
    text = (
        _HEADER.format(what=what, what_repr=repr(what))
        + "from hotcold.policies import core as _core\n\n"
        + f"_step = registered_step({spec.name!r})\n"
        + "_batch = njit(nogil=True, error_model='numpy')("
        + "bind(_core.decide_batch, __name__, follower_step=_step))\n\n\n"
        + '@njit(cache=True, nogil=True, error_model="numpy")\n'
        + f"def step_batch({_BATCH_ARGS}):\n"
        + f"    _batch({_BATCH_ARGS})\n"
    )
    return _load("batch", text, spec)
