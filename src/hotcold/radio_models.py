"""The radio models: named log-distance link budgets, registered in one place.

A radio model is a :class:`RadioModel`: its name (what ``RadioConfig.model`` and the command
line's ``--radio-model`` say), one line of description, and its link-budget function
``link(cfg, tx_power_dbm, tx_gain_dbi, frequency_hz) -> (intercept_dbm, slope_db)``, which
gives, for the receiver and propagation of ``cfg`` (a ``hotcold.radio.RadioConfig``) and a
transmitter of that power, antenna gain and frequency (the link's own or a Wi-Fi
interferer's), the two numbers of ::

    RSS(d) = intercept_dbm - slope_db · log10(d)        [dBm, d in m]

``RadioConfig.model``'s choices, the command line's choices and
``LinkBudget.of_transmitter`` all read :data:`RADIO_MODELS`; a model registered with
:func:`register_radio_model` (a user's script may do so) is usable by name everywhere.

What a registered model can be: a log-distance link budget. The compiled radio stage
(``hotcold.radio.sample``) evaluates ``intercept - slope·log10(d)`` from the per-run record
``RADIO_DTYPE`` (its ``intercept_dbm`` and ``slope_db``), and the range-based followers invert
it (``hotcold.radio.rss_distance``); a model is therefore any rule that turns the
configuration into that intercept and slope, evaluated once per run, in Python. A model that
is not log-distance (a two-ray ground reflection, a breakpoint model with two slopes, a
measured RSS-distance table) would need a compiled mean-RSS function of its own and its
inverse, the parameters it needs in the radio record, and a dispatch on the model in
``sample`` and in the followers' inverse link budget; none of that exists today.

This module imports neither numba nor numpy: the command line reads it to build its help.
"""

from __future__ import annotations

import difflib
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from hotcold.errors import ConfigError

__all__ = [
    "RADIO_MODELS",
    "SPEED_OF_LIGHT",
    "RadioModel",
    "check_radio_model",
    "get_radio_model",
    "radio_model_names",
    "register_radio_model",
    "unregister_radio_model",
]

SPEED_OF_LIGHT = 299_792_458.0  # [m/s]

#: ``link(cfg, tx_power_dbm, tx_gain_dbi, frequency_hz) -> (intercept_dbm, slope_db)``
LinkFunction = Callable[[Any, float, float, float], tuple[float, float]]


@dataclass(frozen=True)
class RadioModel:
    """A named log-distance link budget (the module docstring says what ``link`` gives)."""

    name: str
    description: str
    link: LinkFunction


_MODELS: dict[str, RadioModel] = {}
_LOCK = threading.Lock()
#: the registered models by name, in registration order (a live, read-only view)
RADIO_MODELS = MappingProxyType(_MODELS)


def register_radio_model(model: RadioModel, *, replace: bool = False) -> RadioModel:
    """Make ``model`` usable by its name; returns it. A name already registered by another
    model is refused unless ``replace`` (the same model again is a no-op)."""
    if not isinstance(model, RadioModel):
        raise ConfigError(f"register_radio_model: expected a RadioModel, got {model!r}")
    if not model.name.isidentifier() or model.name != model.name.lower():
        raise ConfigError(
            f"radio model name {model.name!r}: use a lower-case Python identifier "
            "(letters, digits, _)"
        )
    if not callable(model.link):
        raise ConfigError(f"radio model {model.name!r}: link must be a function")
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
    if name in ("paper", "reference"):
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


def _paper(cfg: Any, tx_power_dbm: float, tx_gain_dbi: float, frequency_hz: float):
    """The paper's equation (eq. 2), Friis reference at 1 m::

    PL(d) = 10·n·log10(d) + 20·log10(f) + 20·log10(4π/c)          [dB]
    RSS(d) = P_tx + G_tx + G_rx - PL(d)                           [dBm]
    """
    n = cfg.path_loss_exponent
    gains = tx_power_dbm + tx_gain_dbi + cfg.rx_gain_dbi
    log_f = math.log10(frequency_hz)
    # eq. 2 at d = 1 m: PL(1) = 20·log10(f) + 20·log10(4π/c)
    pl_1m = 20.0 * log_f + 20.0 * math.log10(4.0 * math.pi / SPEED_OF_LIGHT)
    return gains - pl_1m, 10.0 * n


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
