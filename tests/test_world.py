"""The world (hotcold.world): configuration checks, the packed wall segments, and the compiled
geometry (rays, ultrasonic wedges, disc motion, walls crossed) against plain references."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from hotcold.errors import ConfigError
from hotcold.world import (
    RobotGeometry,
    WorldConfig,
    clearance,
    compile_world,
    free_distance,
    ray_distance,
    sector_distance,
    ultrasonic_ranges,
    walls_crossed,
)

# --- plain references ---------------------------------------------------------------------


def ref_point_segment(px, py, seg):
    x0, y0, x1, y1 = seg
    ex, ey = x1 - x0, y1 - y0
    ll = ex * ex + ey * ey
    u = 0.0 if ll == 0 else min(1.0, max(0.0, ((px - x0) * ex + (py - y0) * ey) / ll))
    return math.hypot(x0 + u * ex - px, y0 + u * ey - py)


def ref_ray(segments, x, y, angle, max_range):
    """Line form: the wall's line a·X + b·Y = c met by X = x + t·cos, Y = y + t·sin."""
    c_, s_ = math.cos(angle), math.sin(angle)
    best = math.inf
    for x0, y0, x1, y1 in segments:
        a, b = y1 - y0, x0 - x1
        c = a * x0 + b * y0
        den = a * c_ + b * s_
        if den == 0:
            continue
        t = (c - a * x - b * y) / den
        if t < 0:
            continue
        hx, hy = x + t * c_, y + t * s_
        # on the segment: within its bounding box (with a tolerance for rounding)
        if (
            min(x0, x1) - 1e-9 <= hx <= max(x0, x1) + 1e-9
            and min(y0, y1) - 1e-9 <= hy <= max(y0, y1) + 1e-9
        ):
            best = min(best, t)
    return best if best <= max_range else math.nan


def in_wedge(px, py, x, y, heading, alpha):
    d = math.hypot(px - x, py - y)
    if d < 1e-12:
        return True
    off = math.atan2(py - y, px - x) - heading
    off = (off + math.pi) % (2 * math.pi) - math.pi
    return abs(off) <= alpha + 1e-12


def ref_sector(segments, x, y, heading, alpha, max_range):
    """Enumerate the candidates for the nearest point of a segment inside a convex wedge:
    its ends, the foot of the perpendicular from the apex, its crossings with the two edge
    rays (the nearest point of a convex piece is one of these)."""
    best = math.inf
    for seg in segments:
        x0, y0, x1, y1 = seg
        cands = [(x0, y0), (x1, y1)]
        ex, ey = x1 - x0, y1 - y0
        ll = ex * ex + ey * ey
        u = ((x - x0) * ex + (y - y0) * ey) / ll
        if 0 <= u <= 1:
            cands.append((x0 + u * ex, y0 + u * ey))
        for edge in (heading + alpha, heading - alpha):
            t = ref_ray([seg], x, y, edge, math.inf)
            if not math.isnan(t):
                cands.append((x + t * math.cos(edge), y + t * math.sin(edge)))
        for px, py in cands:
            if in_wedge(px, py, x, y, heading, alpha):
                best = min(best, math.hypot(px - x, py - y))
    return best if best <= max_range else math.nan


def ref_closest(seg, x, y, dx, dy, limit):
    """The t in [0, limit] at which the moving centre is nearest to the segment, and that
    distance: the distance is convex in t, so ternary search finds its minimum."""

    def f(t):
        return ref_point_segment(x + t * dx, y + t * dy, seg)

    lo, hi = 0.0, limit
    for _ in range(200):
        m1, m2 = lo + (hi - lo) / 3, hi - (hi - lo) / 3
        if f(m1) < f(m2):
            hi = m2
        else:
            lo = m1
    tmin = (lo + hi) / 2
    return tmin, f(tmin)


def ref_contact(seg, x, y, dx, dy, r, limit):
    """First t in [0, limit] where the moving centre comes within r of the segment: the
    minimum of the distance (:func:`ref_closest`), then bisection for the entry."""

    def f(t):
        return ref_point_segment(x + t * dx, y + t * dy, seg)

    tmin, nearest = ref_closest(seg, x, y, dx, dy, limit)
    if nearest > r:
        return limit
    lo, hi = 0.0, tmin
    if f(0.0) <= r:
        return 0.0
    for _ in range(200):
        mid = (lo + hi) / 2
        if f(mid) > r:
            lo = mid
        else:
            hi = mid
    return lo


def ccw(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def ref_crossed(segments, x0, y0, x1, y1):
    n = 0
    for a0, b0, a1, b1 in segments:
        d1 = ccw(x0, y0, x1, y1, a0, b0)
        d2 = ccw(x0, y0, x1, y1, a1, b1)
        d3 = ccw(a0, b0, a1, b1, x0, y0)
        d4 = ccw(a0, b0, a1, b1, x1, y1)
        if d1 * d2 < 0 and d3 * d4 < 0:
            n += 1
    return n


def grazes_an_end(seg, x, y, angle, tol=1e-6):
    """Whether the line of the ray passes within ``tol`` of a segment's end (where the two
    formulations may round to opposite sides)."""
    c, s = math.cos(angle), math.sin(angle)
    ends = seg.reshape(-1, 2)
    return bool(np.any(np.abs((ends[:, 0] - x) * s - (ends[:, 1] - y) * c) < tol))


coord = st.floats(-10, 10, allow_nan=False)
segment = st.tuples(coord, coord, coord, coord).filter(
    lambda s: math.hypot(s[2] - s[0], s[3] - s[1]) > 0.05
)
worlds = st.lists(segment, min_size=1, max_size=8).map(lambda rows: np.array(rows, dtype=float))

# --- configuration ------------------------------------------------------------------------


def test_the_packed_world_has_every_wall_piece() -> None:
    world = WorldConfig(
        hall={"width_m": 35.0, "height_m": 40.0},
        walls=[[(10.0, 0.0), (10.0, 20.0), (15.0, 20.0)]],
        obstacles=[[(20.0, 20.0), (22.0, 20.0), (22.0, 21.0)]],
    )
    seg = compile_world(world)
    assert seg.dtype == np.float64 and seg.shape == (4 + 2 + 3, 4)
    assert seg[:4].tolist() == [
        [0, 0, 35, 0],
        [35, 0, 35, 40],
        [35, 40, 0, 40],
        [0, 40, 0, 0],
    ]
    assert seg[4:6].tolist() == [[10, 0, 10, 20], [10, 20, 15, 20]]
    assert seg[8].tolist() == [22, 21, 20, 20]  # the obstacle is closed
    assert compile_world(WorldConfig()).shape == (0, 4)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"obstacles": [[(0, 0), (1, 1), (1, 0), (0, 1)]]}, r"obstacles\[0\]: not a valid.*Self-"),
        ({"obstacles": [[(0, 0), (1, 1)]]}, r"obstacles\[0\]: a polygon needs at least three"),
        ({"obstacles": [[(0, 0), (1, 1), (2, 2)]]}, r"obstacles\[0\]: .*"),
        ({"walls": [[(0, 0)]]}, r"walls\[0\]: a wall needs at least two points"),
        ({"walls": [[(0, 0), (1, 0)], [(2, 2), (2, 2)]]}, r"walls\[1\]: repeated point \(2, 2\)"),
        (
            {"hall": {"width_m": 5, "height_m": 5}, "walls": [[(1, 1), (6, 1)]]},
            r"walls\[0\]: reaches outside the hall",
        ),
        ({"walls": [[(0, 0), (math.inf, 1)]]}, r"walls"),
        ({"substep_s": 0}, r"substep_s"),
        ({"hall": {"width_m": -1, "height_m": 5}}, r"hall.width_m"),
    ],
)
def test_bad_worlds_are_rejected_naming_the_polygon(kwargs, message) -> None:
    with pytest.raises(ValidationError, match=message):
        WorldConfig(**kwargs)


def test_free_space_checks_name_what_is_wrong() -> None:
    world = WorldConfig(
        hall={"width_m": 10.0, "height_m": 10.0},
        walls=[[(5.0, 0.0), (5.0, 6.0)]],
        obstacles=[[(7.0, 7.0), (8.0, 7.0), (8.0, 8.0), (7.0, 8.0)]],
    )
    world.check_free((2.0, 2.0), 0.135, "robot.start")  # free: no error
    with pytest.raises(ConfigError, match=r"robot.start: \(11, 2\) lies outside the hall"):
        world.check_free((11.0, 2.0), 0.1, "robot.start")
    with pytest.raises(ConfigError, match=r"inside obstacles\[0\]"):
        world.check_free((7.5, 7.5), 0.1, "robot.start")
    with pytest.raises(ConfigError, match=r"0.050 m from a wall; it needs at least 0.135"):
        world.check_free((5.05, 3.0), 0.135, "robot.start")
    world.check_path([(1.0, 1.0), (1.0, 9.0), (9.0, 9.0)], "mobility.script")  # around the wall
    with pytest.raises(ConfigError, match=r"the leg \(1, 1\) -> \(9, 1\) crosses a wall"):
        world.check_path([(1.0, 1.0), (9.0, 1.0)], "mobility.script")
    with pytest.raises(ConfigError, match="walls or obstacles inside the area"):
        world.check_open((0.0, 0.0, 10.0, 10.0), "mobility")
    WorldConfig(hall={"width_m": 10.0, "height_m": 10.0}).check_open((0, 0, 10, 10), "mobility")


def test_the_sensors_must_lie_on_the_body() -> None:
    g = RobotGeometry()
    assert g.sensor_lateral_m == pytest.approx(0.0875)
    assert math.hypot(g.sensor_forward_m, g.sensor_lateral_m) <= g.radius_m
    with pytest.raises(ValidationError, match="must lie on the body"):
        RobotGeometry(radius_m=0.05)
    with pytest.raises(ValidationError, match="sensor_half_angle_deg"):
        RobotGeometry(sensor_half_angle_deg=120)


# --- compiled geometry against the references ---------------------------------------------


@settings(max_examples=300, deadline=None)
@given(worlds, coord, coord, st.floats(-7, 7), st.floats(0.5, 30))
def test_ray_distance_matches_the_line_form(seg, x, y, angle, max_range) -> None:
    assume(not grazes_an_end(seg, x, y, angle))
    got = ray_distance(seg, x, y, angle, max_range)
    want = ref_ray(seg.tolist(), x, y, angle, max_range)
    if math.isnan(want):
        assert math.isnan(got) or got > max_range - 1e-9 or got == pytest.approx(max_range)
    else:
        assert got == pytest.approx(want, abs=1e-7)


def test_ray_distance_known_values() -> None:
    seg = np.array([[2.0, -1.0, 2.0, 1.0], [5.0, -1.0, 5.0, 1.0]])
    assert ray_distance(seg, 0.0, 0.0, 0.0, 10.0) == pytest.approx(2.0)
    assert ray_distance(seg, 3.0, 0.0, 0.0, 10.0) == pytest.approx(2.0)
    assert math.isnan(ray_distance(seg, 0.0, 0.0, math.pi, 10.0))
    assert math.isnan(ray_distance(seg, 0.0, 0.0, 0.0, 1.5))  # beyond the range
    # 45° up: x = 2 at y = 2, above the first wall; the second is missed too
    assert math.isnan(ray_distance(seg, 0.0, 0.0, math.pi / 4, 10.0))
    assert math.isnan(ray_distance(np.zeros((0, 4)), 0.0, 0.0, 0.0, 10.0))


@settings(max_examples=300, deadline=None)
@given(worlds, coord, coord, st.floats(-7, 7), st.floats(0.1, math.pi / 2), st.floats(0.5, 30))
def test_sector_distance_matches_the_candidate_enumeration(seg, x, y, h, alpha, rng) -> None:
    """Away from the degenerate inputs, where the two formulations may round to opposite
    sides: a sensor nearer than 1 mm to a wall (the reference's angles to its candidates lose
    the precision of its in-wedge test) and a wall end within 1e-6 m of an edge's line (the
    reference's on-segment test has a 1e-9 m tolerance; a wall along an edge lies within
    rounding of it)."""
    assume(clearance(seg, x, y) > 1e-3)
    assume(not grazes_an_end(seg, x, y, h + alpha) and not grazes_an_end(seg, x, y, h - alpha))
    got = sector_distance(seg, x, y, h, alpha, rng)
    want = ref_sector(seg.tolist(), x, y, h, alpha, rng)
    if math.isnan(want) or math.isnan(got):
        # only a distance at the range limit may fall on either side of it
        other = got if math.isnan(want) else want
        assert math.isnan(other) or other == pytest.approx(rng, abs=1e-6)
    else:
        assert got == pytest.approx(want, abs=1e-7)


def test_ultrasonic_ranges_geometry() -> None:
    g = RobotGeometry()
    # a wall 1 m ahead of the centre, across the heading (+x)
    wall = np.array([[1.0, -5.0, 1.0, 5.0]])
    left, right = ultrasonic_ranges(
        wall, 0.0, 0.0, 0.0, g.sensor_forward_m, g.sensor_lateral_m, math.pi / 2, 2.55
    )
    assert left == pytest.approx(0.9) and right == pytest.approx(0.9)
    # a wall along the left side, 0.3 m from the centre: the left sensor sees it sideways
    # (±90°) at 0.3 - 0.0875; the right one at 0.3 + 0.0875
    side = np.array([[-5.0, 0.3, 5.0, 0.3]])
    left, right = ultrasonic_ranges(
        side, 0.0, 0.0, 0.0, g.sensor_forward_m, g.sensor_lateral_m, math.pi / 2, 2.55
    )
    assert left == pytest.approx(0.2125) and right == pytest.approx(0.3875)
    # heading +y (90°): the left sensor is then at x = -0.0875
    left, right = ultrasonic_ranges(
        np.array([[-0.3, -5.0, -0.3, 5.0]]), 0.0, 0.0, math.pi / 2, 0.1, 0.0875, math.pi / 2, 2.55
    )
    assert left == pytest.approx(0.2125) and right == pytest.approx(0.3875)
    # nothing within 2.55 m: NaN; a narrow wedge (±15°) misses the side wall
    far = ultrasonic_ranges(np.array([[3.0, -5, 3.0, 5]]), 0, 0, 0, 0.1, 0.0875, 1.5, 2.55)
    assert all(math.isnan(v) for v in far)
    narrow = ultrasonic_ranges(side, 0, 0, 0, 0.1, 0.0875, math.radians(15), 2.55)
    assert narrow[0] == pytest.approx(0.2125 / math.sin(math.radians(15)))


@settings(max_examples=200, deadline=None)
@given(
    worlds,
    coord,
    coord,
    st.floats(-7, 7),
    st.floats(0.05, 0.5),
    st.floats(0.0, 5.0),
)
def test_free_distance_matches_the_convex_search(seg, x, y, angle, r, limit) -> None:
    """Away from the degenerate inputs: a start overlapping a wall is not a state the drive
    reaches, and a disc that touches a wall at the start or whose path grazes one (nearest
    at exactly r: tangent) meets it or not by rounding, in either formulation."""
    if clearance(seg, x, y) < r + 1e-9:
        return
    dx, dy = math.cos(angle), math.sin(angle)
    assume(all(abs(ref_closest(s, x, y, dx, dy, limit)[1] - r) > 1e-9 for s in seg.tolist()))
    got = free_distance(seg, x, y, dx, dy, r, limit)
    want = min(ref_contact(s, x, y, dx, dy, r, limit) for s in seg.tolist())
    assert got == pytest.approx(want, abs=1e-6)
    # moved by what it returns, the disc touches but never overlaps a wall
    assert clearance(seg, x + got * dx, y + got * dy) >= r - 1e-9


@settings(max_examples=300, deadline=None)
@given(worlds, coord, coord, coord, coord)
def test_walls_crossed_matches_the_orientation_test(seg, x0, y0, x1, y1) -> None:
    # a line that only touches a wall (an end on it) is a degenerate case of either form
    assume(min(clearance(seg, x0, y0), clearance(seg, x1, y1)) > 1e-6)
    ends = seg.reshape(-1, 2)
    assume(bool(np.all(np.abs(ccw(x0, y0, x1, y1, ends[:, 0], ends[:, 1])) > 1e-9)))
    assert walls_crossed(seg, x0, y0, x1, y1) == ref_crossed(seg.tolist(), x0, y0, x1, y1)


def test_walls_crossed_counts_a_polyline_joint_once() -> None:
    world = WorldConfig(walls=[[(0.0, -1.0), (0.0, 0.0), (0.0, 1.0)]])
    assert walls_crossed(compile_world(world), -1.0, 0.0, 1.0, 0.0) == 1
    box = WorldConfig(obstacles=[[(1, -1), (2, -1), (2, 1), (1, 1)]])
    assert walls_crossed(compile_world(box), 0.0, 0.0, 3.0, 0.0) == 2  # in and out


def test_a_world_from_a_config_file(tmp_path) -> None:
    from hotcold.sim.config import load_config

    good = """
[mobility]
model = "static"
start = [5.0, 5.0]
[robot]
start = [30.0, 5.0]
safety = "ultrasonic"
[world]
hall = { width_m = 35.0, height_m = 40.0 }
walls = [[[20.0, 0.0], [20.0, 8.0]]]
obstacles = [[[10.0, 10.0], [12.0, 10.0], [12.0, 12.0]]]
"""
    path = tmp_path / "hall.toml"
    path.write_text(good)
    cfg = load_config(path)
    assert cfg.world is not None and cfg.world.segments().shape == (4 + 1 + 3, 4)
    path.write_text(good.replace("[12.0, 12.0]]]", "[10.0, 12.0], [12.0, 12.0]]]"))
    with pytest.raises(ConfigError, match=r"world.obstacles: .*obstacles\[0\]: not a valid"):
        load_config(path)
    path.write_text(good.replace("start = [30.0, 5.0]", "start = [11.5, 10.5]"))
    with pytest.raises(
        ConfigError, match=r"robot.start: \(11.5, 10.5\) lies inside obstacles\[0\]"
    ):
        load_config(path)


def test_the_world_package_re_exports_the_whole_compiled_geometry() -> None:
    import hotcold.world
    from hotcold.world import geometry

    assert set(hotcold.world._GEOMETRY) == set(geometry.__all__)
    for name in geometry.__all__:
        assert getattr(hotcold.world, name) is getattr(geometry, name)
