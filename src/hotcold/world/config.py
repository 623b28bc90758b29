"""The world a robot drives in: walls and obstacles as polygons, an optional hall, and the
robot's body and range sensors; validated at configuration time (shapely) and packed into
the wall-segment array that the compiled stages read (``hotcold.world.geometry``).

Coordinates are metres in any frame (the testbed's hall has its origin at a corner); angles
are counter-clockwise positive from +x toward +y. Three kinds of wall:

``hall``
    an optional rectangle ``x_min, y_min, width_m, height_m``: its four sides are walls;
``walls``
    polylines (two or more points): each piece is a wall of no thickness (a partition);
``obstacles``
    polygons (three or more points, closed implicitly, valid and of positive area): each side
    of the outline is a wall (a pillar, a box, a thick wall).
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from hotcold.errors import ConfigError

__all__ = ["Hall", "RobotGeometry", "WorldConfig", "compile_world"]

Coordinate = Annotated[float, Field(ge=-1e6, le=1e6, allow_inf_nan=False)]
Point = tuple[Coordinate, Coordinate]


def _fmt(p) -> str:
    return f"({p[0]:g}, {p[1]:g})"


class Hall(BaseModel):
    """A rectangular hall whose four sides are walls."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    x_min: Coordinate = 0.0
    y_min: Coordinate = 0.0
    width_m: float = Field(gt=0, le=1e6, allow_inf_nan=False)
    height_m: float = Field(gt=0, le=1e6, allow_inf_nan=False)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``x_min, y_min, x_max, y_max`` [m]."""
        return (self.x_min, self.y_min, self.x_min + self.width_m, self.y_min + self.height_m)


class WorldConfig(BaseModel):
    """Walls and obstacles [m] and the sub-step of the drive in a world.

    ``substep_s``: the drive integrates the robot's motion in steps of at most this [s]
    within each cycle, reading the range sensors before every step (at 10 km/h a 0.5 s cycle
    is 1.39 m, far more than the 25 cm at which the avoidance rule acts; 0.05 s is 14 cm).
    """

    model_config = ConfigDict(frozen=True, extra="forbid")
    hall: Hall | None = None
    walls: tuple[tuple[Point, ...], ...] = ()
    obstacles: tuple[tuple[Point, ...], ...] = ()
    substep_s: float = Field(0.05, gt=0, le=10, allow_inf_nan=False)

    @field_validator("walls")
    @classmethod
    def _walls_are_polylines(cls, v):
        for i, line in enumerate(v):
            if len(line) < 2:
                raise ValueError(f"walls[{i}]: a wall needs at least two points, got {len(line)}")
            for a, b in zip(line, line[1:], strict=False):
                if a == b:
                    raise ValueError(f"walls[{i}]: repeated point {_fmt(a)} (a piece of length 0)")
        return v

    @field_validator("obstacles")
    @classmethod
    def _obstacles_are_valid_polygons(cls, v):
        from shapely.geometry import Polygon
        from shapely.validation import explain_validity

        for i, ring in enumerate(v):
            if len(ring) < 3:
                raise ValueError(
                    f"obstacles[{i}]: a polygon needs at least three points, got {len(ring)}"
                )
            poly = Polygon(ring)
            if not poly.is_valid:
                raise ValueError(f"obstacles[{i}]: not a valid polygon: {explain_validity(poly)}")
            if poly.area <= 0.0:
                raise ValueError(f"obstacles[{i}]: the polygon has no area")
        return v

    @model_validator(mode="after")
    def _inside_the_hall(self):
        if self.hall is None:
            return self
        from shapely.geometry import LineString, Polygon, box

        hall = box(*self.hall.bounds)
        for name, shapes, make in (
            ("walls", self.walls, LineString),
            ("obstacles", self.obstacles, Polygon),
        ):
            for i, pts in enumerate(shapes):
                if not hall.covers(make(pts)):
                    raise ValueError(f"{name}[{i}]: reaches outside the hall {self.hall.bounds}")
        return self

    def segments(self) -> np.ndarray:
        """The packed form: every wall piece as a row ``x0, y0, x1, y1`` (float64 ``[n, 4]``)."""
        return compile_world(self)

    # --- free space, for the checks of a simulation's configuration -----------------------

    def _geometry(self):
        from shapely.geometry import LineString, MultiLineString, Polygon

        lines = [LineString(w) for w in self.walls]
        lines += [Polygon(o).exterior for o in self.obstacles]
        if self.hall is not None:
            from shapely.geometry import box

            lines.append(box(*self.hall.bounds).exterior)
        solids = [Polygon(o) for o in self.obstacles]
        return MultiLineString([list(line.coords) for line in lines]), solids

    def check_free(self, point, radius_m: float, what: str) -> None:
        """Raise ``ConfigError`` naming ``what`` unless a disc of ``radius_m`` about ``point``
        lies in free space: inside the hall (if any), outside every obstacle, touching no
        wall."""
        from shapely.geometry import Point as SPoint
        from shapely.geometry import box

        p = SPoint(point)
        lines, solids = self._geometry()
        if self.hall is not None and not box(*self.hall.bounds).contains(p):
            raise ConfigError(f"{what}: {_fmt(point)} lies outside the hall {self.hall.bounds}")
        for i, poly in enumerate(solids):
            if poly.contains(p):
                raise ConfigError(f"{what}: {_fmt(point)} lies inside obstacles[{i}]")
        if not lines.is_empty:
            d = lines.distance(p)
            if d < radius_m or d == 0.0:
                raise ConfigError(
                    f"{what}: {_fmt(point)} is {d:.3f} m from a wall; it needs at least "
                    f"{radius_m:.3f} m"
                )

    def check_path(self, points, what: str) -> None:
        """Raise ``ConfigError`` naming ``what`` unless the polyline through ``points`` stays
        in free space (no wall crossed or touched, no obstacle entered)."""
        from shapely.geometry import LineString

        if len(points) == 1:
            self.check_free(points[0], 0.0, what)
            return
        for p in points:
            self.check_free(p, 0.0, what)
        lines, _ = self._geometry()
        for a, b in zip(points, points[1:], strict=False):
            if a != b and not lines.is_empty and lines.intersects(LineString([a, b])):
                raise ConfigError(
                    f"{what}: the leg {_fmt(a)} -> {_fmt(b)} crosses a wall or an obstacle"
                )

    def check_open(self, bounds, what: str) -> None:
        """Raise ``ConfigError`` naming ``what`` unless the rectangle ``bounds``
        (``x_min, y_min, x_max, y_max``) lies inside the hall and no wall or obstacle enters
        its interior (a target that draws its waypoints in it then never meets a wall)."""
        from shapely.geometry import box

        rect = box(*bounds)
        if self.hall is not None and not box(*self.hall.bounds).covers(rect):
            raise ConfigError(f"{what}: the area {bounds} reaches outside the hall")
        lines, solids = self._geometry()
        inner = rect.buffer(-1e-9)
        if any(s.intersects(inner) for s in solids) or (
            not lines.is_empty and lines.intersects(inner)
        ):
            raise ConfigError(
                f"{what}: walls or obstacles inside the area {bounds} where a random target "
                "moves (it would walk through them); use a scripted or static target there"
            )


def compile_world(world: WorldConfig) -> np.ndarray:
    """The wall segments of ``world`` as float64 ``[n, 4]`` rows ``x0, y0, x1, y1``: the
    hall's four sides, each piece of each wall, each side of each obstacle."""
    rows: list[tuple[float, float, float, float]] = []
    if world.hall is not None:
        x0, y0, x1, y1 = world.hall.bounds
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
        rows += [(*a, *b) for a, b in zip(corners, corners[1:], strict=False)]
    for line in world.walls:
        rows += [(*a, *b) for a, b in zip(line, line[1:], strict=False)]
    for ring in world.obstacles:
        closed = [*ring, ring[0]]
        rows += [(*a, *b) for a, b in zip(closed, closed[1:], strict=False) if a != b]
    return np.array(rows, dtype=np.float64).reshape(-1, 4)


class RobotGeometry(BaseModel):
    """The robot's body and its two ultrasonic sensors (the paper's prototype, section 5.2.1).

    The body, for collisions, is a disc of ``radius_m`` about the robot's position (its
    centre of rotation): a differential drive turning in place never sweeps new ground, so a
    rotation never collides. The default covers a 20 cm × 17.5 cm LEGO base turning about its
    centre (half-diagonal 13.3 cm). The sensors sit at the two corners of its lower front
    side: ``sensor_forward_m`` ahead of the centre and half the track width (17.5 cm, the
    paper's edge-to-edge wheel distance) to the left and right; each sees a wedge of
    ±``sensor_half_angle_deg`` about the heading up to ``sensor_range_m`` (the EV3 ultrasonic
    sensor reads up to 255 cm over about ±90°).
    """

    model_config = ConfigDict(frozen=True, extra="forbid")
    radius_m: float = Field(0.135, gt=0, le=10, allow_inf_nan=False)
    track_width_m: float = Field(0.175, gt=0, le=10, allow_inf_nan=False)
    sensor_forward_m: float = Field(0.10, ge=0, le=10, allow_inf_nan=False)
    sensor_range_m: float = Field(2.55, gt=0, le=100, allow_inf_nan=False)
    sensor_half_angle_deg: float = Field(90.0, gt=0, le=90, allow_inf_nan=False)

    @model_validator(mode="after")
    def _sensors_on_the_body(self):
        reach = float(np.hypot(self.sensor_forward_m, self.track_width_m / 2.0))
        if reach > self.radius_m + 1e-12:
            raise ValueError(
                f"the sensors ({reach:.3f} m from the centre) must lie on the body "
                f"(radius_m {self.radius_m:.3f} m)"
            )
        return self

    @property
    def sensor_lateral_m(self) -> float:
        """Each sensor's distance to the left or right of the centre line [m]."""
        return self.track_width_m / 2.0
