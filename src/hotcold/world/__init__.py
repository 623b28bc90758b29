"""The world: walls, obstacles and the robot's range sensors (configuration in
``hotcold.world.config``, compiled geometry in ``hotcold.world.geometry``)."""

from typing import Any

from hotcold.world.config import Hall, RobotGeometry, WorldConfig, compile_world

#: the compiled geometry, loaded on first use (``hotcold.world.geometry.__all__``)
_GEOMETRY = (
    "clearance",
    "free_distance",
    "point_segment_distance",
    "ray_distance",
    "sector_distance",
    "ultrasonic_ranges",
    "walls_crossed",
)

__all__ = ["Hall", "RobotGeometry", "WorldConfig", "compile_world", *_GEOMETRY]


def __getattr__(name: str) -> Any:
    # the compiled geometry (numba) on first use: the configuration alone loads no compiler
    if name in _GEOMETRY:
        from hotcold.world import geometry

        return getattr(geometry, name)
    raise AttributeError(f"module 'hotcold.world' has no attribute {name!r}")
