"""The paper's experimental testbed (section 5.2.2) as configurations of the one engine.

The hall: a closed sports facility of 35 m × 40 m, the origin (0, 0) at its top-left corner,
x along the 35 m side and y along the 40 m side (the second interferer stands at the far
corner (35, 40)). Angles are measured from the +x axis towards +y, as everywhere in the
project: scenario 1's robot at (30, 35) facing 50° faces straight away from its target at
(5, 5) (the direction to the target is 230°).

Settings from the paper: robot 10 km/h, target walking at 5 km/h, Hot-Cold with SWS 4 and
φ 137°, a direction change (stop-rotate-start) of 2.5 s (5 cycles of 0.5 s), four
iterations of 60 s (120 cycles), the 802.15.4 link on channel 17 (2435 MHz).

Not given by the paper, chosen here and said so in the docs: the shadowing of the hall
(``HALL_SIGMA_DB``), the halt distance (``HALT_DISTANCE_M``, the simulations' 3 m), what a
lost broadcast does (``ON_SIGNAL_LOSS``: the robot drives on), and the end of scenario 2
(``SCENARIO2_DESTINATIONS``).

Scenarios (the target's timed waypoints; the engine's ``scripted`` mobility):

1. control: the target stands at (5, 5); the robot starts at (30, 35) heading 50°.
2. straight line: the target walks from (5, 5) and reaches its destination at 28 s; the
   robot starts at (30, 5) heading 0°. The paper prints the destination (50, 35), which lies
   15 m outside the 35 m wide hall and is 54.1 m from (5, 5): 6.96 km/h, not the 5 km/h the
   paper gives. (30, 35) lies in the hall, 39.05 m from (5, 5): 5.02 km/h in 28 s. The
   default (``corrected``) reads the destination as (30, 35); ``clipped`` keeps the printed
   line and speed, and stops the target where the line meets the hall's wall, (35, 25), at
   18.67 s.
3. zigzag: from (5, 5), (5, 11.5) at 10 s, (30, 25) 20 s later (at 30 s), (5, 35) 20.5 s
   later (at 50.5 s), where the target stays for the remaining 9.5 s; the robot starts at
   (30, 5) heading 0°.

Noise levels: ``normal`` (shadowing only) and ``elevated`` (plus the Wi-Fi interferers of
``hotcold.interference`` with their defaults: the paper's two devices).

Presets: ``paper`` (Algorithm 1, the avoidance rule of the paper's text, halting within 3 m)
and ``prototype`` (the authors' program, ``SimConfig.prototype``: window medians, readings
while turning clear the window, a stop above -50 dBm, its own avoidance). Either way the
robot is "at the target" once within ``HALT_DISTANCE_M`` of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from hotcold.errors import ConfigError

__all__ = [
    "CYCLE_S",
    "HALL_HEIGHT_M",
    "HALL_SIGMA_DB",
    "HALL_WIDTH_M",
    "HALT_DISTANCE_M",
    "ITERATION_S",
    "NOISE_LEVELS",
    "SCENARIOS",
    "SCENARIO2_DESTINATIONS",
    "TESTBED_PRESETS",
    "Scenario",
    "hall_overrides",
    "scenario",
    "scenario_config",
]

HALL_WIDTH_M = 35.0  # along x
HALL_HEIGHT_M = 40.0  # along y
CYCLE_S = 0.5  # one broadcast every 0.5 s (the paper)
ITERATION_S = 60.0  # each iteration lasts 60 s (the paper)
ROBOT_SPEED_KMH = 10.0
TARGET_SPEED_KMH = 5.0
TURN_S = 2.5  # a direction change, stop-rotate-start, takes 2.5 s on average (the paper)
SWS = 4
PHI_DEG = 137.0
LINK_FREQUENCY_HZ = 2.435e9  # IEEE 802.15.4 channel 17 (the paper)
#: shadowing of the hall [dB] (not given by the paper; indoor log-normal shadowing of a few
#: dB; the paper finds tracking effective for σ below 5)
HALL_SIGMA_DB = 3.0
#: within this distance the robot has reached its target [m] (the paper's simulations)
HALT_DISTANCE_M = 3.0
#: a lost broadcast leaves the robot driving on (the robot's motors do not wait for a
#: packet; the authors' program drives forward until a behaviour of higher priority acts)
ON_SIGNAL_LOSS = "continue"

NOISE_LEVELS = ("normal", "elevated")
#: the robot's program: the paper's (Algorithm 1 with the avoidance of section 5.2.1), or the
#: authors' published program (``SimConfig.prototype``, PROTOTYPE.md)
TESTBED_PRESETS = ("paper", "prototype")
#: scenario 2's end point: read as (30, 35), or the printed (50, 35) clipped at the wall
SCENARIO2_DESTINATIONS = ("corrected", "clipped")


@dataclass(frozen=True)
class Scenario:
    """One of the paper's scenarios: the target's timed waypoints and the robot's start."""

    number: int
    name: str
    waypoints: tuple[tuple[float, float, float], ...]  # (t [s], x [m], y [m])
    robot_start: tuple[float, float]
    robot_heading_deg: float
    note: str = ""

    @property
    def target_start(self) -> tuple[float, float]:
        return self.waypoints[0][1], self.waypoints[0][2]


def _scenario2(destination: str) -> Scenario:
    if destination == "corrected":
        return Scenario(
            2,
            "straight line",
            ((0.0, 5.0, 5.0), (28.0, 30.0, 35.0)),
            (30.0, 5.0),
            0.0,
            note="the paper's destination (50, 35) lies outside the 35 m x 40 m hall; read "
            "as (30, 35), which the target reaches at 28 s walking 5.02 km/h (the paper's "
            "5 km/h)",
        )
    # the printed line (5, 5) -> (50, 35) in 28 s, stopped where it meets the wall x = 35
    t_wall = 28.0 * (HALL_WIDTH_M - 5.0) / (50.0 - 5.0)
    y_wall = 5.0 + (35.0 - 5.0) * (HALL_WIDTH_M - 5.0) / (50.0 - 5.0)
    return Scenario(
        2,
        "straight line",
        ((0.0, 5.0, 5.0), (t_wall, HALL_WIDTH_M, y_wall)),
        (30.0, 5.0),
        0.0,
        note=f"the paper's line to (50, 35) at its speed (6.96 km/h), stopped at the hall's "
        f"wall ({HALL_WIDTH_M:g}, {y_wall:g}) at {t_wall:.2f} s",
    )


def scenario(number: int, *, scenario2_destination: str = "corrected") -> Scenario:
    """Scenario ``number`` (1, 2 or 3) of the paper."""
    if number == 1:
        return Scenario(1, "static target", ((0.0, 5.0, 5.0),), (30.0, 35.0), 50.0)
    if number == 2:
        if scenario2_destination not in SCENARIO2_DESTINATIONS:
            raise ConfigError(
                f"scenario2_destination: {scenario2_destination!r} is not one of "
                f"{', '.join(SCENARIO2_DESTINATIONS)}"
            )
        return _scenario2(scenario2_destination)
    if number == 3:
        return Scenario(
            3,
            "zigzag",
            ((0.0, 5.0, 5.0), (10.0, 5.0, 11.5), (30.0, 30.0, 25.0), (50.5, 5.0, 35.0)),
            (30.0, 5.0),
            0.0,
        )
    raise ConfigError(f"scenario: must be 1, 2 or 3, got {number!r}")


SCENARIOS = (1, 2, 3)


def hall_overrides(start_offset_m: float = 10.0) -> dict[str, Any]:
    """Configuration overrides of the testbed's hall as a world for any target: its four
    walls, as the arena (a target on random waypoints stays inside), the paper's ultrasonic
    avoidance rule (section 5.2.1), and the robot starting ``start_offset_m`` from the
    target's start (+y)."""
    return {
        "arena": {"width_m": HALL_WIDTH_M, "height_m": HALL_HEIGHT_M},
        "world": {"hall": {"width_m": HALL_WIDTH_M, "height_m": HALL_HEIGHT_M}},
        "robot": {"safety": "ultrasonic", "start_offset": (0.0, start_offset_m)},
    }


def scenario_config(
    number: int,
    noise: Literal["normal", "elevated"] | str,
    *,
    preset: str = "paper",
    sigma_db: float = HALL_SIGMA_DB,
    scenario2_destination: str = "corrected",
    **overrides: Any,
):
    """The ``SimConfig`` of scenario ``number`` under ``noise`` (``normal``/``elevated``):
    the hall (its walls, and as the arena), the robot's ultrasonic obstacle avoidance
    (section 5.2.1), the scenario's scripted target and robot start, the paper's robot and
    Hot-Cold settings, and for ``elevated`` the Wi-Fi interference model."""
    from hotcold.sim.config import SimConfig, _merge

    if preset not in TESTBED_PRESETS:
        raise ConfigError(f"preset: must be one of {', '.join(TESTBED_PRESETS)}, got {preset!r}")
    if noise not in NOISE_LEVELS:
        raise ConfigError(f"noise: must be one of {', '.join(NOISE_LEVELS)}, got {noise!r}")
    sc = scenario(number, scenario2_destination=scenario2_destination)
    base: dict[str, Any] = {
        "cycles": round(ITERATION_S / CYCLE_S),
        "cycle_s": CYCLE_S,
        "arena": {"width_m": HALL_WIDTH_M, "height_m": HALL_HEIGHT_M},
        # the hall's four walls, and the prototype's obstacle avoidance (section 5.2.1)
        "world": {"hall": {"width_m": HALL_WIDTH_M, "height_m": HALL_HEIGHT_M}},
        "radio": {
            "model": "paper",
            "frequency_hz": LINK_FREQUENCY_HZ,
            "sigma_db": sigma_db,
            "interference": {"enabled": noise == "elevated"},
        },
        "mobility": {
            "model": "scripted",
            "speed_kmh": TARGET_SPEED_KMH,
            "script": [{"t_s": t, "x": x, "y": y} for t, x, y in sc.waypoints],
        },
        "robot": {
            "speed_kmh": ROBOT_SPEED_KMH,
            "turn_cycles": round(TURN_S / CYCLE_S),
            "start": sc.robot_start,
            "start_heading_deg": sc.robot_heading_deg,
        },
        "policy": {
            "name": "hotcold",
            "sws": SWS,
            "phi_deg": PHI_DEG,
            "halt_distance_m": HALT_DISTANCE_M,
            "on_signal_loss": ON_SIGNAL_LOSS,
        },
    }
    if preset == "paper":  # the avoidance rule of the paper's text (section 5.2.1)
        base["robot"]["safety"] = "ultrasonic"
    else:  # the program's own settings: its halt at -50 dBm, its avoidance, its turns
        del base["policy"]["halt_distance_m"], base["policy"]["sws"], base["policy"]["phi_deg"]
    return SimConfig.preset(preset, **_merge(base, overrides))
