"""Shared parameter checks and output helpers of the section-4 analyses."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from hotcold.errors import ConfigError

__all__ = ["check_angle", "check_int_range", "check_phi_list", "check_positive", "write_csv"]


def check_int_range(name: str, lo: int, hi: int, *, minimum: int, maximum: int) -> None:
    """Raise ConfigError unless ``minimum <= lo <= hi <= maximum`` (all integers)."""
    for label, value in ((f"{name} min", lo), (f"{name} max", hi)):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{label} must be an integer, got {value!r}")
        if not minimum <= value <= maximum:
            raise ConfigError(f"{label} must be in [{minimum}, {maximum}], got {value}")
    if lo > hi:
        raise ConfigError(f"{name} range is empty: min {lo} > max {hi}")


def check_angle(name: str, value: float) -> float:
    """Return ``value`` as float if it is a finite angle in the open interval (0, 360) degrees."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name} must be a number in (0, 360) degrees, got {value!r}") from exc
    if not math.isfinite(v) or not 0.0 < v < 360.0:
        raise ConfigError(f"{name} must be a finite angle in (0, 360) degrees, got {value!r}")
    return v


def check_positive(name: str, value: float) -> float:
    """Return ``value`` as float if it is finite and > 0."""
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise ConfigError(f"{name} must be a finite number > 0, got {value!r}")
    return v


def write_csv(path: Path, header: Sequence[str], rows: Iterable[Sequence[object]]) -> Path:
    """Write ``rows`` under ``header`` to ``path`` (parents created) and return the path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        writer.writerows(rows)
    return path


def check_phi_list(phis: Sequence[int]) -> np.ndarray:
    """``phis`` as an int64 array if they are distinct whole degrees in [1, 359] (at least one)."""
    values = list(phis)
    if not values:
        raise ConfigError("phi: at least one angle is required")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise ConfigError(f"phi: angles must be whole degrees, got {v!r}")
        if not 1 <= int(v) <= 359:
            raise ConfigError(f"phi: angles must be in [1, 359], got {v}")
    if len(set(int(v) for v in values)) != len(values):
        raise ConfigError(f"phi: angles must be distinct, got {values}")
    return np.array([int(v) for v in values], dtype=np.int64)
