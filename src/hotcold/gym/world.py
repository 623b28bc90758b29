"""The environment's configuration, spaces and state: one engine configuration, N robots.

:func:`env_config` builds the engine's ``SimConfig`` of an environment (the open field or the
testbed's hall, a radio model, σ, speeds, a fading schedule) and :class:`EnvWorld` packs it
once into the engine's stage records (``hotcold.sim.engine``'s own packing), holds the state
of N robots' episodes, and steps them through the compiled stages
(``hotcold.gym.kernel``). The single environment is N = 1; the vector environment is N.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces
from pydantic import ValidationError

from hotcold.errors import ConfigError
from hotcold.gym import kernel as GK
from hotcold.registry import CYCLE_ORDERS
from hotcold.safety import pack_safety_state
from hotcold.sim.config import SimConfig, _merge, explain_validation
from hotcold.sim.engine import PackedWorld
from hotcold.sim.metrics import METRICS_DTYPE
from hotcold.sim.motion import ROBOT_DTYPE

__all__ = [
    "HALL_START_OFFSET_M",
    "SEED_LIMIT",
    "EnvWorld",
    "env_config",
    "next_episode_seed",
    "validate_seed",
]

#: engine seeds are integers in [0, 2**63)
SEED_LIMIT = 2**63
#: in the hall, the robot starts this far from the target's start (+y)
HALL_START_OFFSET_M = 10.0
WORLDS = ("open", "hall")


def env_config(
    config: SimConfig | dict | None = None,
    *,
    world: str = "open",
    radio_model: str | None = None,
    sigma_db: float | None = None,
    sigma_schedule: list | None = None,
    robot_speed_kmh: float | None = None,
    target_speed_kmh: float | None = None,
    cycles: int | None = None,
) -> SimConfig:
    """The engine configuration of an environment: ``config`` (a ``SimConfig``, a mapping of
    its fields, or ``None``: the ``paper`` preset) with the shortcuts applied. ``world``:
    ``open`` (the configuration's own world) or ``hall``: the testbed's hall (35 m × 40 m of
    walls, as the arena, ``hotcold.testbed.scenarios``), the paper's ultrasonic avoidance
    rule, the robot starting ``HALL_START_OFFSET_M`` from the target's start."""
    if config is None:
        config = SimConfig.paper()
    elif isinstance(config, dict):
        try:
            config = SimConfig.model_validate(config)
        except ValidationError as exc:  # named by field
            raise ConfigError(f"config: {explain_validation(exc, SimConfig)}") from None
    elif not isinstance(config, SimConfig):
        raise ConfigError(f"config: expected a SimConfig, a mapping or None, got {config!r}")
    if world not in WORLDS:
        raise ConfigError(f"world: must be one of {', '.join(WORLDS)}, got {world!r}")
    over: dict[str, Any] = {}
    radio: dict[str, Any] = {}
    if radio_model is not None:
        radio["model"] = radio_model
    if sigma_db is not None:
        radio["sigma_db"] = sigma_db
    if sigma_schedule is not None:
        radio["sigma_schedule"] = sigma_schedule
    if radio:
        over["radio"] = radio
    if robot_speed_kmh is not None:
        over["robot"] = {"speed_kmh": robot_speed_kmh}
    if target_speed_kmh is not None:
        over["mobility"] = {"speed_kmh": target_speed_kmh}
    if cycles is not None:
        over["cycles"] = cycles
    if world == "hall":
        from hotcold.testbed.scenarios import hall_overrides

        over = _merge(hall_overrides(HALL_START_OFFSET_M), over)
    # the configuration's follower is not used: the agent decides (one antenna, no
    # follower's options); only the halt distance is read, for the reward's halt bonus
    if not over:
        return config
    try:
        return config.with_(**over)
    except ValidationError as exc:  # a shortcut's value, named by its field
        raise ConfigError(explain_validation(exc, SimConfig)) from None


def validate_seed(seed: Any, what: str = "seed") -> int:
    """An engine seed: an integer in [0, 2**63)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ConfigError(f"{what}: expected an integer in [0, 2**63), got {seed!r}")
    if not 0 <= int(seed) < SEED_LIMIT:
        raise ConfigError(f"{what}: expected an integer in [0, 2**63), got {seed}")
    return int(seed)


def next_episode_seed(rng: np.random.Generator) -> int:
    """The engine seed of an episode started by ``reset()`` without a seed: drawn from the
    environment's own generator (``np_random``), so a seeded environment's later episodes
    are reproducible too."""
    return int(rng.integers(0, SEED_LIMIT, dtype=np.int64))


class EnvWorld:
    """One configuration's records and the episodes of ``n`` robots in it."""

    def __init__(self, cfg: SimConfig, n: int, *, window: int, halt_bonus: float) -> None:
        if isinstance(window, bool) or not isinstance(window, (int, np.integer)):
            raise ConfigError(f"window: expected an integer >= 1, got {window!r}")
        if not 1 <= window <= 4096:
            raise ConfigError(f"window: readings kept must be in [1, 4096], got {window}")
        if not (isinstance(halt_bonus, (int, float)) and math.isfinite(halt_bonus)):
            raise ConfigError(f"halt_bonus: expected a finite number, got {halt_bonus!r}")
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ConfigError(f"num_envs: expected an integer >= 1, got {n!r}")
        from hotcold.radio_models import get_radio_model

        if get_radio_model(cfg.radio.model).compiled:
            raise ConfigError(
                f"radio.model {cfg.radio.model!r}: the Gymnasium environment takes "
                "log-distance radio models only (its compiled step has the one radio stage)"
            )
        self.cfg = cfg
        self.n = int(n)
        self.window = int(window)
        # the engine's own packing of a configuration into its stages' records (one block of
        # one setting), so the environment runs on exactly the records a run of the engine has
        packed = PackedWorld([cfg], [0])
        # one-record arrays (the compiled steps read record 0)
        self.radio = packed.radio
        self.safety = packed.safety
        self.drive = packed.drive
        self.metrics_params = packed.metrics
        self.mobility = packed.mobility
        self.script = packed.script
        self.segments = packed.segments
        self.in_world = bool(packed.in_world)
        link = cfg.radio.link_budget()
        self.setting = np.zeros(1, dtype=GK.SETTING_DTYPE)
        s = self.setting[0]
        s["cycles"] = cfg.cycles
        s["target_first"] = int(packed.order[0] == CYCLE_ORDERS["target_moves_first"])
        s["world"] = int(self.in_world)
        s["start_x"], s["start_y"] = packed.start[0]
        h = packed.heading[0]
        s["start_heading"] = h
        s["start_cos"] = np.cos(h)  # as the engine sets a robot's start
        s["start_sin"] = np.sin(h)
        s["target_x"], s["target_y"] = packed.target_start
        s["lost_dbm"] = link.sensitivity_dbm
        s["halt_distance_m"] = cfg.policy.halt_distance(link)
        s["halt_bonus"] = float(halt_bonus)
        s["range_fill_m"] = cfg.robot.geometry.sensor_range_m
        self.link = link
        # the episodes' state
        self.envs = np.zeros(n, dtype=GK.ENV_DTYPE)
        self.robots = np.zeros(n, dtype=ROBOT_DTYPE)
        self.stages = pack_safety_state(n)  # the safety stage's state of each robot
        self.metrics = np.zeros(n, dtype=METRICS_DTYPE)
        self.tstate = np.zeros((n, 8))
        self.rssi = np.zeros((n, self.window))
        self.lost = np.ones((n, self.window), dtype=np.int8)
        self.rewards = np.zeros(n)
        self.truncated = np.zeros(n, dtype=np.bool_)
        self.moved = np.zeros(n, dtype=np.bool_)
        self.avoidances = np.zeros(n, dtype=np.int64)
        self.all_active = np.ones(n, dtype=np.bool_)
        self._columns()

    # -- spaces ------------------------------------------------------------------------
    def observation_space(self) -> spaces.Dict:
        """What one robot has (docs/gym.md): its last ``window`` readings [dBm] (oldest
        first; a lost one shows the sensitivity) with their lost-packet mask, its odometry
        pose ``(x [m], y [m], heading [rad])``, whether a turn or avoidance manoeuvre is in
        progress, and in a world its two ultrasonic ranges [m]."""
        w = self.window
        parts: dict[str, spaces.Space] = {
            "rssi_dbm": spaces.Box(-np.inf, np.inf, (w,), np.float64),
            "lost": spaces.MultiBinary(w),
            "pose": spaces.Box(
                np.array([-np.inf, -np.inf, 0.0]),
                np.array([np.inf, np.inf, 2 * math.pi]),
                dtype=np.float64,
            ),
            "turning": spaces.MultiBinary(1),
        }
        if self.in_world:
            fill = float(self.setting[0]["range_fill_m"])
            parts["ranges_m"] = spaces.Box(0.0, fill, (2,), np.float64)
        return spaces.Dict(parts)

    @staticmethod
    def action_space() -> spaces.Box:
        """``(move, turn)``: drive this cycle when ``move > 0`` (else stand: a halt), and
        turn the heading by ``turn`` [rad] (a turn beyond the free-turn angle takes the
        robot's turn time)."""
        return spaces.Box(np.array([-1.0, -math.pi]), np.array([1.0, math.pi]), dtype=np.float64)

    # -- episodes ----------------------------------------------------------------------
    def reset(self, which: np.ndarray, seeds: np.ndarray) -> None:
        GK.reset_envs(
            np.asarray(which, dtype=np.int64),
            np.asarray(seeds, dtype=np.int64),
            self.setting,
            self.radio,
            self.drive,
            self.metrics_params,
            self.mobility,
            self.script,
            self.segments,
            self.envs,
            self.robots,
            self.stages,
            self.metrics,
            self.tstate,
            self.rssi,
            self.lost,
        )

    def step(self, actions: np.ndarray, active: np.ndarray | None = None) -> None:
        GK.step_envs(
            actions,
            self.all_active if active is None else active,
            self.setting,
            self.radio,
            self.safety,
            self.drive,
            self.metrics_params,
            self.mobility,
            self.script,
            self.segments,
            self.envs,
            self.robots,
            self.stages,
            self.metrics,
            self.tstate,
            self.rssi,
            self.lost,
            self.rewards,
            self.truncated,
            self.moved,
            self.avoidances,
        )

    def actions(self, action: Any, shape: tuple[int, ...]) -> np.ndarray:
        """``action`` as a float64 array of ``shape``, refused with a clear error when it
        has another shape or a value that is not finite."""
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ConfigError(f"action: expected numbers (move, turn), got {action!r}") from None
        if a.shape != shape:
            raise ConfigError(f"action: expected shape {shape} (move, turn), got {a.shape}")
        if not np.isfinite(a).all():
            raise ConfigError(f"action: every value must be finite, got {action!r}")
        return a.reshape(-1, 2)

    # -- what the robots see, and the truth --------------------------------------------
    # every field of these records is 8 bytes wide: each record array is also a [n, fields]
    # array of float64 (and of int64), read by column without a record access per field
    def _columns(self) -> None:
        def cols(a: np.ndarray, names: tuple[str, ...]) -> dict[str, int]:
            fields = a.dtype.names
            assert a.dtype.itemsize == 8 * len(fields)  # noqa: S101 - the layout this relies on
            return {n: fields.index(n) for n in names}

        n = self.n
        self._rf = self.robots.view(np.float64).reshape(n, -1)
        self._ri = self.robots.view(np.int64).reshape(n, -1)
        self._ef = self.envs.view(np.float64).reshape(n, -1)
        self._ei = self.envs.view(np.int64).reshape(n, -1)
        self._mf = self.metrics.view(np.float64).reshape(n, -1)
        self._mi = self.metrics.view(np.int64).reshape(n, -1)
        self._si = self.stages.view(np.int64).reshape(n, -1)
        r = cols(self.robots, ("x", "y", "heading", "turn_left"))
        self._avoidances_col = cols(self.stages, ("avoidances",))["avoidances"]
        e = cols(self.envs, ("k", "target_x", "target_y", "distance_m", "left_m", "right_m"))
        m = cols(self.metrics, ("sum_distance_m", "cycles_in_range", "cycles_in_halt"))
        assert (r["x"], r["y"], r["heading"]) == (0, 1, 2)  # noqa: S101 - the pose's columns
        assert e["target_y"] == e["target_x"] + 1 and e["right_m"] == e["left_m"] + 1  # noqa: S101
        self._cols = {**r, **e, **m}

    def observation(self, rows: slice | int) -> dict[str, np.ndarray]:
        """The observation of robots ``rows`` (copies)."""
        c = self._cols
        out = {
            "rssi_dbm": self.rssi[rows].copy(),
            "lost": self.lost[rows].copy(),
            "pose": self._rf[rows, 0:3].copy(),
            "turning": (self._ri[rows, c["turn_left"] : c["turn_left"] + 1] > 0).astype(np.int8),
        }
        if self.in_world:
            out["ranges_m"] = self._ef[rows, c["left_m"] : c["left_m"] + 2].copy()
        return out

    def info(self, rows: slice | int) -> dict[str, Any]:
        """The paper's KPIs so far and the truth of robots ``rows`` (never observed):
        ``avg_distance_m`` (over the cycles booked; at the end of an episode exactly the
        engine's), ``cycles_in_range``, ``cycles_in_halt``, ``distance_m`` and
        ``target_xy`` at the start of the current ``cycle``; arrays for a slice of robots,
        Python numbers for one."""
        c = self._cols
        k = self._ei[rows, c["k"]]
        booked = np.minimum(k + 1, self.cfg.cycles)
        out = {
            "cycle": k,
            "distance_m": self._ef[rows, c["distance_m"]],
            "target_xy": self._ef[rows, c["target_x"] : c["target_x"] + 2].copy(),
            "avg_distance_m": self._mf[rows, c["sum_distance_m"]] / booked,
            "cycles_in_range": self._mi[rows, c["cycles_in_range"]],
            "cycles_in_halt": self._mi[rows, c["cycles_in_halt"]],
            "avoidances": self._si[rows, self._avoidances_col],
        }
        if isinstance(rows, slice):
            return {key: (v.copy() if key != "target_xy" else v) for key, v in out.items()}
        return {key: (v if key == "target_xy" else v.item()) for key, v in out.items()}
