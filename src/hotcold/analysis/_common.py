"""Shared parameter checks and output helpers of the section-4 analyses."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from hotcold.errors import ConfigError

__all__ = ["check_phi_list", "check_positive", "write_csv"]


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


def check_phi_list(phis: Sequence[int], lo: int, hi: int) -> np.ndarray:
    """``phis`` as an int64 array if they are distinct whole degrees in [lo, hi] (at least
    one)."""
    values = list(phis)
    if not values:
        raise ConfigError("phi: at least one angle is required")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise ConfigError(f"phi: angles must be whole degrees, got {v!r}")
        if not lo <= int(v) <= hi:
            raise ConfigError(f"phi: angles must be in [{lo}, {hi}], got {v}")
    if len(set(int(v) for v in values)) != len(values):
        raise ConfigError(f"phi: angles must be distinct, got {values}")
    return np.array([int(v) for v in values], dtype=np.int64)
