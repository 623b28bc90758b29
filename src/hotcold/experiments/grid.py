"""Parameter grids: lists per axis, expanded to their Cartesian product of run settings.

A :class:`Grid` names the values of each swept axis (preset, policy, SWS, σ, robot speed,
estimator, Kalman R, radio model) plus the seeds; :func:`expand` turns one or more grids
into a de-duplicated list of :class:`Point` (one simulator configuration each, with the
seeds it must run). Axes that do not affect a setting are collapsed to the preset's value
so that no setting is run twice under different labels: SWS, estimator and R for the
trilateration and static policies, SWS for adaptive Hot-Cold (its table chooses it), R for
estimators other than ``kalman``.

Every point has a stable key (a hash of its preset and full configuration), and
:func:`flatten` gives every parameter of a point as flat table columns.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from itertools import product
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, create_model, field_validator
from pydantic_core import PydanticCustomError

from hotcold.fields import field_at
from hotcold.policies.follower import follower_names
from hotcold.registry import PRESETS as ALL_PRESETS
from hotcold.sim import SimConfig

__all__ = ["AXES", "PRESETS", "Grid", "Point", "base_config", "expand", "flatten", "point_key"]

#: the presets of the paper's simulation figures, which ``reproduce`` remakes; a grid may
#: name any preset of the registry (the robot program's ``prototype`` too)
PRESETS = ("reference", "paper")
PresetName = Literal[tuple(ALL_PRESETS)]  # type: ignore[valid-type]


def base_config(preset: str) -> SimConfig:
    """The preset's configuration (``hotcold.registry.PRESETS``)."""
    return SimConfig.preset(preset)


def column_name(path: tuple[str, ...]) -> str:
    """The table column of the configuration field at ``path`` (:func:`flatten`'s rule,
    before a follower's option is renamed for a clash): the aliases, a policy field's own
    name, ``<section>_<field>`` otherwise."""
    if path in _ALIASES:
        return _ALIASES[path]
    if len(path) == 1 or path[0] == "policy":
        return path[-1]
    return "_".join(path)


_ALIASES = {
    ("policy", "name"): "policy",
    ("radio", "model"): "radio_model",
    ("radio", "sigma_db"): "sigma_db",
}

#: the swept axes: grid key (the field's column in a sweep's table) -> the field's option
#: (``hotcold.fields``), in the order they are combined
AXES = {
    column_name(field_at(option).path): option
    for option in ("sws", "sigma", "robot-speed", "estimator", "kalman-r", "radio-model")
}


def _axis_type(option: str) -> Any:
    """The type of one value of an axis: the field's choices, or its plain number type
    (bounds are checked on the settings built, where the option's applicability is known:
    a Kalman R is not a bound broken by a mean-estimator setting that ignores it)."""
    entry = field_at(option)
    if entry.choices() is not None:
        ann = entry.info.annotation
        return Annotated[ann, *entry.info.metadata] if entry.info.metadata else ann
    return entry.kind


class _GridBase(BaseModel):
    """The axes that are not configuration fields' (the preset, the followers), the seeds,
    the cycles and the overrides; :class:`Grid` adds one list per axis of :data:`AXES`."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    @field_validator("policy")
    @classmethod
    def _known_followers(cls, names: list[str]) -> list[str]:
        known = follower_names()
        for name in names:
            if name not in known:
                raise ValueError(f"unknown follower {name!r} (known: {', '.join(known)})")
        return names

    preset: list[PresetName] = Field(default_factory=lambda: ["reference"])
    policy: list[str] = Field(
        default_factory=lambda: ["hotcold"], description="followers (hotcold policies list)"
    )
    seeds: list[int] = Field(default_factory=lambda: list(range(1, 6)))
    cycles: int | None = Field(None, ge=1, le=100_000_000, description="None: the preset's")
    overrides: dict[str, Any] = Field(
        default_factory=dict, description="nested overrides applied to every setting"
    )

    @field_validator("*", mode="before")
    @classmethod
    def _not_empty(cls, v: Any, info: ValidationInfo) -> Any:
        if info.field_name != "seeds" and isinstance(v, (list, tuple)) and len(v) == 0:
            raise PydanticCustomError(
                "empty_list", "an empty list runs nothing; give at least one value or leave it out"
            )
        return v

    @field_validator("seeds")
    @classmethod
    def _seeds_ok(cls, v: list[int]) -> list[int]:
        if not v:
            raise ValueError("at least one seed is required")
        if any(s < 0 for s in v):
            raise ValueError("seeds must be non-negative")
        if len(set(v)) != len(v):
            raise ValueError("seeds must be distinct")
        return v

    def points(self) -> list[Point]:
        """The settings of this grid, in a fixed order, without duplicates."""
        return expand([self])


#: A parameter grid: every combination of the listed values is one setting. Its axes are
#: :data:`AXES` (a list of values each, ``None``: the preset's value) besides the preset and
#: the followers.
Grid = create_model(
    "Grid",
    __base__=_GridBase,
    __module__=__name__,
    __doc__="A parameter grid: every combination of the listed values is one setting.",
    **{
        key: (
            list[_axis_type(option)] | None,  # type: ignore[misc]
            Field(None, description=f"{field_at(option).label()}; None: the preset's"),
        )
        for key, option in AXES.items()
    },
)


@dataclass(frozen=True)
class Point:
    """One setting of a sweep: a preset label, its configuration and the seeds to run."""

    preset: str
    config: SimConfig
    seeds: tuple[int, ...]
    key: str = field(default="")

    def __post_init__(self) -> None:
        if not self.key:
            object.__setattr__(self, "key", point_key(self.preset, self.config))


def point_key(preset: str, config: SimConfig) -> str:
    """A stable 16-hex-digit key of a setting (its preset and every parameter)."""
    blob = json.dumps(
        {"preset": preset, "config": config.model_dump(mode="json")},
        sort_keys=True,
        separators=(",", ":"),
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _axis(values: Sequence[Any] | None) -> list[Any]:
    return [None] if values is None else list(values)


#: whether an axis's value applies to a setting of this follower and estimator (an axis
#: that does not is left at the preset's value, so that no setting runs twice under two
#: labels); an axis not named here always applies
_APPLIES = {
    "sws": lambda policy, estimator: policy == "hotcold",
    # adaptive Hot-Cold chooses its SWS from its table, but has a window estimator
    "estimator": lambda policy, estimator: policy in ("hotcold", "adaptive"),
    "kalman_r": lambda policy, estimator: (
        policy in ("hotcold", "adaptive") and estimator == "kalman"
    ),
}


def _config(grid: Grid, preset: str, combo: dict[str, Any]) -> SimConfig:
    base = base_config(preset)
    over: dict[str, Any] = {"policy": {"name": combo["policy"]}}
    if grid.cycles is not None:
        over["cycles"] = grid.cycles
    estimator = getattr(base.policy, "estimator", None)
    if combo.get("estimator") is not None and _APPLIES["estimator"](combo["policy"], None):
        estimator = combo["estimator"]
    for key, option in AXES.items():
        value = combo[key]
        applies = _APPLIES.get(key)
        if value is None or (applies is not None and not applies(combo["policy"], estimator)):
            continue
        entry = field_at(option)
        node = over
        for part in entry.path[:-1]:
            node = node.setdefault(part, {})
        node[entry.path[-1]] = entry.kind(value) if entry.kind in (int, float) else value
    cfg = base.with_(**over)
    return cfg.with_(**grid.overrides) if grid.overrides else cfg


def expand(grids: Iterable[Grid]) -> list[Point]:
    """The union of the grids' settings, first-seen order; seeds of equal settings merge."""
    order: list[str] = []
    found: dict[str, tuple[str, SimConfig, list[int]]] = {}
    for grid in grids:
        axes = {"policy": grid.policy, **{k: _axis(getattr(grid, k)) for k in AXES}}
        names = list(axes)
        for preset in grid.preset:
            for values in product(*axes.values()):
                cfg = _config(grid, preset, dict(zip(names, values, strict=True)))
                key = point_key(preset, cfg)
                if key not in found:
                    found[key] = (preset, cfg, [])
                    order.append(key)
                seeds = found[key][2]
                seeds.extend(s for s in grid.seeds if s not in seeds)
    return [Point(found[k][0], found[k][1], tuple(sorted(found[k][2])), k) for k in order]


#: short column names for the most used parameters; the rest are ``<section>_<field>``
#: columns a sweep's table has besides the parameters
RESERVED_COLUMNS = frozenset(
    {"point_key", "seed", "range_m", "avg_distance_m", "cycles_in_range", "cycles_in_halt",
     "decisions", "correct_decisions", "preset"}
)  # fmt: skip


def flatten(preset: str, config: SimConfig) -> dict[str, Any]:
    """Every parameter of a setting as flat columns (scalars; containers as JSON text).

    Policy fields keep their names (``sws``, ``phi_deg``, ``estimator``, ``kalman_r``, ...;
    each follower's own options are columns of its rows only, empty in the others', and so is
    an option left at ``None``),
    a follower's option named like another column is ``policy_<name>``; the policy name is
    ``policy``, the link budget ``radio_model``, the shadowing ``sigma_db``;
    other fields are ``<section>_<field>`` (``robot_speed_kmh``, ``mobility_model``, ...).
    ``range_m`` is the resulting communication range.
    """
    row: dict[str, Any] = {"preset": preset}
    dump = config.model_dump(mode="json")
    # the policy's section last: a follower's option whose name another column has (the
    # particle filter's own sigma_db beside the radio's) is policy_<name>
    order = sorted(dump, key=lambda s: s == "policy")
    for section in order:
        value = dump[section]
        if not isinstance(value, dict):
            row[section] = value
            continue
        for name, v in value.items():
            col = _ALIASES.get((section, name))
            if col is None:
                col = name if section == "policy" else f"{section}_{name}"
                if section == "policy" and col in RESERVED_COLUMNS | row.keys():
                    col = f"policy_{name}"
            if v is None and name == "halt_dbm":
                v = math.nan
            elif v is None and section == "policy":
                pass  # a follower's option left to its default: empty, like another's option
            elif v is None or isinstance(v, (list, dict)):
                v = json.dumps(v)
            row[col] = v
    row["range_m"] = config.radio.link_budget().range_m
    return row
