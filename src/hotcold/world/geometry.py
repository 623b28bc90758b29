"""Compiled geometry of a world of wall segments: rays, ultrasonic ranges, clearance,
collision-free motion of a disc, and walls crossed by a line.

A world is packed into ``segments``, a float64 array ``[n, 4]`` of wall segments
``x0, y0, x1, y1`` [m] (``hotcold.world.config.compile_world``); an open field is an empty
``[0, 4]`` array. Angles are radians, counter-clockwise positive from the +x axis toward +y.
Every function here is a pure function of its arguments, compiled with numba and callable
from Python with plain floats and arrays.

The ultrasonic beam model: a sensor at ``S`` with heading ``h`` sees every wall point ``p``
inside the wedge ``|angle(p - S) - h| <= α`` (α at most 90°; α = 90° is the half-plane in
front of the sensor); its reading is the distance from ``S`` to the nearest such point, or
NaN when that is farther than its maximum range. The distance is exact (each segment is
clipped to the wedge, then the nearest point of the clipped piece is found), so no obstacle
between two rays is missed; the nearest point of a star-shaped wedge can never be hidden
behind another wall, so no occlusion test is needed.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "clearance",
    "free_distance",
    "point_segment_distance",
    "ray_distance",
    "sector_distance",
    "ultrasonic_ranges",
    "walls_crossed",
]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _cross(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _line_meets_segment(segments: np.ndarray, i: int, px: float, py: float, dx: float, dy: float):
    """Where the line ``P + t·d`` meets segment ``i``, ``Q0 + u·e``: ``(t, u)`` with
    ``t = (w × e) / (d × e)`` and ``u = (w × d) / (d × e)``, ``w = Q0 - P``; ``(NaN, NaN)``
    for a segment parallel to the line (every comparison with them is false)."""
    qx = segments[i, 0]
    qy = segments[i, 1]
    ex = segments[i, 2] - qx
    ey = segments[i, 3] - qy
    den = _cross(dx, dy, ex, ey)
    if den == 0.0:
        return np.nan, np.nan
    wx = qx - px
    wy = qy - py
    return _cross(wx, wy, ex, ey) / den, _cross(wx, wy, dx, dy) / den


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def point_segment_distance(
    px: float, py: float, x0: float, y0: float, x1: float, y1: float
) -> float:
    """Distance [m] from the point ``(px, py)`` to the segment ``(x0, y0)–(x1, y1)``."""
    ex = x1 - x0
    ey = y1 - y0
    ll = ex * ex + ey * ey
    u = 0.0
    if ll > 0.0:
        u = min(1.0, max(0.0, ((px - x0) * ex + (py - y0) * ey) / ll))
    dx = x0 + u * ex - px
    dy = y0 + u * ey - py
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True, nogil=True, error_model="numpy")
def ray_distance(segments: np.ndarray, x: float, y: float, angle: float, max_range: float):
    """Distance [m] along the ray from ``(x, y)`` at ``angle`` [rad] to the first wall it
    meets, or NaN when it meets none within ``max_range`` [m]: the ray ``P + t·d`` meets a
    segment at ``t >= 0`` and ``0 <= u <= 1`` (:func:`_line_meets_segment`); a segment
    parallel to the ray is not met.
    """
    dx = math.cos(angle)
    dy = math.sin(angle)
    best = math.inf
    for i in range(segments.shape[0]):
        t, u = _line_meets_segment(segments, i, x, y, dx, dy)
        if t >= 0.0 and 0.0 <= u <= 1.0 and t < best:
            best = t
    return best if best <= max_range else np.nan


@njit(cache=True, nogil=True, error_model="numpy")
def sector_distance(
    segments: np.ndarray,
    x: float,
    y: float,
    heading: float,
    half_angle: float,
    max_range: float,
):
    """Distance [m] from ``(x, y)`` to the nearest wall point inside the wedge of half-angle
    ``half_angle`` (0 < α <= π/2) about ``heading`` [rad], or NaN when it is farther than
    ``max_range`` [m] (or there is none).

    The wedge is the intersection of two half-planes ``n1·(p - S) >= 0`` and
    ``n2·(p - S) >= 0``, with ``n1`` and ``n2`` the inner normals of its two edges (for
    α = π/2 both are the heading); each segment is clipped to both, and the distance to the
    clipped piece is exact.
    """
    n1x = math.sin(heading + half_angle)  # inner normal of the left edge
    n1y = -math.cos(heading + half_angle)
    n2x = -math.sin(heading - half_angle)  # inner normal of the right edge
    n2y = math.cos(heading - half_angle)
    best = math.inf
    for i in range(segments.shape[0]):
        ax = segments[i, 0] - x
        ay = segments[i, 1] - y
        bx = segments[i, 2] - x
        by = segments[i, 3] - y
        keep = True
        for k in range(2):
            nx = n1x if k == 0 else n2x
            ny = n1y if k == 0 else n2y
            fa = nx * ax + ny * ay
            fb = nx * bx + ny * by
            if fa < 0.0 and fb < 0.0:
                keep = False
                break
            if fa < 0.0:  # move a onto the edge
                f = fa / (fa - fb)
                ax += f * (bx - ax)
                ay += f * (by - ay)
            elif fb < 0.0:
                f = fb / (fb - fa)
                bx += f * (ax - bx)
                by += f * (ay - by)
        if keep:
            d = point_segment_distance(0.0, 0.0, ax, ay, bx, by)
            if d < best:
                best = d
    return best if best <= max_range else np.nan


@njit(cache=True, nogil=True, error_model="numpy")
def ultrasonic_ranges(
    segments: np.ndarray,
    x: float,
    y: float,
    heading: float,
    forward_m: float,
    lateral_m: float,
    half_angle: float,
    max_range: float,
):
    """The readings ``(left_m, right_m)`` of two range sensors mounted ``forward_m`` ahead of
    the robot's centre ``(x, y)`` and ``lateral_m`` to its left and right, both looking
    along ``heading`` (:func:`sector_distance`; NaN: no echo within ``max_range``)."""
    c = math.cos(heading)
    s = math.sin(heading)
    fx = x + forward_m * c
    fy = y + forward_m * s
    left = sector_distance(
        segments, fx - lateral_m * s, fy + lateral_m * c, heading, half_angle, max_range
    )
    right = sector_distance(
        segments, fx + lateral_m * s, fy - lateral_m * c, heading, half_angle, max_range
    )
    return left, right


@njit(cache=True, nogil=True, error_model="numpy")
def clearance(segments: np.ndarray, x: float, y: float) -> float:
    """Distance [m] from ``(x, y)`` to the nearest wall (inf in an open field)."""
    best = math.inf
    for i in range(segments.shape[0]):
        d = point_segment_distance(
            x, y, segments[i, 0], segments[i, 1], segments[i, 2], segments[i, 3]
        )
        if d < best:
            best = d
    return best


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _circle_contact(px, py, dx, dy, cx, cy, r) -> float:
    # first t >= 0 at which |P + t·d - C| = r (d a unit vector); inf if never, 0 if the
    # disc already overlaps C and moves toward it
    wx = px - cx
    wy = py - cy
    b = wx * dx + wy * dy
    c = wx * wx + wy * wy - r * r
    if c < 0.0:
        return 0.0 if b < 0.0 else math.inf
    disc = b * b - c
    if disc < 0.0 or b > 0.0:
        return math.inf
    return max(0.0, -b - math.sqrt(disc))


@njit(cache=True, nogil=True, error_model="numpy")
def free_distance(
    segments: np.ndarray, x: float, y: float, dx: float, dy: float, radius: float, limit: float
) -> float:
    """How far [m] a disc of ``radius`` centred at ``(x, y)`` can move along the unit
    vector ``(dx, dy)`` before it touches a wall, at most ``limit``.

    Exact: the centre's path is a ray against each segment grown by the radius (a capsule:
    the two sides of the segment moved out by ``radius``, and a circle of ``radius`` about
    each end). A disc that already overlaps a wall may move only away from it.
    """
    best = limit
    for i in range(segments.shape[0]):
        x0 = segments[i, 0]
        y0 = segments[i, 1]
        x1 = segments[i, 2]
        y1 = segments[i, 3]
        ex = x1 - x0
        ey = y1 - y0
        ll = math.sqrt(ex * ex + ey * ey)
        t = math.inf
        if ll > 0.0:
            nx = -ey / ll  # unit normal of the segment
            ny = ex / ll
            s0 = (x - x0) * nx + (y - y0) * ny  # signed distance of the centre to its line
            vn = dx * nx + dy * ny
            if abs(s0) >= radius:
                if vn != 0.0 and s0 * vn < 0.0:  # moving toward the line
                    side = radius if s0 > 0.0 else -radius
                    tl = (side - s0) / vn
                    u = ((x + tl * dx - x0) * ex + (y + tl * dy - y0) * ey) / (ll * ll)
                    if 0.0 <= u <= 1.0:
                        t = tl
            else:
                u = ((x - x0) * ex + (y - y0) * ey) / (ll * ll)
                if 0.0 <= u <= 1.0 and s0 * vn < 0.0:  # overlapping and moving in
                    t = 0.0
        t = min(t, _circle_contact(x, y, dx, dy, x0, y0, radius))
        t = min(t, _circle_contact(x, y, dx, dy, x1, y1, radius))
        if t < best:
            best = t
    return max(0.0, best)


@njit(cache=True, nogil=True, error_model="numpy")
def walls_crossed(segments: np.ndarray, x0: float, y0: float, x1: float, y1: float) -> int:
    """How many wall segments the straight line ``(x0, y0)–(x1, y1)`` crosses (the
    multi-wall radio model's wall count). A segment counts once where the line meets it at
    ``0 <= t <= 1`` along the line and ``0 <= u < 1`` along the segment (half-open, so a
    line through the joint of two segments of one wall counts one wall); collinear overlaps
    do not count."""
    dx = x1 - x0
    dy = y1 - y0
    n = 0
    for i in range(segments.shape[0]):
        t, u = _line_meets_segment(segments, i, x0, y0, dx, dy)
        if 0.0 <= t <= 1.0 and 0.0 <= u < 1.0:
            n += 1
    return n
