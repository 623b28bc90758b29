"""Simulation configuration: typed, frozen, validated, with the paper's parameter table as
defaults (Table 1 of the paper) and a preset for the reference-compatible mode.

Units: cycles of ``cycle_s`` seconds (0.5 s, one RSSI broadcast per cycle); speeds in km/h
(step per cycle = speed / 3.6 · cycle_s metres); angles in degrees; distances in metres.
"""

from __future__ import annotations

import difflib
import json
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    SerializeAsAny,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from hotcold.errors import ConfigError, with_given
from hotcold.mobility_config import Coordinate, MobilityConfig, start_position
from hotcold.policies.follower import PolicyConfig, explain_options, get_follower
from hotcold.radio_config import RadioConfig
from hotcold.registry import CYCLE_ORDERS, PRESETS
from hotcold.safety_rules import get_safety_rule
from hotcold.world.config import RobotGeometry, WorldConfig

__all__ = [
    "ArenaConfig",
    "MetricsConfig",
    "RobotConfig",
    "SimConfig",
    "error_keys",
    "load_config",
    "read_json_or_toml",
]

Point = tuple[Coordinate, Coordinate]
CycleOrderName = Literal[tuple(CYCLE_ORDERS)]  # type: ignore[valid-type]


class ArenaConfig(BaseModel):
    """The rectangle the target is kept in (the robot may leave it)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    width_m: float = Field(100.0, gt=0, le=1e6, allow_inf_nan=False)
    height_m: float = Field(100.0, gt=0, le=1e6, allow_inf_nan=False)


class RobotConfig(BaseModel):
    """The tracking robot's motion."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    speed_kmh: float = Field(
        7.2,
        gt=0,
        le=200,
        allow_inf_nan=False,
        description="robot speed",
        json_schema_extra={"option": "robot-speed", "unit": "km/h"},
    )
    turn_cycles: int = Field(
        2,
        ge=0,
        le=1000,
        description="cycles a direction change takes (the robot stands)",
        json_schema_extra={"option": "turn-cycles"},
    )
    free_turn_deg: float = Field(
        90.0,
        ge=0,
        le=180,
        allow_inf_nan=False,
        description="heading corrections up to this are made while driving, at no time cost",
    )
    start: Point | None = Field(
        None, description="absolute start [m]; None = target start + start_offset"
    )
    start_offset: Point | None = Field(
        None, description="offset from the target's start [m]; None = (0, range/2)"
    )
    start_heading_deg: float = Field(0.0, ge=-360, le=360, allow_inf_nan=False)
    safety: str = Field(
        "none",
        description="the safety rule between decision and drive, in a world with walls "
        "(hotcold.safety_rules: none, ultrasonic, ultrasonic_prototype, or one registered)",
    )
    geometry: RobotGeometry = Field(
        RobotGeometry(), description="body and ultrasonic sensors (used in a world)"
    )
    rotation_deg_s: float = Field(
        54.8,
        gt=0,
        le=100_000,
        allow_inf_nan=False,
        description="rate of an avoidance turn in a world [deg/s]; the default is the "
        "prototype's 137° in 2.5 s",
    )

    @field_validator("safety")
    @classmethod
    def _registered_rule(cls, name: str) -> str:
        return get_safety_rule(name).name  # an unknown name: a ConfigError (a ValueError)


class MetricsConfig(BaseModel):
    """How the KPIs are booked (``hotcold.sim.metrics``); the defaults are the plain ones."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    skip_first_distance: bool = Field(
        False, description="leave cycle 0 out of the distance sum (still divide by all cycles)"
    )
    in_range_lag: int = Field(
        0, ge=0, le=2, description="test 'in range' on the reading distance of cycle k - lag"
    )


def _follower_options(value: Any) -> Any:
    """A ``policy`` mapping validated by its follower's own options model."""
    if isinstance(value, PolicyConfig) or not isinstance(value, dict):
        return value
    try:
        spec = get_follower(value.get("name", "hotcold"))
    except ConfigError as exc:
        raise PydanticCustomError(
            "policy_options", "{text}", {"text": str(exc), "keys": ["policy.name"]}
        ) from None
    try:
        return spec.options.model_validate(value)
    except ValidationError as exc:
        # one error that says it all, and the keys it names (for callers that map keys to
        # their options)
        keys = [".".join(["policy", *map(str, e["loc"])]) for e in exc.errors()]
        text = explain_options(exc, spec.options, "policy")
        raise PydanticCustomError(
            "policy_options", "{text}", {"text": text, "keys": keys}
        ) from None


#: a follower's options: a mapping is validated by the model of the follower it names
FollowerOptions = Annotated[SerializeAsAny[PolicyConfig], BeforeValidator(_follower_options)]


class SimConfig(BaseModel):
    """Everything that defines one simulated setting (the seed is separate)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    cycles: int = Field(
        2000,
        ge=1,
        le=100_000_000,
        description="cycles per run (of cycle_s, 0.5 s by default)",
        json_schema_extra={"option": "cycles"},
    )
    cycle_s: float = Field(0.5, gt=0, le=3600, allow_inf_nan=False)
    arena: ArenaConfig = ArenaConfig()
    radio: RadioConfig = RadioConfig()
    mobility: MobilityConfig = MobilityConfig()
    robot: RobotConfig = RobotConfig()
    policy: FollowerOptions = Field(
        default_factory=lambda: PolicyConfig(),
        description="the follower and its options (hotcold policies show NAME)",
    )
    cycle_order: CycleOrderName = Field(
        "reading_first",
        description="reading_first: the reading is taken where robot and target stand at "
        "the start of the cycle; target_moves_first: after the target's move",
    )
    metrics: MetricsConfig = MetricsConfig()
    world: WorldConfig | None = Field(
        None, description="walls and obstacles (hotcold.world); None = the open field"
    )

    @model_validator(mode="after")
    def _fits_the_world(self) -> SimConfig:
        # in a world, the target's path and the robot's start must lie in free space
        w = self.world
        if w is None:
            return self
        mob = self.mobility
        if mob.model in ("random_waypoint", "random_walk"):
            w.check_open((0.0, 0.0, self.arena.width_m, self.arena.height_m), "arena")
        elif mob.model == "scripted":
            if mob.script:
                w.check_path([(p.x, p.y) for p in mob.script], "mobility.script")
        else:
            w.check_free(self.target_start(), 0.0, "mobility.start")
        what = (
            "robot.start"
            if self.robot.start is not None
            else ("robot.start (not set: the target's start + robot.start_offset)")
        )
        w.check_free(self.robot_start(), self.robot.geometry.radius_m, what)
        return self

    def target_start(self) -> tuple[float, float]:
        """Where the target starts [m]."""
        return start_position(self.mobility, width=self.arena.width_m, height=self.arena.height_m)

    def robot_start(self) -> tuple[float, float]:
        """Where the robot starts [m]: ``robot.start``, or the target's start plus
        ``robot.start_offset`` (default: half the communication range along +y)."""
        if self.robot.start is not None:
            return (float(self.robot.start[0]), float(self.robot.start[1]))
        tx, ty = self.target_start()
        ox, oy = self.robot.start_offset or (0.0, self.radio.link_budget().range_m / 2.0)
        return (tx + ox, ty + oy)

    @classmethod
    def preset(cls, name: str, **overrides: Any) -> SimConfig:
        """The named preset of ``hotcold.registry.PRESETS`` with nested overrides."""
        if name not in PRESETS:
            raise ConfigError(f"preset: unknown preset {name!r}; valid: {', '.join(PRESETS)}")
        if name == "reference":
            return cls.reference(**overrides)
        if name == "prototype":
            return cls.prototype(**overrides)
        return cls.paper(**overrides)

    @classmethod
    def paper(cls, **overrides: Any) -> SimConfig:
        """The paper's equation and Algorithm 1, turns taking two cycles (section 5.1)."""
        return cls.model_validate(_merge({}, overrides))

    @classmethod
    def reference(cls, **overrides: Any) -> SimConfig:
        """Reference-compatible mode: behaves as the published simulator (REFERENCE-SIM.md):
        its link budget, no lost readings, its per-cycle window logic, instant turns, its
        order of events in a cycle and its KPI bookkeeping."""
        base = {
            "radio": {"model": "reference", "drop_below_sensitivity": False},
            "policy": {"variant": "reference"},
            "robot": {"turn_cycles": 0},
            "cycle_order": "target_moves_first",
            "metrics": {"skip_first_distance": True, "in_range_lag": 2},
        }
        return cls.model_validate(_merge(base, overrides))

    @classmethod
    def prototype(cls, **overrides: Any) -> SimConfig:
        """The authors' robot program (PROTOTYPE.md) on the testbed's robot (section 5.2.2):
        the ``prototype`` Hot-Cold variant with window medians, SWS 4, φ 137°, window memory
        M = 2 over non-overlapping windows, readings taken while turning clearing the
        window, a stop while the newest window value is above -50 dBm; the robot at 10 km/h,
        every direction change (the avoidance's 10° turns too) a stop-rotate-start of
        2.5 s (5 cycles), and the program's obstacle avoidance (no backing up, 180° when
        both sensors see an obstacle). Everything else as the ``paper`` preset."""
        base = {
            "policy": {
                "variant": "prototype",
                "estimator": "median",
                "sws": 4,
                "phi_deg": 137.0,
                "memory": 2,
                "sliding": False,
                "halt_dbm": -50.0,
            },
            "robot": {
                "speed_kmh": 10.0,
                "turn_cycles": 5,
                "free_turn_deg": 0.0,
                "safety": "ultrasonic_prototype",
            },
        }
        return cls.model_validate(_merge(base, overrides))

    def with_(self, **overrides: Any) -> SimConfig:
        """A copy with nested overrides, e.g. ``cfg.with_(policy={"sws": 5})``; validated.
        A ``policy`` override that names another follower keeps those of the options set
        here that the new follower has too (the shared ones, such as the halt distance)."""
        base = self.model_dump()
        base["policy"] = {
            **self.policy.model_dump(exclude_unset=True),
            "name": self.policy.name,
        }
        return SimConfig.model_validate(_merge(base, overrides))

    @property
    def robot_step_m(self) -> float:
        return self.robot.speed_kmh / 3.6 * self.cycle_s

    @property
    def target_step_m(self) -> float:
        return self.mobility.speed_kmh / 3.6 * self.cycle_s


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, BaseModel):
            value = value.model_dump()
        if key == "policy" and isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge_policy(out[key], value)
        elif isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _merge_policy(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """Policy options ``over`` on top of ``base``; when ``over`` names another follower,
    only the options of ``base`` that the new follower also has are kept."""
    name = over.get("name", base.get("name", "hotcold"))
    if name != base.get("name", "hotcold"):
        try:
            fields = get_follower(name).options.model_fields
        except ConfigError:
            fields = {}  # an unknown name: validation says so
        base = {k: v for k, v in base.items() if k in fields}
    return {**base, **over}


def error_keys(exc: ValidationError) -> list[str]:
    """The dotted configuration keys that the errors of ``exc`` name (a follower's options
    included: ``policy.sws``)."""
    keys: list[str] = []
    for err in exc.errors():
        if err["type"] == "policy_options":
            prefix = [str(p) for p in err["loc"][:-1]]
            keys.extend(".".join([*prefix, k]) for k in err["ctx"]["keys"])
        else:
            keys.append(".".join(str(p) for p in err["loc"]))
    return keys


def explain_validation(exc: ValidationError, model: type[BaseModel] | None = None) -> str:
    """One line that names every invalid key, what is wrong with it and the value given."""
    if model is None:
        model = SimConfig if exc.title == "SimConfig" else None
    return _explain(exc, model)


def _explain(exc: ValidationError, model: type[BaseModel] | None) -> str:
    lines = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"]) or "(top level)"
        msg = err["msg"]
        if err["type"] == "policy_options":  # a follower's options, explained already
            lines.append(msg)
            continue
        if err["type"] == "extra_forbidden":
            known = _field_names(model, err["loc"][:-1]) if model is not None else []
            close = difflib.get_close_matches(str(err["loc"][-1]), known, n=1)
            msg = "unknown key" + (f"; did you mean {close[0]!r}?" if close else "")
        else:
            msg = with_given(msg, err)
        lines.append(f"{loc}: {msg}")
    return "; ".join(lines)


def _field_names(model: type[BaseModel], path: tuple[Any, ...]) -> list[str]:
    for part in path:
        field = model.model_fields.get(str(part))
        if field is None or not isinstance(field.annotation, type):
            return []
        model = field.annotation  # type: ignore[assignment]
    return list(model.model_fields)


def read_json_or_toml(path: Path) -> Any:
    """The document in ``path``: JSON for a ``.json`` file, TOML otherwise. Raises what
    reading raises (``OSError``) and what parsing raises (a ``ValueError``)."""
    text = path.read_text()
    if path.suffix == ".json":
        return json.loads(text)
    import tomllib  # only where a TOML file is read (start-up time)

    return tomllib.loads(text)


def load_config(path: str | Path, *, preset: str = "paper") -> SimConfig:
    """Read a TOML or JSON file of overrides on top of a preset (``paper``/``reference``).

    Unknown keys are rejected with a suggestion; bad values name the parameter.
    """
    p = Path(path)
    try:
        data = read_json_or_toml(p)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"config file {p}: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(
            f"config file {p}: the top level must be an object of configuration keys, "
            f"got {type(data).__name__}"
        )
    try:
        return SimConfig.preset(preset, **data)
    except ValidationError as exc:
        raise ConfigError(f"config file {p}: {_explain(exc, SimConfig)}") from exc
