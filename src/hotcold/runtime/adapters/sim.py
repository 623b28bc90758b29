"""Simulated adapters: a drive with the testbed robot's kinematics, the project's radio model
and range sensors, all on one simulated world (``SimWorld``).

In a configuration with walls (``SimConfig.world``, ``hotcold.world``) the world's own
compiled stages are used: the ultrasonic ranges are ``hotcold.world.ultrasonic_ranges`` on
the compiled wall segments and the robot's geometry (``robot.geometry``), every translation
of the robot's disc is cut at its first contact with a wall (``hotcold.world.free_distance``)
and a reading loses ``radio.wall_loss_db`` per wall between robot and target
(``hotcold.radio.through_walls``, inside ``hotcold.radio.sample``); with
``radio.interference`` on, the Wi-Fi interference draws come from the run's interference
stream, as in the engine. Without walls the robot is in an open field and both
sensors see nothing (NaN).

The world is the simulator's, not a copy: the target moves by ``hotcold.mobility``
(``advance_target``, the run's counter-based mobility stream), each broadcast is sampled by
the compiled radio stage ``hotcold.radio.sample`` with fading draw ``j`` of the run's
fading stream (``hotcold.rng``), and the robot starts where the batch engine starts it. A
runtime driving the simulated adapters with the same configuration and seed therefore gets
the very readings the batch engine's run gets, as long as the robot is where the engine's
robot is (the tests check this, cycle by cycle).

Kinematics (``SimDrive``): forward at ``speed_mps``; rotation in place at
``rotation_rate_rad_s`` (derived from the time a direction change takes: the testbed robot
needs 2.5 s per stop–rotate–start of φ = 137°, its wheels 17.5 cm apart each moving at
ω·b/2); reversal at ``reverse_speed_mps``. Its odometry is exact (it is the truth).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hotcold.errors import ConfigError
from hotcold.policies.controller import Pose
from hotcold.radio import pack_radio, sample
from hotcold.rng import STREAM_FADING, STREAM_INTERFERENCE, STREAM_MOBILITY, normal, stream_key
from hotcold.runtime.protocols import Reading
from hotcold.world.geometry import free_distance, ultrasonic_ranges, walls_crossed

__all__ = [
    "TESTBED_TRACK_WIDTH_M",
    "TESTBED_TURN_S",
    "SimDrive",
    "SimRadio",
    "SimRangers",
    "SimWorld",
    "rotation_rate",
]

TESTBED_TURN_S = 2.5  # [s] a stop–rotate–start of the testbed robot (section 5.2.2)
TESTBED_TRACK_WIDTH_M = 0.175  # [m] its track width
TWO_PI = 2.0 * math.pi
_EPS_S = 1e-9  # a motion within this of its end time is done


def rotation_rate(turn_time_s: float = TESTBED_TURN_S, angle_rad: float = math.radians(137.0)):
    """The rotation rate [rad/s] at which a direction change of ``angle_rad`` takes
    ``turn_time_s`` (0 s: instant turns, an infinite rate)."""
    if not (math.isfinite(turn_time_s) and turn_time_s >= 0):
        raise ConfigError(f"turn_time_s: must be a time >= 0 s, got {turn_time_s!r}")
    if turn_time_s == 0:
        return math.inf
    return abs(angle_rad) / turn_time_s


class SimDrive:
    """A differential drive in the plane (``Drive`` and ``Odometry``), on a clock."""

    def __init__(
        self,
        clock,
        *,
        speed_mps: float = 10.0 / 3.6,
        rotation_rate_rad_s: float | None = None,
        reverse_speed_mps: float = 0.2,
        track_width_m: float = TESTBED_TRACK_WIDTH_M,
        x: float = 0.0,
        y: float = 0.0,
        heading: float = 0.0,
        walls: np.ndarray | None = None,
        radius_m: float = 0.135,
    ) -> None:
        rate = rotation_rate() if rotation_rate_rad_s is None else rotation_rate_rad_s
        for name, v in (
            ("speed_mps", speed_mps),
            ("reverse_speed_mps", reverse_speed_mps),
            ("track_width_m", track_width_m),
        ):
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{name}: must be a positive finite number, got {v!r}")
        if not rate > 0:
            raise ConfigError(f"rotation_rate_rad_s: must be positive, got {rate!r}")
        self.clock = clock
        self.max_speed_mps = speed_mps
        self.rotation_rate_rad_s = rate
        self.reverse_speed_mps = reverse_speed_mps
        self.track_width_m = track_width_m
        self.x = float(x)
        self.y = float(y)
        self.heading = float(heading) % TWO_PI
        self._mode = "stand"  # stand, forward, rotate, reverse
        self._t = clock.now()  # time up to which the pose is integrated
        self._speed = 0.0
        self._left = 0.0  # rotation [rad, signed] or reversal [m] left
        self.commands: list[tuple[float, str, float]] = []  # (time, command, value)
        self.closed = False
        # walls [n, 4] (hotcold.world.compile_world) that stop the robot's disc
        self.walls = np.zeros((0, 4)) if walls is None else np.asarray(walls, dtype=float)
        self.radius_m = radius_m
        self.contacts = 0  # translations cut short by a wall

    @property
    def wheel_speed_rotating_mps(self) -> float:
        """Each wheel's speed while rotating in place: ω·b/2."""
        return self.rotation_rate_rad_s * self.track_width_m / 2.0

    def _advance(self) -> None:
        now = self.clock.now()
        dt = now - self._t
        self._t = now
        if dt <= 0:
            return
        if self._mode == "forward":
            self._translate(self._speed * dt, 1.0)
        elif self._mode == "rotate":
            step = self.rotation_rate_rad_s * dt
            if step >= abs(self._left) - _EPS_S * self.rotation_rate_rad_s:
                self.heading = (self.heading + self._left) % TWO_PI
                self._left = 0.0
                self._mode = "stand"
            else:
                d = math.copysign(step, self._left)
                self.heading = (self.heading + d) % TWO_PI
                self._left -= d
        elif self._mode == "reverse":
            step = self.reverse_speed_mps * dt
            if step >= self._left - _EPS_S * self.reverse_speed_mps:
                step = self._left
                self._mode = "stand"
            if self._translate(step, -1.0) < step:  # backed into a wall: the reversal ends
                self._mode = "stand"
            self._left -= step

    def _translate(self, dist: float, sense: float) -> float:
        """Move ``dist`` along (``sense`` +1) or against (-1) the heading, up to the first
        contact with a wall; return the distance moved."""
        c = sense * math.cos(self.heading)
        s = sense * math.sin(self.heading)
        if self.walls.shape[0] > 0:
            free = free_distance(self.walls, self.x, self.y, c, s, self.radius_m, dist)
            if free < dist:
                self.contacts += 1
                dist = free
        self.x += dist * c
        self.y += dist * s
        return dist

    def _command(self, name: str, value: float) -> None:
        if self.closed:
            raise ConfigError("the simulated drive is closed")
        if not math.isfinite(value):
            raise ConfigError(f"{name}: expected a finite value, got {value!r}")
        self._advance()
        self.commands.append((self.clock.now(), name, value))

    def forward(self, speed_mps: float) -> None:
        self._command("forward", speed_mps)
        if not 0 < speed_mps <= self.max_speed_mps * (1 + 1e-12):
            raise ConfigError(
                f"speed_mps: must be in (0, {self.max_speed_mps:g}] m/s, got {speed_mps!r}"
            )
        self._mode = "forward"
        self._speed = speed_mps

    def rotate(self, angle_rad: float) -> None:
        self._command("rotate", angle_rad)
        if math.isinf(self.rotation_rate_rad_s):
            self.heading = (self.heading + angle_rad) % TWO_PI
            self._mode = "stand"
            return
        self._mode = "rotate" if angle_rad != 0 else "stand"
        self._left = angle_rad

    def reverse(self, distance_m: float) -> None:
        self._command("reverse", distance_m)
        if distance_m < 0:
            raise ConfigError(f"distance_m: must be >= 0, got {distance_m!r}")
        self._mode = "reverse" if distance_m > 0 else "stand"
        self._left = distance_m

    def stop(self) -> None:
        self._advance()
        self.commands.append((self.clock.now(), "stop", 0.0))
        self._mode = "stand"
        self._left = 0.0

    def busy(self) -> bool:
        self._advance()
        return self._mode in ("rotate", "reverse")

    def moving(self) -> bool:
        """Whether the wheels turn (any motion, forward driving included)."""
        self._advance()
        return self._mode != "stand"

    def pose(self) -> Pose:
        self._advance()
        return Pose(self.x, self.y, self.heading)

    def close(self) -> None:
        self.closed = True


@njit(cache=True, nogil=True, error_model="numpy")
def _sample_reading(radio, walls, rx: float, ry: float, tx: float, ty: float, key, ikey, j: int):
    """Broadcast ``j``'s reading of a robot at ``(rx, ry)`` from a target at ``(tx, ty)``:
    the radio stage with fading draw ``j`` of stream ``key``, the walls between them and
    the interference draws ``j`` of stream ``ikey`` (as the engine)."""
    rad = radio[0]
    nw = 0
    if rad.wall_loss_db > 0.0 and walls.shape[0] > 0:
        nw = walls_crossed(walls, rx, ry, tx, ty)
    return sample(rad, math.hypot(rx - tx, ry - ty), normal(key, j), nw, rx, ry, ikey, j)


_READINGS: dict[str, tuple[object, object]] = {}


def _reading_function(model_name: str):
    """:func:`_sample_reading`, or for a compiled radio model its copy on that model's
    radio stage (``hotcold.policies.codegen.radio_sample``; compiled once per process)."""
    from hotcold.radio_models import get_radio_model

    if not get_radio_model(model_name).compiled:
        return _sample_reading
    from hotcold.policies.codegen import bind, radio_sample

    stage = radio_sample(model_name)
    known = _READINGS.get(model_name)
    if known is None or known[0] is not stage:
        owner = f"radio_{model_name}"
        fn = njit(nogil=True, error_model="numpy")(
            bind(_sample_reading.py_func, owner, sample=stage)
        )
        known = _READINGS[model_name] = (stage, fn)
    return known[1]


class SimWorld:
    """The simulated world of a follow: a ``SimConfig``'s target, radio and robot start for
    one ``seed``, on a clock whose start is cycle 0.

    ``drive``: the world's robot (a :class:`SimDrive` built from the configuration unless
    given). ``target(t)``: the target's position at time ``t`` (positions at the start of
    each cycle, as the engine's); ``distance(t)``: the true robot–target distance.
    """

    def __init__(self, config, seed: int, clock, *, drive: SimDrive | None = None) -> None:
        from hotcold.mobility import (
            advance_target,
            initial_target_state,
            pack_mobility,
            script_array,
            start_position,
        )

        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
            raise ConfigError(f"seed: must be an integer in [0, 2**63), got {seed!r}")
        self.config = config
        self.seed = seed
        self.clock = clock
        self.t0 = clock.now()
        self.period_s = config.cycle_s
        w = config
        self._advance_target = advance_target
        self._mob = pack_mobility(
            w.mobility, width=w.arena.width_m, height=w.arena.height_m, cycle_s=w.cycle_s
        )[()]
        self._script = script_array(w.mobility)
        start = start_position(w.mobility, width=w.arena.width_m, height=w.arena.height_m)
        self._tstate = initial_target_state(start, 1)[0]
        self._mkey = np.uint64(stream_key(seed, STREAM_MOBILITY))
        self._fkey = np.uint64(stream_key(seed, STREAM_FADING))
        self._ikey = np.uint64(stream_key(seed, STREAM_INTERFERENCE))
        self._chunk = 256
        #: the target's positions, one array per chunk of cycles: ``_targets[i][r]`` is cycle
        #: ``i * _chunk + r`` (its last row, the next chunk's first, is not used). Every chunk
        #: made is kept (16 bytes a cycle, 115 KiB an hour at 0.5 s): callers on several
        #: threads ask at times read a little apart, and one whose time was read before
        #: another's crossed into a new chunk must still get its cycle
        self._targets: list[np.ndarray] = []
        self.link = config.radio.link_budget()
        self.radio = pack_radio(config.radio, self.link)[None]
        self._sample = _reading_function(config.radio.model)
        r = config.robot
        rx, ry = config.robot_start()
        heading = math.radians(r.start_heading_deg) % TWO_PI
        self.geometry = r.geometry
        if getattr(config, "world", None) is not None:
            from hotcold.world import compile_world

            self.walls = compile_world(config.world)
        else:
            self.walls = np.zeros((0, 4))
        if drive is None:
            turn_s = r.turn_cycles * config.cycle_s
            drive = SimDrive(
                clock,
                speed_mps=r.speed_kmh / 3.6,
                rotation_rate_rad_s=rotation_rate(
                    turn_s, math.radians(getattr(config.policy, "phi_deg", 137.0))
                ),
                x=rx,
                y=ry,
                heading=heading,
                walls=self.walls,
                radius_m=r.geometry.radius_m,
            )
        self.drive = drive
        self.target_first = config.cycle_order == "target_moves_first"

    def cycle(self, t: float) -> int:
        """The cycle that time ``t`` falls in."""
        return max(0, int(math.floor((t - self.t0) / self.period_s + 1e-9)))

    def target_at_cycle(self, k: int) -> tuple[float, float]:
        """The target's position at the start of cycle ``k >= 0`` (any order)."""
        if k < 0:
            raise ConfigError(f"cycle {k}: cycles start at 0")
        i, r = divmod(k, self._chunk)
        while len(self._targets) <= i:  # the walk goes on, chunk by chunk, from where it is
            out = np.empty((self._chunk + 1, 2))
            start = len(self._targets) * self._chunk
            self._advance_target(
                self._mob, self._script, self._mkey, self._tstate, start, self._chunk, out
            )
            self._targets.append(out)
        row = self._targets[i][r]
        return float(row[0]), float(row[1])

    def target(self, t: float) -> tuple[float, float]:
        return self.target_at_cycle(self.cycle(t))

    def distance(self, t: float | None = None) -> float:
        t = self.clock.now() if t is None else t
        tx, ty = self.target(t)
        p = self.drive.pose()
        return math.hypot(p.x - tx, p.y - ty)

    def reading(self, j: int) -> tuple[float, bool]:
        """Broadcast ``j``'s reading where the robot is now: ``(dBm, received)``."""
        tx, ty = self.target_at_cycle(j + 1 if self.target_first else j)
        p = self.drive.pose()
        value, valid = self._sample(
            self.radio, self.walls, p.x, p.y, tx, ty, self._fkey, self._ikey, j
        )
        return float(value), bool(valid)

    def rangers(self) -> SimRangers:
        """The robot's two ultrasonic sensors in this world (open field: NaN)."""
        if self.walls.shape[0] == 0:
            return SimRangers(self.drive)
        g = self.geometry
        walls = self.walls
        half = math.radians(g.sensor_half_angle_deg)

        def sensor(x: float, y: float, heading: float) -> tuple[float, float]:
            return ultrasonic_ranges(
                walls,
                x,
                y,
                heading,
                g.sensor_forward_m,
                g.sensor_lateral_m,
                half,
                g.sensor_range_m,
            )

        return SimRangers(self.drive, sensor)


class SimRadio:
    """The RSSI source of a simulated world: one broadcast per period, at the start of each
    cycle; a broadcast lost below the sensitivity comes as a reading of ``None``."""

    def __init__(self, world: SimWorld) -> None:
        self.world = world
        self._next = 0  # the next broadcast to deliver
        self.closed = False

    def poll(self, now_s: float) -> list[Reading]:
        w = self.world
        out = []
        while w.t0 + self._next * w.period_s <= now_s + 1e-9:
            j = self._next
            value, valid = w.reading(j)
            out.append(Reading(w.t0 + j * w.period_s, value if valid else None, j))
            self._next += 1
        return out

    def close(self) -> None:
        self.closed = True


class SimRangers:
    """The two ultrasonic range sensors of the simulated robot.

    ``sensor``: a function ``(x, y, heading) -> (left_m, right_m)`` from the world's walls;
    without one the robot is in an open field and both sensors see nothing (NaN).
    """

    def __init__(self, drive: SimDrive, sensor=None) -> None:
        self.drive = drive
        self.sensor = sensor

    def ranges(self) -> tuple[float, float]:
        if self.sensor is None:
            return math.nan, math.nan
        p = self.drive.pose()
        left, right = self.sensor(p.x, p.y, p.heading)
        return float(left), float(right)
