"""Helpers of the tests that check options against their fields (hotcold.fields)."""

from __future__ import annotations

from typing import Any


def values_beyond(entry: Any) -> list:
    """Values a field (a ``hotcold.fields.FieldOption``) refuses just past each of its
    bounds (an open bound itself)."""
    lo, hi, lo_open, hi_open = entry.bounds()
    out = []
    if lo is not None:
        out.append(lo if lo_open else (lo - 1 if entry.kind is int else lo - 0.5))
    if hi is not None:
        out.append(hi if hi_open else (hi + 1 if entry.kind is int else hi * 1.5 + 1))
    return out
