"""The configuration's fields as the command line and the studies name them: one table,
read from the pydantic fields themselves.

A field of the configuration (``SimConfig`` and its sections, the options every follower
shares, Hot-Cold's own) that the command line sets declares its option's name in its
metadata, ``json_schema_extra={"option": "sigma"}``, and its unit the same way
(``"unit": "dB"``). Everything else an option shows or checks comes from the field: its
description, its default, its bounds (``ge``/``gt``/``le``/``lt``) and its choices (a
``Literal``, or a registry read through a callable in the field's metadata, such as the
radio models'). :func:`field_table` collects them; the commands build their options from it
(``hotcold.cli.field_options``), the sweep grid's and ``tune``'s axes are entries of it, and an
error about a configuration key names the option that set it through it.

Any other model whose fields declare their options the same way has its own table,
``field_table(Model)`` (the section-4 analyses' parameters, ``hotcold.analysis.params``); a
field may also declare a ``"note"`` that its option's help adds after the range. A list
field's option takes the field's item type and bounds, each value checked.
:func:`field_errors` turns a model's ``ValidationError`` into messages per field, so that the
Python caller and the command line each name the fields in their own words (``phi_min``,
``--phi-min``); :func:`fields_error` is the error a model validator raises about several.

This module imports no numba: the command line reads it to build its help.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from types import UnionType
from typing import Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo
from pydantic_core import PydanticCustomError
from pydantic_core.core_schema import ErrorType

from hotcold.errors import with_given

__all__ = [
    "ChoicesFrom",
    "FieldOption",
    "field_at",
    "field_errors",
    "field_table",
    "fields_error",
    "format_number",
    "option_of_key",
    "unit_of",
]


def format_number(v: float) -> str:
    """A bound as a user reads it: ``0``, ``2.5``, ``1e6``."""
    v = float(v)
    if v.is_integer() and abs(v) < 1e5:
        return str(int(v))
    text = f"{v:g}"
    return text.replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")


def _extra(info: FieldInfo) -> dict[str, Any]:
    extra = info.json_schema_extra
    return extra if isinstance(extra, dict) else {}


def unit_of(info: FieldInfo) -> str | None:
    """The unit a field declares in its metadata (``json_schema_extra={"unit": "dB"}``)."""
    return _extra(info).get("unit")


def _plain(ann: Any) -> Any:
    """``T`` of ``T | None`` and of ``Annotated[T, ...]``."""
    while True:
        if hasattr(ann, "__metadata__"):  # Annotated[T, ...]
            ann = get_args(ann)[0]
        elif get_origin(ann) in (Union, UnionType):
            rest = [a for a in get_args(ann) if a is not type(None)]
            if len(rest) != 1:
                return ann
            ann = rest[0]
        else:
            return ann


@dataclass(frozen=True)
class ChoicesFrom:
    """Field metadata: the field's values are the names ``names()`` gives when asked (a
    registry's, such as the radio models'), checked by the field's own validator."""

    names: Callable[[], Iterable[str]]


@dataclass(frozen=True)
class FieldOption:
    """One configuration field that the command line sets."""

    option: str  # the option's name without the dashes: "sigma" for --sigma
    path: tuple[str, ...]  # where the field is: ("radio", "sigma_db")
    info: FieldInfo

    @property
    def flag(self) -> str:
        return "--" + self.option

    @property
    def key(self) -> str:
        """The dotted configuration key (``radio.sigma_db``)."""
        return ".".join(self.path)

    @property
    def unit(self) -> str | None:
        return unit_of(self.info)

    @property
    def description(self) -> str:
        return self.info.description or self.path[-1].replace("_", " ")

    @property
    def default(self) -> Any:
        return self.info.default

    @property
    def note(self) -> str | None:
        """What the option's help says after the range (``json_schema_extra={"note": ...}``):
        a rule of the model's validators, say."""
        return _extra(self.info).get("note")

    @property
    def is_list(self) -> bool:
        """Whether the field is a list (or tuple) of values, each with the item's bounds."""
        return get_origin(_plain(self.info.annotation)) in (list, tuple)

    @functools.cached_property
    def _value(self) -> FieldInfo:
        """The field's own type and constraints, or its items' for a list field."""
        if self.is_list:
            return FieldInfo.from_annotation(get_args(_plain(self.info.annotation))[0])
        return self.info

    @property
    def kind(self) -> type:
        """``int``, ``float``, ``bool`` or ``str`` (a choice); a list field's items'."""
        ann = _plain(self._value.annotation)
        if get_origin(ann) is Literal or self.choices() is not None:
            return str
        return ann if ann in (int, float, bool) else str

    def choices(self) -> list[str] | None:
        """The values the field accepts, when it is a choice: a ``Literal``'s, or those a
        callable in its metadata gives (a registry's, read when asked)."""
        ann = _plain(self._value.annotation)
        if get_origin(ann) is Literal:
            return [str(a) for a in get_args(ann)]
        for m in self._value.metadata:
            if isinstance(m, ChoicesFrom):
                return list(m.names())
        return None

    def fixed_choices(self) -> bool:
        """Whether the field's choices are a ``Literal``'s (fixed when the model is built),
        not a registry's (which may grow)."""
        return get_origin(_plain(self._value.annotation)) is Literal

    def bounds(self) -> tuple[float | None, float | None, bool, bool]:
        """``(lo, hi, lo_open, hi_open)`` from the field's constraints (``None``: none); a
        list field's items'."""
        lo = hi = None
        lo_open = hi_open = False
        for m in self._value.metadata:
            if getattr(m, "ge", None) is not None:
                lo, lo_open = m.ge, False
            if getattr(m, "gt", None) is not None:
                lo, lo_open = m.gt, True
            if getattr(m, "le", None) is not None:
                hi, hi_open = m.le, False
            if getattr(m, "lt", None) is not None:
                hi, hi_open = m.lt, True
        return lo, hi, lo_open, hi_open

    def within(self, value: float) -> bool:
        """Whether the finite ``value`` lies within the field's bounds."""
        lo, hi, lo_open, hi_open = self.bounds()
        if not math.isfinite(value):
            return False
        if lo is not None and (value < lo or (lo_open and value == lo)):
            return False
        return not (hi is not None and (value > hi or (hi_open and value == hi)))

    def int_bounds(self) -> tuple[int | None, int | None]:
        """The closed integer bounds of an integer field."""
        lo, hi, lo_open, hi_open = self.bounds()
        lo_i = None if lo is None else int(math.floor(lo)) + (1 if lo_open else 0)
        hi_i = None if hi is None else int(math.ceil(hi)) - (1 if hi_open else 0)
        return lo_i, hi_i

    def range_text(self) -> str:
        """``in [0, 50]``, ``in (0, 360)``, ``>= 1``, or ``""`` for an unbounded field."""
        lo, hi, lo_open, hi_open = self.bounds()
        if lo is not None and hi is not None:
            left, right = "(" if lo_open else "[", ")" if hi_open else "]"
            return f"in {left}{format_number(lo)}, {format_number(hi)}{right}"
        if lo is not None:
            return f"{'>' if lo_open else '>='} {format_number(lo)}"
        if hi is not None:
            return f"{'<' if hi_open else '<='} {format_number(hi)}"
        return ""

    def label(self) -> str:
        """The description with its unit: ``shadowing σ [dB]``."""
        return self.description + (f" [{self.unit}]" if self.unit else "")

    def help(self, *, plural: bool | None = None) -> str:
        """The option's help: ``Shadowing σ [dB], in [0, 50].`` and the field's note
        (``plural``: of a list option, whose values are each in the range; default: whether
        the field is a list)."""
        text = self.label()
        text = text[:1].upper() + text[1:]
        rng = self.range_text()
        if rng:
            each = self.is_list if plural is None else plural
            text += (", each " if each else ", ") + rng
        return text + "." + (f" {self.note}" if self.note else "")


def _walk(model: type[BaseModel], prefix: tuple[str, ...], out: dict[str, FieldOption]) -> None:
    for name, info in model.model_fields.items():
        option = _extra(info).get("option")
        if option is not None:
            if option in out and out[option].path != (*prefix, name):
                raise RuntimeError(
                    f"option --{option} is declared by {out[option].key} and "
                    f"{'.'.join((*prefix, name))}"
                )
            out[option] = FieldOption(option, (*prefix, name), info)
        sub = _plain(info.annotation)
        if isinstance(sub, type) and issubclass(sub, BaseModel) and name != "policy":
            _walk(sub, (*prefix, name), out)


@functools.cache
def field_table(model: type[BaseModel] | None = None) -> dict[str, FieldOption]:
    """Every configuration field that the command line sets, by option name: those of
    ``SimConfig`` and its sections, the options every follower shares, and Hot-Cold's own
    (the default follower's; another follower's options are set with ``-O KEY=VALUE``);
    or, given ``model``, the fields of that model (and its sections) that declare an option."""
    if model is not None:
        own: dict[str, FieldOption] = {}
        _walk(model, (), own)
        return own
    from hotcold.policies.follower import PolicyConfig
    from hotcold.policies.hotcold_options import HotColdConfig
    from hotcold.sim.config import SimConfig

    out: dict[str, FieldOption] = {}
    _walk(SimConfig, (), out)
    _walk(PolicyConfig, ("policy",), out)
    _walk(HotColdConfig, ("policy",), out)
    return out


def field_at(option: str, model: type[BaseModel] | None = None) -> FieldOption:
    """The field the option ``option`` (``sigma`` or ``--sigma``) sets: the configuration's,
    or ``model``'s."""
    table = field_table() if model is None else field_table(model)  # one cache entry
    return table[option.removeprefix("--")]


def option_of_key(key: str) -> FieldOption | None:
    """The option that sets the dotted configuration key ``key`` (``None``: none does)."""
    for entry in field_table().values():
        if entry.key == key:
            return entry
    return None


#: the errors of a value past a field's bounds, which :func:`field_errors` words by its range
_BOUND_ERRORS = frozenset(
    {"greater_than", "greater_than_equal", "less_than", "less_than_equal", "finite_number"}
)
#: pydantic's own errors (a validator's own, ``PydanticCustomError``, says what it means)
_PYDANTIC_ERRORS = frozenset(get_args(ErrorType))


def fields_error(fields: Iterable[str], message: str) -> PydanticCustomError:
    """The error a model validator raises about several of its ``fields`` together (a range
    whose lowest is above its highest, a job too large): ``message`` names none of them,
    :func:`field_errors` gives their names apart."""
    return PydanticCustomError("fields", message, {"fields": tuple(fields)})


def field_errors(exc: ValidationError, model: type[BaseModel]) -> list[tuple[tuple[str, ...], str]]:
    """Each error of ``model``'s ``exc`` as (the names of the fields it concerns, a message
    that names none of them): a value past its field's bounds as ``must be in [1, 359], got
    0`` (the field's range, a list field's items'), a model validator's error about several
    fields (:func:`fields_error`) with those fields, a validator's own error as it says it, and
    any other as pydantic says it, with the value given."""
    out: list[tuple[tuple[str, ...], str]] = []
    for err in exc.errors():
        loc = tuple(str(p) for p in err["loc"])
        ctx = err.get("ctx") or {}
        if err["type"] == "fields":
            out.append((tuple(ctx["fields"]), err["msg"]))
            continue
        names = loc[:1]
        info = model.model_fields.get(loc[0]) if loc else None
        if err["type"] in _BOUND_ERRORS and info is not None:
            entry = FieldOption(loc[0], (loc[0],), info)
            words = ["each must be" if entry.is_list else "must be"]
            words += ["a finite number"] if entry.kind is float else []
            words += [entry.range_text()] if entry.range_text() else []
            msg = f"{' '.join(words)}, got {err['input']!r}"
        elif err["type"] == "extra_forbidden":
            msg = f"unknown parameter; known: {', '.join(model.model_fields)}"
        elif err["type"] not in _PYDANTIC_ERRORS:
            msg = err["msg"]
        else:
            msg = err["msg"][:1].lower() + err["msg"][1:]
            msg = with_given(msg, err, containers=(dict, list, tuple))
        out.append((names, msg))
    return out
