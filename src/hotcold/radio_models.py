"""The radio models: named link budgets, registered in one place.

A radio model is a :class:`RadioModel`: its name (what ``RadioConfig.model`` and the command
line's ``--radio-model`` say), one line of description, and its link-budget function
``link(cfg, tx_power_dbm, tx_gain_dbi, frequency_hz) -> (intercept_dbm, slope_db)``, which
gives, for the receiver and propagation of ``cfg`` (a ``hotcold.radio.RadioConfig``) and a
transmitter of that power, antenna gain and frequency (the link's own or a Wi-Fi
interferer's), the two numbers of the log-distance line ::

    RSS(d) = intercept_dbm - slope_db · log10(d)        [dBm, d in m]

A *log-distance* model (``paper``, ``reference``) is that line and nothing else: the compiled
radio stage (``hotcold.radio.sample``) evaluates it from the per-run record ``RADIO_DTYPE``
(its ``intercept_dbm`` and ``slope_db``), and ``hotcold.radio.rss_distance`` inverts it.

A *compiled* model (one that is not log-distance: ``dual_slope`` below, a two-ray ground
reflection, a measured table) declares, besides ``link``:

* ``mean_rss(params, d) -> dBm``: its mean RSS, a numba ``@njit`` function of the float64
  parameter vector ``params`` (the record's ``model_params``, ``MAX_MODEL_PARAMS`` long) and
  the distance ``d`` [m] (at least ``MIN_DISTANCE_M``: the stage clamps it);
* ``distance(params, rss) -> m``: its inverse (``@njit``), so that
  ``distance(params, mean_rss(params, d)) == d`` up to rounding (the mean RSS must decrease
  with distance where the inverse is used);
* ``pack(cfg, tx_power_dbm, tx_gain_dbi, frequency_hz) -> sequence of floats``: the
  ``n_params`` values it reads from ``params`` (finite; the rest of the vector is zero),
  evaluated once per radio configuration in Python, for the link's own transmitter.

``mean_rss`` and ``distance`` may be given as the functions or as ``"module:attribute"``
strings, imported on first use (so that this module, and the command line's help, need no
numba: the built-in ``dual_slope`` does so). The engine compiles a model's ``mean_rss`` into
the radio stage of the blocks that use it, and only those (``hotcold.policies.codegen``):
blocks of log-distance models run the kernel they always have. The Python side reads the
model too: ``LinkBudget.rss_dbm``/``distance_m``, and so the range (where the mean RSS equals
the sensitivity) and the halt threshold (the mean RSS at the halt distance).

A compiled model's ``link`` is then *the log-distance approximation followers invert*:
followers that assume a link budget (trilateration, adaptive Hot-Cold, the particle filter)
pack its intercept and slope into their own parameters and invert that line, so under a
compiled model they run with a deliberate model mismatch; Wi-Fi interferers
(``hotcold.interference``) take their power at the robot from that line as well.

``RadioConfig.model``'s choices, the command line's choices and
``LinkBudget.of_transmitter`` all read :data:`RADIO_MODELS`; a model registered with
:func:`register_radio_model` (a user's script may do so) is usable by name everywhere (the
Gymnasium environment takes log-distance models only).

This module imports neither numba nor numpy: the command line reads it to build its help.
"""

from __future__ import annotations

import difflib
import importlib
import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from hotcold.errors import ConfigError

__all__ = [
    "MAX_MODEL_PARAMS",
    "RADIO_MODELS",
    "SPEED_OF_LIGHT",
    "RadioModel",
    "check_radio_model",
    "dual_slope_model",
    "get_radio_model",
    "radio_model_names",
    "register_radio_model",
    "unregister_radio_model",
]

SPEED_OF_LIGHT = 299_792_458.0  # [m/s]
#: the length of a radio record's ``model_params`` (a compiled model's ``n_params`` at most)
MAX_MODEL_PARAMS = 8

#: ``link(cfg, tx_power_dbm, tx_gain_dbi, frequency_hz) -> (intercept_dbm, slope_db)``
LinkFunction = Callable[[Any, float, float, float], tuple[float, float]]
#: ``pack(cfg, tx_power_dbm, tx_gain_dbi, frequency_hz) -> n_params floats``
PackFunction = Callable[[Any, float, float, float], Sequence[float]]


def _is_compiled(fn: Any) -> bool:
    # a numba dispatcher (told without importing numba): its Python function and a compiler
    return callable(fn) and callable(getattr(fn, "py_func", None)) and hasattr(fn, "compile")


@dataclass(frozen=True)
class RadioModel:
    """A named radio model (the module docstring gives the contract): a log-distance link
    budget (``link`` alone), or a compiled model (``mean_rss``, ``distance``, ``pack`` and
    ``n_params`` as well; ``link`` is then the log-distance approximation followers invert)."""

    name: str
    description: str
    link: LinkFunction
    mean_rss: Any = None  # @njit (params, d) -> dBm, or "module:attribute"
    distance: Any = None  # @njit (params, rss) -> m, or "module:attribute"
    pack: PackFunction | None = None
    n_params: int = 0

    @property
    def compiled(self) -> bool:
        """Whether the model has a compiled mean RSS of its own (it is not log-distance)."""
        return self.mean_rss is not None

    def kernels(self) -> tuple[Any, Any]:
        """The compiled ``(mean_rss, distance)`` of a compiled model (imported on first use
        when given as ``"module:attribute"``); :class:`ConfigError` for a log-distance model or
        functions that are not compiled."""
        if not self.compiled:
            raise ConfigError(f"radio model {self.name!r} is log-distance: it has no kernels")
        return (
            _resolve(self.name, "mean_rss", self.mean_rss),
            _resolve(self.name, "distance", self.distance),
        )

    def params(self, cfg: Any, tx_power_dbm: float, tx_gain_dbi: float, frequency_hz: float):
        """``pack``'s values for this transmitter, checked: ``n_params`` finite floats."""
        assert self.pack is not None
        try:
            values = [float(v) for v in self.pack(cfg, tx_power_dbm, tx_gain_dbi, frequency_hz)]
        except (TypeError, ValueError) as exc:
            raise ConfigError(
                f"radio model {self.name!r}: pack must return a sequence of floats ({exc})"
            ) from None
        if len(values) != self.n_params:
            raise ConfigError(
                f"radio model {self.name!r}: pack returned {len(values)} parameters, "
                f"n_params says {self.n_params}"
            )
        bad = [i for i, v in enumerate(values) if not math.isfinite(v)]
        if bad:
            raise ConfigError(
                f"radio model {self.name!r}: pack returned non-finite parameters at "
                f"{bad} ({values})"
            )
        return tuple(values)


def _resolve(name: str, what: str, ref: Any) -> Any:
    fn = ref
    if isinstance(ref, str):
        module, _, attr = ref.partition(":")
        try:
            fn = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as exc:
            raise ConfigError(f"radio model {name!r}: {what} {ref!r} not found ({exc})") from None
    if not _is_compiled(fn):
        raise ConfigError(
            f"radio model {name!r}: {what} must be a numba @njit function, got {fn!r}"
        )
    return fn


def _check(model: RadioModel) -> None:
    name = model.name
    if not callable(model.link):
        raise ConfigError(f"radio model {name!r}: link must be a function")
    given = [model.mean_rss is not None, model.distance is not None, model.pack is not None]
    if not any(given):
        if model.n_params:
            raise ConfigError(f"radio model {name!r}: n_params without mean_rss/distance/pack")
        return
    if not all(given):
        missing = [w for w, g in zip(("mean_rss", "distance", "pack"), given, strict=True) if not g]
        raise ConfigError(
            f"radio model {name!r}: a compiled model needs mean_rss, distance and pack "
            f"(missing: {', '.join(missing)})"
        )
    for what in ("mean_rss", "distance"):
        ref = getattr(model, what)
        if isinstance(ref, str):
            if ref.count(":") != 1 or not all(ref.split(":")):
                raise ConfigError(
                    f"radio model {name!r}: {what} {ref!r}: expected 'module:attribute'"
                )
        else:
            _resolve(name, what, ref)
    if not callable(model.pack):
        raise ConfigError(f"radio model {name!r}: pack must be a function")
    n = model.n_params
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_MODEL_PARAMS:
        raise ConfigError(
            f"radio model {name!r}: n_params must be an integer in [1, {MAX_MODEL_PARAMS}], "
            f"got {n!r}"
        )


_BUILT_IN = ("paper", "reference", "dual_slope")
_MODELS: dict[str, RadioModel] = {}
_LOCK = threading.Lock()
#: the registered models by name, in registration order (a live, read-only view)
RADIO_MODELS = MappingProxyType(_MODELS)


def register_radio_model(model: RadioModel, *, replace: bool = False) -> RadioModel:
    """Make ``model`` usable by its name; returns it. A name already registered by another
    model is refused unless ``replace`` (the same model again is a no-op); so is a model
    that breaks the contract (the module docstring), with what is wrong."""
    if not isinstance(model, RadioModel):
        raise ConfigError(f"register_radio_model: expected a RadioModel, got {model!r}")
    if not model.name.isidentifier() or model.name != model.name.lower():
        raise ConfigError(
            f"radio model name {model.name!r}: use a lower-case Python identifier "
            "(letters, digits, _)"
        )
    _check(model)
    with _LOCK:
        old = _MODELS.get(model.name)
        if old is not None and old is not model and not replace:
            raise ConfigError(
                f"radio model {model.name!r} is already registered; pass replace=True to replace it"
            )
        _MODELS[model.name] = model
    return model


def unregister_radio_model(name: str) -> None:
    """Forget the model registered as ``name`` (a test's, a script's); a built-in one stays."""
    if name in _BUILT_IN:
        raise ConfigError(f"radio model {name!r} is built in and stays registered")
    with _LOCK:
        _MODELS.pop(name, None)


def radio_model_names() -> list[str]:
    """The registered models' names, in registration order (the built-in ones first)."""
    return list(_MODELS)


def check_radio_model(name: Any) -> str:
    """``name`` if a model is registered under it; otherwise a ``ValueError`` that lists the
    models (with a suggestion for a misspelt one)."""
    if isinstance(name, str) and name in _MODELS:
        return name
    close = difflib.get_close_matches(str(name), list(_MODELS), n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise ValueError(f"unknown radio model {name!r}{hint} (registered: {', '.join(_MODELS)})")


def get_radio_model(name: str) -> RadioModel:
    """The model registered as ``name`` (:class:`ConfigError` naming the known ones)."""
    try:
        return _MODELS[check_radio_model(name)]
    except ValueError as exc:
        raise ConfigError(f"radio.model: {exc}") from None


def _friis_1m(cfg: Any, tx_power_dbm: float, tx_gain_dbi: float, frequency_hz: float) -> float:
    # the paper's eq. 2 at d = 1 m: gains - 20·log10(f) - 20·log10(4π/c)
    gains = tx_power_dbm + tx_gain_dbi + cfg.rx_gain_dbi
    pl_1m = 20.0 * math.log10(frequency_hz) + 20.0 * math.log10(4.0 * math.pi / SPEED_OF_LIGHT)
    return gains - pl_1m


def _paper(cfg: Any, tx_power_dbm: float, tx_gain_dbi: float, frequency_hz: float):
    """The paper's equation (eq. 2), Friis reference at 1 m::

    PL(d) = 10·n·log10(d) + 20·log10(f) + 20·log10(4π/c)          [dB]
    RSS(d) = P_tx + G_tx + G_rx - PL(d)                           [dBm]
    """
    return _friis_1m(cfg, tx_power_dbm, tx_gain_dbi, frequency_hz), 10.0 * cfg.path_loss_exponent


def _reference(cfg: Any, tx_power_dbm: float, tx_gain_dbi: float, frequency_hz: float):
    """The link budget of the authors' published simulator (REFERENCE-SIM.md), where the
    frequency term is weighted by n/2 as well::

    RSS(d) = P_tx - (n/2)·20·log10(d) - (n/2)·20·log10(f) + (n/2)·147.55 + G_tx + G_rx
    """
    n = cfg.path_loss_exponent
    gains = tx_power_dbm + tx_gain_dbi + cfg.rx_gain_dbi
    log_f = math.log10(frequency_hz)
    return gains - (n / 2.0) * 20.0 * log_f + (n / 2.0) * 147.55, 10.0 * n


register_radio_model(
    RadioModel("paper", "the paper's equation (eq. 2, Friis reference at 1 m)", _paper)
)
register_radio_model(
    RadioModel(
        "reference",
        "the published simulator's link budget (its frequency term weighted by n/2)",
        _reference,
    )
)


def dual_slope_model(
    name: str, description: str, *, breakpoint_m: float = 5.0, near_exponent: float = 2.0
) -> RadioModel:
    """A dual-slope (breakpoint) model: path-loss exponent ``near_exponent`` from the Friis
    reference at 1 m up to ``breakpoint_m``, the configuration's ``path_loss_exponent`` n
    beyond it (continuous at the breakpoint d_b)::

        RSS(d) = A - 10·n1·log10(d)                                 d <= d_b
        RSS(d) = A - 10·n1·log10(d_b) - 10·n·log10(d / d_b)         d >  d_b
        A = P_tx + G_tx + G_rx - 20·log10(f) - 20·log10(4π/c)        [dBm at 1 m]

    This is the form of the IEEE 802.11 TGn indoor channel models (V. Erceg et al.,
    "TGn Channel Models", IEEE 802.11-03/940r4, 2004: free space, n1 = 2, up to
    d_BP = 5 m in models B and C, 10 m in D, 20 m in E, 30 m in F, then slope 3.5) and of
    the two-slope microcell model of J. Feuerstein et al., "Path loss, delay spread, and
    outage models as functions of antenna height for microcellular system design", IEEE
    Trans. Veh. Technol. 43(3), 1994. Its parameters ``(A, 10·n1, d_b, 10·n)`` are compiled
    by ``hotcold.radio_kernels.dual_slope_rss`` and inverted by ``dual_slope_distance``.

    Its ``link`` (the log-distance approximation followers invert, and the interferers'
    path loss) is the far segment extended to 1 m: exact beyond the breakpoint, too low
    inside it.
    """
    if not (math.isfinite(breakpoint_m) and breakpoint_m > 0):
        raise ConfigError(f"dual_slope_model: breakpoint_m must be > 0, got {breakpoint_m!r}")
    if not (math.isfinite(near_exponent) and near_exponent > 0):
        raise ConfigError(f"dual_slope_model: near_exponent must be > 0, got {near_exponent!r}")
    log_b = math.log10(breakpoint_m)

    def pack(cfg: Any, tx_power_dbm: float, tx_gain_dbi: float, frequency_hz: float):
        a = _friis_1m(cfg, tx_power_dbm, tx_gain_dbi, frequency_hz)
        return (a, 10.0 * near_exponent, breakpoint_m, 10.0 * cfg.path_loss_exponent)

    def link(cfg: Any, tx_power_dbm: float, tx_gain_dbi: float, frequency_hz: float):
        a, near, _, far = pack(cfg, tx_power_dbm, tx_gain_dbi, frequency_hz)
        return a - near * log_b + far * log_b, far

    return RadioModel(
        name,
        description,
        link,
        mean_rss="hotcold.radio_kernels:dual_slope_rss",
        distance="hotcold.radio_kernels:dual_slope_distance",
        pack=pack,
        n_params=4,
    )


register_radio_model(
    dual_slope_model(
        "dual_slope",
        "dual-slope (breakpoint) model: free space to 5 m, then the path-loss exponent "
        "(IEEE 802.11 TGn form)",
    )
)
