"""The world: walls, obstacles and the robot's range sensors (configuration in
``hotcold.world.config``, compiled geometry in ``hotcold.world.geometry``)."""

from hotcold.world.config import Hall, RobotGeometry, WorldConfig, compile_world
from hotcold.world.geometry import (
    clearance,
    free_distance,
    point_segment_distance,
    ray_distance,
    sector_distance,
    ultrasonic_ranges,
    walls_crossed,
)

__all__ = [
    "Hall",
    "RobotGeometry",
    "WorldConfig",
    "clearance",
    "compile_world",
    "free_distance",
    "point_segment_distance",
    "ray_distance",
    "sector_distance",
    "ultrasonic_ranges",
    "walls_crossed",
]
