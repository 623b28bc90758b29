"""Validating option callbacks shared by the commands (bad input exits with status 2)."""

from __future__ import annotations

import math
from collections.abc import Callable

import typer

__all__ = ["finite_float"]


def finite_float(
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> Callable[[typer.Context, typer.CallbackParam, float | None], float | None]:
    """A callback that accepts only finite floats within [lo, hi] (or open bounds)."""

    def describe() -> str:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        return f"{left}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{right}"

    def check(ctx: typer.Context, param: typer.CallbackParam, value: float | None) -> float | None:
        if value is None or ctx.resilient_parsing:
            return value
        bad = not math.isfinite(value)
        if lo is not None:
            bad = bad or value < lo or (lo_open and value == lo)
        if hi is not None:
            bad = bad or value > hi or (hi_open and value == hi)
        if bad:
            raise typer.BadParameter(f"{value!r} is not a finite number in {describe()}")
        return value

    return check
