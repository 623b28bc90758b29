"""Obstacle avoidance in a world (section 5.2.1 of the paper): the rule
(``hotcold.safety.avoidance``), the sub-stepped drive among walls executing the safety
stage's primitives (``hotcold.sim.motion.drive_world``) and the engine with a world."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from hotcold.safety import ROTATE, SAFETY_DTYPE, avoidance, pack_safety, pack_safety_state
from hotcold.sim import SimConfig, simulate
from hotcold.sim.motion import (
    DRIVE_DTYPE,
    PHASE_ROTATE,
    ROBOT_DTYPE,
    drive_world,
    pack_drive,
    set_heading,
)
from hotcold.world import WorldConfig, clearance, ultrasonic_ranges

DEG = math.pi / 180.0


def safety(name: str):
    rec = np.zeros(1, dtype=SAFETY_DTYPE)
    rec[0] = pack_safety(name)
    return rec


def drive_record(cfg: SimConfig):
    rec = np.zeros(1, dtype=DRIVE_DTYPE)
    rec[0] = pack_drive(cfg)
    return rec


def robot_at(x: float, y: float, heading: float):
    rob = np.zeros(1, dtype=ROBOT_DTYPE)
    rob["x"] = x
    rob["y"] = y
    set_heading(rob[0], heading)
    return rob


# --- the rule -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("left", "right", "want"),
    [
        (0.20, 0.10, (True, 0.10, 45.0)),  # both below 25 cm: back 10 cm, turn 45°
        (1.00, 0.20, (True, 0.10, 10.0)),  # only the right one: +10° (left)
        (0.20, 1.00, (True, 0.10, -10.0)),  # only the left one: -10° (right)
        (np.nan, 0.24, (True, 0.10, 10.0)),  # no echo on the left sees nothing
        (0.25, 0.25, (False, 0.0, 0.0)),  # "lower than 25 cm": 25 cm itself is clear
        (np.nan, np.nan, (False, 0.0, 0.0)),
        (2.0, 0.3, (False, 0.0, 0.0)),
    ],
)
def test_the_papers_rule(left, right, want) -> None:
    triggered, back, turn = avoidance(safety("ultrasonic")[0], left, right)
    assert (triggered, back, turn / DEG) == pytest.approx(want)


@pytest.mark.parametrize(
    ("left", "right", "want"),
    [
        (0.1, 0.1, (True, 0.0, 180.0)),  # the published program: no backing up, 180°
        (1.0, 0.1, (True, 0.0, 10.0)),
        (0.1, 1.0, (True, 0.0, -10.0)),
        (1.0, 1.0, (False, 0.0, 0.0)),
    ],
)
def test_the_published_programs_rule(left, right, want) -> None:
    triggered, back, turn = avoidance(safety("ultrasonic_prototype")[0], left, right)
    assert (triggered, back, turn / DEG) == pytest.approx(want)


def test_no_filter_never_triggers() -> None:
    assert avoidance(safety("none")[0], 0.0, 0.0)[0] is False


# --- the drive among walls ----------------------------------------------------------------


def test_a_wall_ahead_stops_backs_up_and_turns_at_the_papers_values() -> None:
    """1 m/s, 20 steps of 25 ms per 0.5 s cycle, a long wall across the path at x = 1.02:
    the sensors (10 cm ahead) read 0.92 m, then 2.5 cm less per step; the first reading
    below 25 cm (0.245 m) comes after 27 steps (0.675 s, x = 0.675); the robot backs up
    10 cm (0.10 s) and turns left at 54.8°/s (45° take 0.82 s)."""
    cfg = SimConfig.paper(
        robot={"speed_kmh": 3.6, "safety": "ultrasonic"}, world={"substep_s": 0.025}
    )
    drv = drive_record(cfg)
    assert drv["substeps"][0] == 20
    seg = np.array([[1.02, -5.0, 1.02, 5.0]])
    rob = robot_at(0.0, 0.0, 0.0)
    saf = safety("ultrasonic")
    stage = pack_safety_state(1)
    trace = np.zeros((100, 2))
    moved, events, n = drive_world(rob[0], drv[0], saf[0], stage[0], seg, True, 0.0, 0.0, trace)
    assert (moved, events, n) == (True, 0, 20)
    assert rob["x"][0] == pytest.approx(0.5)
    moved, events, n = drive_world(rob[0], drv[0], saf[0], stage[0], seg, True, 0.0, 0.0, trace)
    assert events == 1 and stage["avoidances"][0] == 1
    # 0.5–0.675 s forward, 0.675–0.775 s back, 0.775–1.0 s turning at 54.8°/s
    assert rob["x"][0] == pytest.approx(0.575)
    assert rob["y"][0] == pytest.approx(0.0)
    assert trace[:n, 0].max() == pytest.approx(0.675)
    assert stage["left_m"][0] == pytest.approx(0.245)  # the reading that triggered
    assert rob["heading"][0] / DEG == pytest.approx(0.225 * 54.8)
    assert rob["phase"][0] == PHASE_ROTATE and rob["turn_left"][0] == 1
    assert stage["mode"][0] == ROTATE  # the stage's rotation, after its reverse
    # the policy's commands are ignored until the manoeuvre ends
    h = rob["heading"][0]
    moved, _, _ = drive_world(rob[0], drv[0], saf[0], stage[0], seg, True, h + 2.4, h, trace)
    assert not moved and rob["heading"][0] / DEG == pytest.approx(0.725 * 54.8)
    h = rob["heading"][0]
    moved, events, _ = drive_world(rob[0], drv[0], saf[0], stage[0], seg, True, h, h, trace)
    # the turn ends at 45°; driving on at 45°, the right sensor (now 31 cm from the wall)
    # comes below 25 cm after 9 cm: back 10 cm, then +10° (left)
    assert moved and events == 1
    assert rob["heading"][0] / DEG == pytest.approx(55.0)


def corridor_config(width_m: float, **robot):
    half = width_m / 2.0
    return SimConfig.paper(
        cycles=30,
        robot={"start": (0.5, 0.0), "speed_kmh": 10.0, "safety": "ultrasonic", **robot},
        mobility={"model": "static", "start": (25.0, 0.0)},
        world={"walls": [[(0.0, half), (15.0, half)], [(0.0, -half), (15.0, -half)]]},
    )


def test_a_70_cm_corridor_is_driven_straight_through_without_triggering() -> None:
    cfg = corridor_config(0.70)
    tr = simulate(cfg, [0], trajectories=True).trajectories[(0, 0)]
    assert tr.avoidances.sum() == 0
    assert tr.robot_x.max() > 15.0  # out of the far end
    assert np.all(tr.robot_y == 0.0) and np.all(tr.robot_heading == 0.0)
    inside = (tr.robot_x > 1.0) & (tr.robot_x < 13.0)
    assert inside.sum() >= 5
    # the corner sensors, 8.75 cm off the centre line, read 35 - 8.75 cm on either side
    assert np.allclose(tr.left_m[inside], 0.2625) and np.allclose(tr.right_m[inside], 0.2625)


def test_a_65_cm_corridor_triggers_the_sensors() -> None:
    tr = simulate(corridor_config(0.65), [0], trajectories=True).trajectories[(0, 0)]
    assert tr.avoidances.sum() > 0


def seg_seg_distance(a, b) -> float:
    """Plain reference: 0 if the two segments cross, else the least end-to-segment distance."""

    def ccw(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    def pt_seg(p, s0, s1):
        ex, ey = s1[0] - s0[0], s1[1] - s0[1]
        ll = ex * ex + ey * ey
        u = 0.0 if ll == 0 else min(1.0, max(0.0, ((p[0] - s0[0]) * ex + (p[1] - s0[1]) * ey) / ll))
        return math.hypot(s0[0] + u * ex - p[0], s0[1] + u * ey - p[1])

    a0, a1, b0, b1 = a[:2], a[2:], b[:2], b[2:]
    if ccw(a0, a1, b0) * ccw(a0, a1, b1) < 0 and ccw(b0, b1, a0) * ccw(b0, b1, a1) < 0:
        return 0.0
    return min(pt_seg(a0, b0, b1), pt_seg(a1, b0, b1), pt_seg(b0, a0, a1), pt_seg(b1, a0, a1))


def assert_path_clear(start, trace, segments, radius) -> None:
    """Every straight piece of the path keeps the body's disc off every wall: it never
    crosses one and never overlaps one."""
    pts = [tuple(start), *map(tuple, trace)]
    for p, q in zip(pts, pts[1:], strict=False):
        for s in segments.tolist():
            assert seg_seg_distance((*p, *q), s) >= radius - 1e-7, (p, q, s)


@pytest.mark.parametrize("width", [0.8, 1.0, 1.5, 3.0])
def test_a_dead_end_is_escaped(width: float) -> None:
    """A robot told only to drive on, nose first into a 3 m dead end, comes back out."""
    half = width / 2.0
    seg = WorldConfig(walls=[[(0, half), (3, half), (3, -half), (0, -half)]]).segments()
    cfg = SimConfig.paper(robot={"speed_kmh": 10.0, "safety": "ultrasonic"}, world={})
    drv = drive_record(cfg)
    assert drv["substeps"][0] == 10  # 0.05 s steps: 14 cm at 10 km/h
    saf = safety("ultrasonic")
    stage = pack_safety_state(1)
    rob = robot_at(1.0, 0.0, 0.0)
    trace = np.zeros((1000, 2))
    for _ in range(60):
        start = (rob["x"][0], rob["y"][0])
        h = rob["heading"][0]
        _, _, n = drive_world(rob[0], drv[0], saf[0], stage[0], seg, True, h, h, trace)
        assert_path_clear(start, trace[:n], seg, 0.135)
        if rob["x"][0] < 0.0:
            break
    assert rob["x"][0] < 0.0  # out of the open end
    assert stage["avoidances"][0] >= 2  # it met the end wall and a side


coord = st.floats(0.5, 5.5)
wall = st.tuples(coord, coord, coord, coord).filter(
    lambda s: math.hypot(s[2] - s[0], s[3] - s[1]) > 0.05
)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(wall, min_size=1, max_size=6),
    coord,
    coord,
    st.floats(0, 2 * math.pi),
    st.sampled_from(["ultrasonic", "ultrasonic_prototype", "none"]),
    st.floats(1.0, 20.0),
    st.lists(st.tuples(st.booleans(), st.floats(-math.pi, math.pi)), min_size=20, max_size=20),
)
def test_the_robot_never_crosses_or_overlaps_a_wall(
    walls, x, y, heading, name, speed, commands
) -> None:
    """Random walls in a 6 m × 6 m hall, random commands, each filter (``none``: the robot
    drives into walls with nothing but the collision stop): every piece of the path clears
    every wall by the body's radius."""
    world = WorldConfig(
        hall={"width_m": 6.0, "height_m": 6.0}, walls=[[w[:2], w[2:]] for w in walls]
    )
    seg = world.segments()
    assume(clearance(seg, x, y) >= 0.135)
    cfg = SimConfig.paper(
        robot={"speed_kmh": speed, "safety": name, "turn_cycles": 1}, world={"substep_s": 0.1}
    )
    drv = drive_record(cfg)
    saf = safety(name)
    stage = pack_safety_state(1)
    rob = robot_at(x, y, heading)
    trace = np.zeros((2000, 2))
    for move, turn in commands:
        start = (rob["x"][0], rob["y"][0])
        h = rob["heading"][0]
        new = h if abs(turn) < 0.5 else h + turn
        _, _, n = drive_world(rob[0], drv[0], saf[0], stage[0], seg, move, new, h, trace)
        assert n < trace.shape[0]
        assert_path_clear(start, trace[:n], seg, 0.135)
        assert clearance(seg, rob["x"][0], rob["y"][0]) >= 0.135 - 1e-7


# --- the engine with a world --------------------------------------------------------------


def test_an_empty_world_drives_as_the_open_field() -> None:
    """With no walls the sub-stepped drive (turns as rotations over ``turn_cycles``) gives
    the open field's results up to rounding."""
    base = SimConfig.paper(cycles=800, radio={"sigma_db": 4.0})
    seeds = range(6)
    a = simulate(base, seeds).columns
    b = simulate(base.with_(world={}, robot={"safety": "ultrasonic"}), seeds).columns
    assert np.allclose(a["avg_distance_m"], b["avg_distance_m"], rtol=1e-9, atol=0)
    for col in ("cycles_in_range", "cycles_in_halt", "decisions", "correct_decisions"):
        assert np.array_equal(a[col], b[col]), col


def test_the_wall_loss_counts_the_walls_between_robot_and_target() -> None:
    """A static robot at the origin, a static target 5 m away behind one partition (and the
    two sides of a box): COST 231's wall term, 6.9 dB per wall, on the noise-free reading."""
    world = {
        "walls": [[(2.5, -1.0), (2.5, 1.0)]],
        "obstacles": [[(3.0, -0.5), (4.0, -0.5), (4.0, 0.5), (3.0, 0.5)]],
    }
    base = SimConfig.paper(
        cycles=5,
        policy={"name": "static"},
        robot={"start": (0.0, 0.0)},
        mobility={"model": "static", "start": (5.0, 0.0)},
        world=world,
    )
    free = simulate(base, [0], trajectories=True).trajectories[(0, 0)]
    lossy = simulate(base.with_(radio={"wall_loss_db": 6.9}), [0], trajectories=True)
    lossy = lossy.trajectories[(0, 0)]
    assert np.allclose(free.rssi_dbm - lossy.rssi_dbm, 3 * 6.9)
    # a loss that takes the reading below the sensitivity loses it
    lost = simulate(base.with_(radio={"wall_loss_db": 20.0}), [0], trajectories=True)
    assert lost.trajectories[(0, 0)].rssi_dbm.isna().all()


def test_the_world_is_checked_against_the_target_and_the_robot() -> None:
    world = {
        "hall": {"width_m": 35.0, "height_m": 40.0},
        "walls": [[(10.0, 0.0), (10.0, 30.0)]],
    }
    script = [{"t_s": 0, "x": 5, "y": 5}, {"t_s": 20, "x": 30, "y": 5}]
    with pytest.raises(ValidationError, match=r"mobility.script: the leg \(5, 5\) -> \(30, 5\)"):
        SimConfig.paper(world=world, mobility={"model": "scripted", "script": script})
    ok = [{"t_s": 0, "x": 5, "y": 5}, {"t_s": 20, "x": 5, "y": 35}, {"t_s": 40, "x": 30, "y": 35}]
    cfg = SimConfig.paper(
        world=world, mobility={"model": "scripted", "script": ok}, robot={"start": (30.0, 5.0)}
    )
    assert cfg.robot_start() == (30.0, 5.0)
    with pytest.raises(ValidationError, match=r"robot.start: \(10.05, 5\) is 0.050 m from a wall"):
        cfg.with_(robot={"start": (10.05, 5.0)})
    with pytest.raises(ValidationError, match=r"robot.start: .* lies outside the hall"):
        cfg.with_(robot={"start": (50.0, 5.0)})
    # random waypoints in a hall without inner walls: the arena is the hall
    hall = {"hall": world["hall"]}
    cfg = SimConfig.paper(
        world=hall, arena={"width_m": 35, "height_m": 40}, robot={"start": (1, 1)}
    )
    assert cfg.mobility.model == "random_waypoint"
    with pytest.raises(ValidationError, match="arena: the area .* reaches outside the hall"):
        cfg.with_(arena={"width_m": 36})
    with pytest.raises(ValidationError, match="arena: walls or obstacles inside the area"):
        SimConfig.paper(world=world, arena={"width_m": 35, "height_m": 40})
    with pytest.raises(ValidationError, match=r"mobility.start: \(10, 20\)"):
        SimConfig.paper(world=world, mobility={"model": "static", "start": (10.0, 20.0)})


def test_trajectory_ranges_are_the_sensors_at_the_robots_pose() -> None:
    cfg = SimConfig.paper(
        cycles=120,
        robot={"start": (5.0, 20.0), "safety": "ultrasonic", "speed_kmh": 10.0},
        mobility={"model": "static", "start": (30.0, 20.0)},
        world={
            "hall": {"width_m": 35, "height_m": 40},
            "obstacles": [[(15, 15), (17, 15), (17, 25), (15, 25)]],
        },
    )
    tr = simulate(cfg, [1], trajectories=True).trajectories[(0, 1)]
    seg = cfg.world.segments()
    assert tr.avoidances.sum() > 0  # it met the obstacle
    for row in tr.itertuples():
        left, right = ultrasonic_ranges(
            seg, row.robot_x, row.robot_y, row.robot_heading, 0.10, 0.0875, math.pi / 2, 2.55
        )
        assert np.allclose([row.left_m, row.right_m], [left, right], equal_nan=True)
        assert clearance(seg, row.robot_x, row.robot_y) >= 0.135 - 1e-7
