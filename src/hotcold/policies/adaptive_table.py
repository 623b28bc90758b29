"""The table adaptive Hot-Cold chooses its SWS and φ from: entries, validation, the file
``hotcold tune`` writes, the table shipped with the package, and packing into the policy's
parameter record.

An entry says: for a robot driving ``robot_step_m`` metres a cycle under fading ``sigma_db``,
use window size ``sws`` and rotation ``phi_deg``. A table is a full grid: every robot step
has an entry for every σ (at most ``MAX_SPEEDS`` steps × ``MAX_SIGMAS`` σ values).

The shipped table (``data/adaptive_table.csv``) was made by ``hotcold tune``; how is in
``docs/adaptive.md``. Nothing here imports numba: the record is packed with the dtype the
caller passes.
"""

from __future__ import annotations

import csv
import functools
import math
from collections.abc import Iterable, Sequence
from importlib import resources
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from hotcold.errors import ConfigError

__all__ = [
    "DEFAULT_TABLE_FILE",
    "MAX_SIGMAS",
    "MAX_SPEEDS",
    "TABLE_COLUMNS",
    "AdaptiveEntry",
    "check_table",
    "default_table",
    "load_table",
    "pack_table",
]

#: most robot steps (rows) and σ values (columns) of a table (``hotcold.policies.adaptive``)
MAX_SPEEDS = 8
MAX_SIGMAS = 16
#: the columns a table file must have (a ``hotcold tune`` file has more)
TABLE_COLUMNS = ("robot_step_m", "sigma_db", "sws", "phi_deg")
DEFAULT_TABLE_FILE = "adaptive_table.csv"


class AdaptiveEntry(BaseModel):
    """One entry: at this robot step and fading, use this SWS and φ."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    robot_step_m: float = Field(gt=0, le=1000, allow_inf_nan=False)
    sigma_db: float = Field(ge=0, le=50, allow_inf_nan=False)
    sws: int = Field(ge=1, le=1000)
    phi_deg: float = Field(gt=0, lt=360, allow_inf_nan=False)


def check_table(entries: Sequence[AdaptiveEntry]) -> tuple[AdaptiveEntry, ...]:
    """``entries`` as a tuple if they form a full grid of at most ``MAX_SPEEDS`` steps ×
    ``MAX_SIGMAS`` σ values without duplicates; ``ValueError`` naming the problem otherwise."""
    entries = tuple(entries)
    if not entries:
        raise ValueError("the table has no entries")
    steps = sorted({e.robot_step_m for e in entries})
    sigmas = sorted({e.sigma_db for e in entries})
    if len(steps) > MAX_SPEEDS:
        raise ValueError(f"the table has {len(steps)} robot steps; at most {MAX_SPEEDS}")
    if len(sigmas) > MAX_SIGMAS:
        raise ValueError(f"the table has {len(sigmas)} sigma values; at most {MAX_SIGMAS}")
    seen: set[tuple[float, float]] = set()
    for e in entries:
        key = (e.robot_step_m, e.sigma_db)
        if key in seen:
            raise ValueError(
                f"the table has two entries for robot_step_m={key[0]}, sigma_db={key[1]}"
            )
        seen.add(key)
    missing = [(s, g) for s in steps for g in sigmas if (s, g) not in seen]
    if missing:
        s, g = missing[0]
        raise ValueError(
            f"the table is not a full grid: no entry for robot_step_m={s}, sigma_db={g} "
            f"({len(missing)} missing)"
        )
    return entries


def _rows_of(path: Path) -> list[dict[str, object]]:
    if path.suffix == ".parquet":
        import pandas as pd

        return pd.read_parquet(path).to_dict("records")
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def load_table(path: str | Path) -> tuple[AdaptiveEntry, ...]:
    """The entries of a table file (CSV, or Parquet by suffix) with the columns
    ``TABLE_COLUMNS``, such as the one ``hotcold tune`` writes."""
    p = Path(path)
    try:
        rows = _rows_of(p)
    except (OSError, ValueError, csv.Error) as exc:
        raise ConfigError(f"adaptive table {p}: cannot read it ({exc})") from exc
    if not rows:
        raise ConfigError(f"adaptive table {p}: no rows")
    absent = [c for c in TABLE_COLUMNS if c not in rows[0]]
    if absent:
        raise ConfigError(f"adaptive table {p}: missing column(s) {', '.join(absent)}")
    entries = []
    for i, row in enumerate(rows, start=2):
        try:
            sws = float(row["sws"])  # type: ignore[arg-type]
            if not math.isfinite(sws) or sws != int(sws):
                raise ValueError(f"sws must be an integer, got {row['sws']!r}")
            entries.append(
                AdaptiveEntry(
                    robot_step_m=float(row["robot_step_m"]),  # type: ignore[arg-type]
                    sigma_db=float(row["sigma_db"]),  # type: ignore[arg-type]
                    sws=int(sws),
                    phi_deg=float(row["phi_deg"]),  # type: ignore[arg-type]
                )
            )
        except (TypeError, ValueError, ValidationError) as exc:
            text = (
                str(exc).splitlines()[0]
                if not isinstance(exc, ValidationError)
                else ("; ".join(f"{e['loc'][0]}: {e['msg']}" for e in exc.errors()))
            )
            raise ConfigError(f"adaptive table {p}: row {i}: {text}") from None
    try:
        return check_table(entries)
    except ValueError as exc:
        raise ConfigError(f"adaptive table {p}: {exc}") from None


@functools.cache
def default_table() -> tuple[AdaptiveEntry, ...]:
    """The table shipped with the package (``docs/adaptive.md`` says how it was made)."""
    ref = resources.files("hotcold.policies").joinpath("data", DEFAULT_TABLE_FILE)
    with resources.as_file(ref) as path:
        return load_table(path)


def pack_table(
    entries: Iterable[AdaptiveEntry], record: np.ndarray, sign: float, initial_sigma_db: float
) -> None:
    """Fill the ``ad_*`` table fields of a policy parameter ``record`` (shape ``()``) with
    ``entries`` (φ signed by ``sign``: +1 counter-clockwise) and pick the column nearest to
    ``initial_sigma_db`` as the one used until the σ estimate is ready."""
    entries = check_table(list(entries))
    steps = sorted({e.robot_step_m for e in entries})
    sigmas = sorted({e.sigma_db for e in entries})
    record["ad_nspeed"] = len(steps)
    record["ad_nsigma"] = len(sigmas)
    record["ad_speed"][: len(steps)] = steps
    record["ad_sigma"][: len(sigmas)] = sigmas
    for e in entries:
        i = steps.index(e.robot_step_m)
        j = sigmas.index(e.sigma_db)
        record["ad_sws"][i, j] = e.sws
        record["ad_phi"][i, j] = sign * math.radians(e.phi_deg)
    record["ad_col0"] = int(np.argmin(np.abs(np.asarray(sigmas) - initial_sigma_db)))
