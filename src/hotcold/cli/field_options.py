"""Command-line options built from the configuration's fields (``hotcold.fields``): their
name, help (description, unit, range), default, bounds and choices are the field's, so an
option states nothing its field does not already say.

``field_option("sigma")`` is the ``--sigma`` option of one value (checked against the
field's bounds and choices as it is parsed); ``values_option("sigma")`` is a list or range
of values (``0,2,4``, ``0:6:2``; a sweep's or ``tune``'s axis), each checked when the
settings are built. :func:`hint_for` names, for a validation error, the options that set the
keys it names.

The same goes for the fields of any model that declare their options (``model=``: the
section-4 analyses' parameters): ``field_option("phi-min", model=NumericalParams)``, a list
field's option repeatable with each value checked, and :func:`bad_parameter` for the model's
``ValidationError``, naming the options of the fields it concerns.
"""

from __future__ import annotations

from enum import Enum, StrEnum
from typing import TYPE_CHECKING, Any

import typer

from hotcold.cli.options import finite_float
from hotcold.fields import field_at, field_errors, field_table, option_of_key

if TYPE_CHECKING:
    from pydantic import BaseModel, ValidationError

__all__ = [
    "FIELD_DEFAULT",
    "bad_parameter",
    "choice_enum",
    "field_option",
    "given_overrides",
    "hint_for",
    "values_option",
]

#: ``field_option(default=FIELD_DEFAULT)``: the field's own default
FIELD_DEFAULT: Any = object()


def choice_enum(option: str, *, exclude: tuple[str, ...] = ()) -> type[StrEnum]:
    """The choices of a field with fixed choices (a ``Literal``) as the enumeration an
    option is annotated with (less ``exclude``)."""
    entry = field_at(option)
    if not entry.fixed_choices():
        raise ValueError(f"{entry.key}: its choices are not fixed (a registry's)")
    names = [c for c in entry.choices() or [] if c not in exclude]
    return StrEnum(entry.path[-1].title().replace("_", ""), {n: n for n in names})


def field_option(
    option: str,
    *,
    model: type[BaseModel] | None = None,
    default: Any = FIELD_DEFAULT,
    help: str | None = None,
    extra: str = "",
    hidden: bool = False,
) -> Any:
    """The ``--option`` of one value of its field (the configuration's, or ``model``'s): its
    help (``help``, else the field's, followed by ``extra``), its default (the field's unless
    ``default`` is given: ``None`` for "the preset's"), and its check: the field's bounds, or
    its fixed choices (the parameter is annotated with :func:`choice_enum`); a choice from a
    registry is left to the field's validator, whose error names the option. A list field's
    option is repeatable (the parameter is annotated ``list[T]``), each value checked."""
    entry = field_at(option, model)
    text = help if help is not None else entry.help()
    choices = entry.choices()
    if choices is not None and not entry.fixed_choices():  # a registry's, as it is now
        text += f" Registered: {', '.join(choices)}."
    text += f" {extra}" if extra else ""
    value = entry.default if default is FIELD_DEFAULT else default
    if entry.is_list and isinstance(value, tuple):
        value = list(value)  # typer's default of a repeatable option
    kwargs: dict[str, Any] = {"help": text, "hidden": hidden}
    if entry.fixed_choices():
        pass  # the option is annotated with choice_enum(option): click checks the choice
    elif entry.kind is int:
        kwargs["min"], kwargs["max"] = entry.int_bounds()  # click checks each of a list
    elif entry.kind is float:
        lo, hi, lo_open, hi_open = entry.bounds()
        check = finite_float(lo, hi, lo_open=lo_open, hi_open=hi_open)
        kwargs["callback"] = _each(check) if entry.is_list else check
    return typer.Option(value, entry.flag, **kwargs)


def _each(check):
    """The callback ``check`` of one value, applied to each value of a repeatable option."""

    def run(ctx: typer.Context, param: typer.CallbackParam, values):
        if values is None:
            return values
        return [check(ctx, param, v) for v in values]

    return run


def bad_parameter(exc: ValidationError, model: type[BaseModel]) -> typer.BadParameter:
    """The usage error of ``model``'s ``ValidationError`` (its first error, one line), named
    by the options of the fields it concerns (``'--phi-min/--phi-max'``)."""
    names, message = field_errors(exc, model)[0]
    flags = {e.path[-1]: e.flag for e in field_table(model).values()}
    hint = "/".join(flags.get(n, n) for n in names)
    return typer.BadParameter(message, param_hint=f"'{hint}'" if hint else None)


def values_option(option: str, *, default: str | None = None, extra: str = "") -> Any:
    """A ``--option`` of a list or range of its field's values (``0,2,4``, ``0:6:2``; words
    for a choice), read as text; each value is checked when the settings are built."""
    entry = field_at(option)
    text = entry.label()
    text = text[:1].upper() + text[1:] + ": "
    choices = entry.choices()
    if choices is not None:
        text += "a list of " + ", ".join(choices)
    else:
        rng = entry.range_text()
        text += "a list a,b,c or a range start:stop[:step]" + (f", each {rng}" if rng else "")
    text += f" ({extra})." if extra else "."
    return typer.Option(default, entry.flag, help=text)


def given_overrides(ctx: typer.Context, values: dict[str, Any]) -> dict[str, Any]:
    """The nested configuration overrides of the field options given on the command line
    (``values``: parameter name -> value, as the command received them; an option whose
    parameter is not a field's is ignored)."""
    out: dict[str, Any] = {}
    for param, value in values.items():
        source = ctx.get_parameter_source(param)
        if source is None or source.name == "DEFAULT":
            continue
        entry = field_table().get(param.replace("_", "-"))
        if entry is None:
            continue
        node = out
        for part in entry.path[:-1]:
            node = node.setdefault(part, {})
        node[entry.path[-1]] = value.value if isinstance(value, Enum) else value
    return out


def hint_for(keys: list[str], *, own: dict[str, Any] | None = None, default: str | None = None):
    """The options that set the dotted configuration ``keys`` (a follower's option given
    with ``-O KEY=VALUE`` as ``-O KEY``), joined by ``/``; ``default`` where none does."""
    names: list[str] = []
    for key in keys:
        entry = option_of_key(key)
        if own and key.startswith("policy.") and key.removeprefix("policy.") in own:
            name = f"-O {key.removeprefix('policy.')}"
        elif entry is not None:
            name = entry.flag
        else:
            continue
        if name not in names:
            names.append(name)
    return "/".join(names) if names else default
