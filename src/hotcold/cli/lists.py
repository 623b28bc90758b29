"""One grammar for every list option of the command line.

A list is comma-separated items; a number item may also be an inclusive range
``start:stop[:step]`` (step 1 by default): ``--sigma 0,2,4``, ``--sws 1:10``,
``--phi 90:180:5``, ``--sigma 0:4:2,8``. An empty list or an empty item (``1,,2``, ``1,``)
is refused naming the option and the item, as is a value that is not a finite number (or,
where whole numbers are wanted, not a whole number), a backwards range or a range with a
step that is not positive. Word lists (``--preset reference,paper``) follow the same rules
and, where the choices are known, name the accepted ones.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import typer

__all__ = ["LIST_HELP", "MAX_VALUES", "parse_numbers", "parse_words", "plural"]

#: most values one list or range option may expand to
MAX_VALUES = 10_000

#: how the help texts describe the grammar
LIST_HELP = "a list a,b,c or a range start:stop[:step]"


def _items(text: str, option: str) -> list[str]:
    if not text.strip():
        raise typer.BadParameter("an empty list; give at least one value", param_hint=option)
    items = [v.strip() for v in text.split(",")]
    for i, item in enumerate(items, 1):
        if not item:
            raise typer.BadParameter(
                f"{text!r}: item {i} of {len(items)} is empty (give values between the commas)",
                param_hint=option,
            )
    return items


def _number(item: str, text: str, option: str, integer: bool) -> float:
    kind = "a whole number" if integer else "a finite number"
    try:
        value = float(item)
    except ValueError:
        raise typer.BadParameter(
            f"{item!r} is not {kind} (a list looks like 1,2,3, a range like 1:10 or 0:6:2)",
            param_hint=option,
        ) from None
    if not math.isfinite(value):
        raise typer.BadParameter(f"{item!r} is not {kind}", param_hint=option)
    if integer and value != int(value):
        raise typer.BadParameter(f"{item!r} is not {kind}", param_hint=option)
    return value


def _range(item: str, text: str, option: str, integer: bool) -> list[float]:
    bounds = item.split(":")
    if len(bounds) not in (2, 3) or not all(b.strip() for b in bounds):
        raise typer.BadParameter(
            f"{item!r} is not a range start:stop or start:stop:step", param_hint=option
        )
    parts = [_number(b.strip(), text, option, integer) for b in bounds]
    start, stop = parts[0], parts[1]
    step = parts[2] if len(parts) == 3 else 1.0
    if step <= 0 or stop < start:
        raise typer.BadParameter(
            f"{item!r}: a range needs start <= stop and a positive step", param_hint=option
        )
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > MAX_VALUES:
        raise typer.BadParameter(
            f"{item!r} expands to {n:,} values; at most {MAX_VALUES:,}", param_hint=option
        )
    return [round(start + i * step, 10) for i in range(n)]


def parse_numbers(
    text: str | None, option: str, *, integer: bool = False, ranges: bool = True
) -> list[float] | list[int] | None:
    """The values of a number list option (None for None), in the order given."""
    if text is None:
        return None
    values: list[float] = []
    for item in _items(text, option):
        if ranges and ":" in item:
            values.extend(_range(item, text, option, integer))
        else:
            values.append(_number(item, text, option, integer))
    if len(values) > MAX_VALUES:
        raise typer.BadParameter(
            f"{len(values):,} values; at most {MAX_VALUES:,}", param_hint=option
        )
    if integer:
        return [int(v) for v in values]
    return values


def parse_words(
    text: str | None, option: str, choices: Sequence[str] | None = None
) -> list[str] | None:
    """The values of a word list option (None for None); each one of ``choices`` if given."""
    if text is None:
        return None
    words = _items(text, option)
    if choices is not None:
        for word in words:
            if word not in choices:
                raise typer.BadParameter(
                    f"{word!r} is not one of {', '.join(choices)}", param_hint=option
                )
    return words


def plural(n: int, noun: str, many: str | None = None) -> str:
    """``1 run``, ``2 runs``, ``1,000 runs`` (``many``: the plural when not noun + s)."""
    return f"{n:,} {noun if n == 1 else (many or noun + 's')}"
