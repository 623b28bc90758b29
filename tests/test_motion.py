"""The drive stage (hotcold.sim.motion): turn time and the free-turn rule, step by step."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hotcold.sim import SimConfig, simulate
from hotcold.sim.motion import DRIVE_DTYPE, ROBOT_DTYPE, drive


def robot_and_drive(turn_cycles: int, free_turn_deg: float, step: float = 1.0):
    robot = np.zeros(1, dtype=ROBOT_DTYPE)
    robot["cos_h"] = 1.0
    params = np.zeros(1, dtype=DRIVE_DTYPE)
    params["step_m"] = step
    params["turn_cycles"] = turn_cycles
    params["free_turn_rad"] = math.radians(free_turn_deg)
    return robot, params


@pytest.mark.parametrize("turn_cycles", [1, 2, 5])
def test_a_direction_change_stands_exactly_turn_cycles(turn_cycles: int) -> None:
    robot, params = robot_and_drive(turn_cycles, free_turn_deg=90.0)
    new = math.radians(137.0)
    moved = [drive(robot[0], params[0], True, new)]
    moved += [drive(robot[0], params[0], True, new) for _ in range(turn_cycles + 2)]
    # the cycle of the command and the next turn_cycles - 1 stand; then it drives
    assert moved == [False] * turn_cycles + [True] * 3
    assert robot["heading"][0] == pytest.approx(new)
    assert robot["x"][0] == pytest.approx(3 * math.cos(new))
    assert robot["y"][0] == pytest.approx(3 * math.sin(new))


@pytest.mark.parametrize(("turn_deg", "stands"), [(30.0, False), (89.9, False), (90.1, True)])
def test_turns_up_to_the_free_turn_limit_are_made_while_driving(turn_deg, stands) -> None:
    robot, params = robot_and_drive(2, free_turn_deg=90.0)
    moved = drive(robot[0], params[0], True, math.radians(turn_deg))
    assert moved is (not stands)
    # clockwise by the same angle: the same rule
    robot, params = robot_and_drive(2, free_turn_deg=90.0)
    assert drive(robot[0], params[0], True, -math.radians(turn_deg)) is (not stands)


def test_instant_turns_and_halts() -> None:
    robot, params = robot_and_drive(0, free_turn_deg=0.0, step=0.5)
    assert drive(robot[0], params[0], True, math.pi) is True  # turn_cycles 0: no standing
    assert robot["x"][0] == pytest.approx(-0.5)
    assert drive(robot[0], params[0], False, math.pi) is False  # not told to move: stays
    assert robot["x"][0] == pytest.approx(-0.5)


def test_the_engine_stands_turn_cycles_after_each_rotation() -> None:
    cfg = SimConfig.paper(
        cycles=600, robot={"turn_cycles": 3}, radio={"sigma_db": 1.0}, policy={"sws": 2}
    )
    tr = simulate(cfg, [2], trajectories=True).trajectories[(0, 2)]
    x, y = tr.robot_x.to_numpy(), tr.robot_y.to_numpy()
    step = np.hypot(np.diff(x), np.diff(y))  # step k: what cycle k did
    heading = np.arctan2(np.diff(y), np.diff(x))
    driving = np.flatnonzero(step > 0)
    turns = 0
    for a, b in zip(driving, driving[1:], strict=False):
        dh = abs((heading[b] - heading[a] + math.pi) % (2 * math.pi) - math.pi)
        if dh > math.radians(90.0) + 1e-9:
            turns += 1
            idle = ~tr.moved.to_numpy()[a + 1 : b] & ~tr.halted.to_numpy()[a + 1 : b]
            assert idle.sum() >= 3  # a direction change above 90° costs three cycles
    assert turns > 5


def test_the_heading_wraps_exactly_as_the_modulo_does() -> None:
    # set_heading skips the division for headings within one turn of [0, 2π): the result
    # must be the modulo's, bit for bit, there and everywhere else
    two_pi = 2.0 * math.pi
    rng = np.random.default_rng(7)
    edges = [0.0, -0.0, two_pi, -two_pi, 2 * two_pi, -1e-300, -5e-17, two_pi - 1e-15]
    edges += [math.nextafter(v, d) for v in (0.0, two_pi, -two_pi, 2 * two_pi) for d in (-9, 9)]
    values = np.concatenate([edges, rng.uniform(-3 * two_pi, 5 * two_pi, 20_000)])
    robot = np.zeros(1, dtype=ROBOT_DTYPE)
    params = np.zeros(1, dtype=DRIVE_DTYPE)
    for v in values:
        robot["heading"] = 1.0  # != v, so the drive sets it
        drive(robot[0], params[0], False, float(v))
        want = float(v) % two_pi
        assert robot["heading"][0] == want and math.copysign(1, robot["heading"][0]) == 1
        assert robot["cos_h"][0] == math.cos(want) and robot["sin_h"][0] == math.sin(want)


def test_pack_drive_and_pack_robots_fill_their_records_by_field() -> None:
    from hotcold.sim.motion import pack_drive, pack_robots

    cfg = SimConfig.paper(robot={"speed_kmh": 10.0, "turn_cycles": 3, "free_turn_deg": 20.0})
    d = pack_drive(cfg)
    assert d.dtype == DRIVE_DTYPE and d.shape == ()
    assert d["step_m"] == pytest.approx(10.0 / 3.6 * 0.5) and d["turn_cycles"] == 3
    assert d["free_turn_rad"] == pytest.approx(math.radians(20.0))
    assert d["substeps"] == 1  # the open field: one step a cycle
    world = cfg.with_(world={"substep_s": 0.1})
    assert pack_drive(world)["substeps"] == 5
    h = np.array([0.0, math.pi / 2, 4.0])
    r = pack_robots([1.0, 2.0, 3.0], [4.0, 5.0, 6.0], h)
    assert r.dtype == ROBOT_DTYPE and list(r["x"]) == [1.0, 2.0, 3.0]
    assert list(r["y"]) == [4.0, 5.0, 6.0] and list(r["heading"]) == list(h)
    assert np.array_equal(r["cos_h"], np.cos(h)) and np.array_equal(r["sin_h"], np.sin(h))
    assert not r["turn_left"].any() and not r["phase"].any() and not r["back_left"].any()
