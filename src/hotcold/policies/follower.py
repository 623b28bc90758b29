"""Followers as plug-ins: what a follower declares, the registry that holds them, and the
options every follower shares.

A follower (Hot-Cold, trilateration, the static control, a user's own) is one module that
declares everything about itself in one :class:`Follower`: its name, its own pydantic
options (a subclass of :class:`PolicyConfig`), the fields of its parameter and state
records, how its options are packed into the parameter record, its scratch-buffer size, its
relative cost, whether it needs the robot's pose, and its compiled ``step``. It registers
itself with :func:`register_follower`; the built-in followers do so through the
``hotcold.followers`` entry-point group of this package's metadata, exactly as a third-party
package would, and a user's script may call :func:`register_follower` directly (or name its
file in ``HOTCOLD_POLICY_MODULES`` / ``--policy-module``). The engine and the controller
build their records and their compiled dispatch from what is registered
(``hotcold.policies.codegen``) and name no follower.

The step's contract (docs/followers.md, "Writing a follower")::

    step(p, s, buf, reading, valid, x, y, heading, aux, turning)
        -> (move, heading, halted, window, indication)

``p``/``s``: the robot's parameter and state records (the follower's own fields after the
common ones below); ``buf``: its scratch row of ``buffer_size`` floats; ``reading`` [dBm]
and whether it is ``valid`` (a missing reading is a legal step); ``x``, ``y`` [m] and
``heading`` [rad]: the robot's pose as its odometry knows it (``x``/``y`` are NaN for a
follower that does not need a pose); ``aux``: a three-antenna robot's extra antennas
``[x1, y1, z1, x2, y2, z2]``; ``turning``: a rotation or avoidance manoeuvre is in progress.
It returns the decision tuple of ``hotcold.policies.decision``. The signal-loss rule
(``hotcold.policies.core``) is applied on top of every follower's decision. A step never
sees the truth (the true distance, the target's position).

This module imports neither numba nor a follower: the command line reads it to list the
followers.
"""

from __future__ import annotations

import difflib
import functools
import hashlib
import importlib
import importlib.util
import math
import os
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError
from pydantic._internal._model_construction import ModelMetaclass

from hotcold.errors import ConfigError, with_given
from hotcold.registry import SIGNAL_LOSS_RULES

__all__ = [
    "COMMON_PARAM_FIELDS",
    "COMMON_STATE_FIELDS",
    "ENTRY_POINT_GROUP",
    "MODULES_VARIABLE",
    "Follower",
    "PolicyConfig",
    "follower_names",
    "get_follower",
    "load_policy_module",
    "pack_policy",
    "params_dtype",
    "register_follower",
    "registered_followers",
    "state_dtype",
]

#: the entry-point group a package declares its followers in (``module:FOLLOWER``)
ENTRY_POINT_GROUP = "hotcold.followers"
#: files or modules of followers to load at start-up (``os.pathsep``-separated); child
#: processes (Dask's workers) inherit it, so a user's follower is known there too
MODULES_VARIABLE = "HOTCOLD_POLICY_MODULES"

SignalLossName = Literal[tuple(SIGNAL_LOSS_RULES)]  # type: ignore[valid-type]

#: parameter fields every follower's record starts with (packed by :func:`pack_policy`)
COMMON_PARAM_FIELDS = [
    ("halt_dbm", np.float64),  # halt threshold [dBm]
    ("loss_rule", np.int64),  # SIGNAL_LOSS_RULES code
    ("loss_cycles", np.int64),  # consecutive missing readings that make a lost signal
]
#: state fields every follower's record starts with
COMMON_STATE_FIELDS = [
    ("started", np.int64),  # 1 once a reading has been seen
    ("halted", np.int64),  # halted at the last reading
    ("missing", np.int64),  # consecutive missing readings up to now
    # the follower's own random stream (hotcold.rng.STREAM_POLICY of the run's seed; set by
    # the engine and by Controller.reset) and the draws taken from it so far
    ("rng_key", np.uint64),
    ("rng_counter", np.int64),
]


class _Dispatching(ModelMetaclass):
    """``PolicyConfig(name=…, **options)`` builds the named follower's options."""

    def __call__(cls, *args: Any, **kwargs: Any) -> Any:
        if cls is PolicyConfig and not args:
            return get_follower(kwargs.get("name", "hotcold")).options(**kwargs)
        return super().__call__(*args, **kwargs)


class PolicyConfig(BaseModel, metaclass=_Dispatching):
    """The options of a follower: those every follower shares, here, and each follower's
    own in its subclass. ``PolicyConfig(name="gradient", window=16)`` (or
    :meth:`PolicyConfig.parse`) builds the named follower's options; without a name, Hot-Cold's
    (its defaults are the paper's values)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str = Field(
        "hotcold",
        description="the follower (hotcold policies list)",
        json_schema_extra={"option": "policy"},
    )
    halt_distance_m: float = Field(
        3.0,
        gt=0,
        le=1e4,
        allow_inf_nan=False,
        description="halt distance",
        json_schema_extra={"option": "halt-distance", "unit": "m"},
    )
    halt_dbm: float | None = Field(
        None,
        ge=-200,
        le=50,
        allow_inf_nan=False,
        description="halt threshold given directly [dBm]; overrides halt_distance_m",
    )
    on_signal_loss: SignalLossName = Field(
        "stop",
        description="after signal_loss_cycles missing readings in a row: carry on "
        "(continue), stand until a reading arrives (stop), or turn back 180° (reverse; "
        "again after every further run)",
        json_schema_extra={"option": "on-signal-loss"},
    )
    signal_loss_cycles: int = Field(
        1, ge=1, le=100_000, description="consecutive missing readings that make a lost signal"
    )

    @classmethod
    def parse(cls, data: Any) -> PolicyConfig:
        """The options in ``data`` (a mapping with a ``name``, or options already built),
        validated by the named follower's own model; :class:`ConfigError` names every bad
        key (with a suggestion for a misspelt one)."""
        if isinstance(data, PolicyConfig):
            return data
        if not isinstance(data, dict):
            raise ConfigError(f"policy: expected a mapping of options, got {data!r}")
        spec = get_follower(data.get("name", "hotcold"))
        try:
            return spec.options.model_validate(data)
        except ValidationError as exc:
            raise ConfigError(explain_options(exc, spec.options, "policy")) from None

    def halt_threshold_dbm(self, link: Any) -> float:
        """The halt threshold in dBm: given directly, or the RSS at the halt distance."""
        if self.halt_dbm is not None:
            return float(self.halt_dbm)
        return link.halt_threshold_dbm(self.halt_distance_m)

    def halt_distance(self, link: Any) -> float:
        """The halt distance in metres: ``halt_distance_m``, or where the mean RSS equals
        ``halt_dbm`` when that is given."""
        if self.halt_dbm is not None:
            return float(link.distance_m(self.halt_dbm))
        return float(self.halt_distance_m)

    def spec(self) -> Follower:
        """The registered follower these options belong to."""
        return get_follower(self.name)

    def buffer_size(self) -> int:
        """Scratch floats the follower needs per robot."""
        return max(1, int(self.spec().buffer_size(self)))

    @property
    def needs_pose(self) -> bool:
        """Whether the follower's decisions use the robot's own position (odometry)."""
        return self.spec().needs_pose

    @property
    def antennas(self) -> int:
        """Readings the radio delivers per broadcast (1, or 3 for a three-antenna robot)."""
        return self.antenna_layout()[0]

    def antenna_layout(self) -> tuple[int, float]:
        """Readings per broadcast and the distance between the antennas [m] (unused with
        one antenna)."""
        count, spacing = self.spec().antennas(self)
        return int(count), float(spacing)

    def cost(self) -> float:
        """Compute per robot-cycle relative to Hot-Cold's (the engine sizes its segments by
        it, so that Ctrl-C is honoured as quickly whatever the follower)."""
        return float(self.spec().cost(self))


def _one(_opts: Any) -> int:
    return 1


def _single_antenna(_opts: Any) -> tuple[int, float]:
    return (1, 1.0)


def _no_window_value(_opts, _state, _buf, _window) -> float:
    return math.nan


@dataclass(frozen=True)
class Follower:
    """Everything the engine and the controller need to know of one follower.

    ``name``: what ``PolicyConfig.name`` says; ``options``: its pydantic options, a
    subclass of :class:`PolicyConfig` whose ``name`` is ``Literal[name]``; ``step``: its
    compiled step (the contract in the module docstring), a numba dispatcher compiled
    without ``cache=True`` (the generated entry points that call it are cached, keyed by
    every source they use); ``param_fields``/``state_fields``: its own record fields
    (numpy dtype descriptions; names need only be unique within the follower);
    ``pack(options, link, record)``: fills its own fields of a parameter record (shape
    ``()``) for the link budget ``link`` (``hotcold.radio.LinkBudget``); ``buffer_size``:
    scratch floats per robot; ``cost``: compute per robot-cycle relative to Hot-Cold's;
    ``needs_pose``: its decisions use the robot's position; ``antennas``: ``(readings per
    broadcast, spacing [m])``; ``window_value(options, state, buf, window)``: the value of
    the samples window a reading completed (NaN when the follower has none);
    ``summary``: one line for ``hotcold policies list``.
    """

    name: str
    options: type[PolicyConfig]
    step: Any
    param_fields: list = field(default_factory=list)
    state_fields: list = field(default_factory=list)
    pack: Callable[[Any, Any, np.ndarray], None] | None = None
    buffer_size: Callable[[Any], int] = _one
    cost: Callable[[Any], float] = _one
    needs_pose: bool = False
    antennas: Callable[[Any], tuple[int, float]] = _single_antenna
    window_value: Callable[..., float] = _no_window_value
    summary: str = ""

    def params_dtype(self) -> np.dtype:
        return params_dtype(self)

    def state_dtype(self) -> np.dtype:
        return state_dtype(self)


_REGISTRY: dict[str, Follower] = {}
_LOCK = threading.RLock()
_LOADED_MODULES: set[str] = set()


def register_follower(spec: Follower, *, replace: bool = False) -> Follower:
    """Make ``spec`` known by its name; returns it. A name already registered by another
    spec is refused unless ``replace`` (the same spec again is a no-op)."""
    if not isinstance(spec, Follower):
        raise ConfigError(f"register_follower: expected a Follower, got {spec!r}")
    name = spec.name
    if not name.isidentifier() or name != name.lower():
        raise ConfigError(
            f"follower name {name!r}: use a lower-case Python identifier (letters, digits, _)"
        )
    opts = spec.options
    if not (isinstance(opts, type) and issubclass(opts, PolicyConfig)) or opts is PolicyConfig:
        raise ConfigError(f"follower {name!r}: options must be a subclass of PolicyConfig")
    default_name = opts.model_fields["name"].default
    if default_name != name:
        raise ConfigError(
            f"follower {name!r}: its options' name field must default to {name!r} "
            f"(name: Literal[{name!r}] = {name!r}), not {default_name!r}"
        )
    if not callable(spec.step):
        raise ConfigError(f"follower {name!r}: step must be a compiled (numba) function")
    seen = {n for n, *_ in COMMON_PARAM_FIELDS}
    for n, *_ in spec.param_fields:
        if n in seen:
            raise ConfigError(f"follower {name!r}: parameter field {n!r} is declared twice")
        seen.add(n)
    seen = {n for n, *_ in COMMON_STATE_FIELDS}
    for n, *_ in spec.state_fields:
        if n in seen:
            raise ConfigError(f"follower {name!r}: state field {n!r} is declared twice")
        seen.add(n)
    with _LOCK:
        old = _REGISTRY.get(name)
        if old is not None and old is not spec and not replace:
            raise ConfigError(
                f"follower {name!r} is already registered (by {old.options.__module__}); "
                "pass replace=True to replace it"
            )
        _REGISTRY[name] = spec
    return spec


@functools.cache
def _entry_points() -> dict[str, metadata.EntryPoint]:
    # read once a process: each reading scans every installed distribution's metadata
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def _load_environment_modules() -> None:
    for item in os.environ.get(MODULES_VARIABLE, "").split(os.pathsep):
        if item and item not in _LOADED_MODULES:
            load_policy_module(item, export=False)


def follower_names() -> list[str]:
    """Every follower that can be used: the registered ones and those the installed
    packages declare (without importing them), sorted, Hot-Cold first."""
    _load_environment_modules()
    names = set(_REGISTRY) | set(_entry_points())
    return sorted(names, key=lambda n: (n != "hotcold", n))


def get_follower(name: Any) -> Follower:
    """The follower registered as ``name`` (loading its entry point on first use)."""
    if isinstance(name, str) and name in _REGISTRY:
        return _REGISTRY[name]
    _load_environment_modules()
    with _LOCK:
        if isinstance(name, str) and name in _REGISTRY:
            return _REGISTRY[name]
        eps = _entry_points()
        if isinstance(name, str) and name in eps:
            spec = eps[name].load()
            register_follower(spec)
            return _REGISTRY[name]
    known = sorted(set(_REGISTRY) | set(eps))
    if not known:
        raise ConfigError(
            "no follower is registered: hotcold's package metadata is missing "
            "(install it, e.g. pip install -e .)"
        )
    close = difflib.get_close_matches(str(name), known, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise ConfigError(f"policy.name: unknown follower {name!r}{hint} (known: {', '.join(known)})")


def registered_followers() -> dict[str, Follower]:
    """Every follower that can be used, loaded, by name (Hot-Cold first)."""
    return {n: get_follower(n) for n in follower_names()}


def load_policy_module(path_or_module: str | os.PathLike, *, export: bool = True) -> list[str]:
    """Import a follower's module, a ``.py`` file or a dotted module name, which registers
    its followers; returns the names it added. With ``export`` the module is also named in
    ``$HOTCOLD_POLICY_MODULES``, so that child processes (a sweep's workers) load it too."""
    text = os.fspath(path_or_module)
    before = set(_REGISTRY)
    p = Path(text)
    if text.endswith(".py") or p.exists():
        if not p.is_file():
            raise ConfigError(f"policy module {text}: no such file")
        key = str(p.resolve())
        if key not in _LOADED_MODULES:
            # a name fixed by the path: a worker that loads the same file unpickles the
            # follower's options by it
            modname = "hotcold_user_follower_" + hashlib.sha256(key.encode()).hexdigest()[:12]
            spec = importlib.util.spec_from_file_location(modname, key)
            if spec is None or spec.loader is None:
                raise ConfigError(f"policy module {text}: not a Python file")
            module = importlib.util.module_from_spec(spec)
            sys.modules[modname] = module
            _LOADED_MODULES.add(key)
            try:
                spec.loader.exec_module(module)
            except ConfigError:
                raise
            except Exception as exc:
                _LOADED_MODULES.discard(key)
                sys.modules.pop(modname, None)
                raise ConfigError(f"policy module {text}: {type(exc).__name__}: {exc}") from exc
    else:
        key = text
        if key not in _LOADED_MODULES:
            try:
                importlib.import_module(text)
            except ImportError as exc:
                raise ConfigError(f"policy module {text}: cannot import it ({exc})") from exc
            _LOADED_MODULES.add(key)
    if export:
        items = [i for i in os.environ.get(MODULES_VARIABLE, "").split(os.pathsep) if i]
        if key not in items:
            os.environ[MODULES_VARIABLE] = os.pathsep.join([*items, key])
    return sorted(set(_REGISTRY) - before)


def params_dtype(spec: Follower) -> np.dtype:
    """The parameter record of a follower: the common fields, then its own."""
    return np.dtype(COMMON_PARAM_FIELDS + list(spec.param_fields))


def state_dtype(spec: Follower) -> np.dtype:
    """The state record of a follower: the common fields, then its own."""
    return np.dtype(COMMON_STATE_FIELDS + list(spec.state_fields))


def pack_policy(cfg: PolicyConfig, link: Any) -> np.ndarray:
    """The parameter record (its follower's ``params_dtype``, shape ``()``) of ``cfg`` for
    the link budget ``link``."""
    spec = cfg.spec()
    p = np.zeros((), dtype=params_dtype(spec))
    p["halt_dbm"] = cfg.halt_threshold_dbm(link)
    p["loss_rule"] = SIGNAL_LOSS_RULES[cfg.on_signal_loss]
    p["loss_cycles"] = cfg.signal_loss_cycles
    if spec.pack is not None:
        spec.pack(cfg, link, p)
    return p


def explain_options(exc: ValidationError, model: type[BaseModel], prefix: str) -> str:
    """One line naming every invalid option of ``model`` (``prefix.key: what``), with a
    suggestion for an unknown key."""
    lines = []
    for err in exc.errors():
        loc = ".".join([prefix, *(str(p) for p in err["loc"])]) if err["loc"] else prefix
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            close = difflib.get_close_matches(str(err["loc"][-1]), list(model.model_fields), n=1)
            name = model.model_fields["name"].default
            msg = f"not an option of follower {name!r}" + (
                f"; did you mean {close[0]!r}?" if close else ""
            )
        elif err["type"] == "literal_error" and err["loc"] == ("name",):
            msg = "the options given belong to another follower"
        else:
            msg = with_given(msg, err)
        lines.append(f"{loc}: {msg}")
    return "; ".join(lines)
