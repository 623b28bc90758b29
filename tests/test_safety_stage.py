"""The safety stage (``hotcold.safety``): its state machine against a plain reference, its
registry of rules, a reverse cut short by a wall, and the engine's drive and the runtime's
loop executing the same primitives for the same walls."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from hotcold.errors import ConfigError
from hotcold.safety import (
    FORWARD,
    RESUME,
    REVERSE,
    ROTATE,
    SAFETY_DTYPE,
    STAND,
    SafetyStage,
    pack_safety,
    pack_safety_state,
)
from hotcold.safety_rules import (
    SafetyRule,
    get_safety_rule,
    register_safety_rule,
    safety_rule_names,
)
from hotcold.sim import SimConfig
from hotcold.sim.motion import DRIVE_DTYPE, ROBOT_DTYPE, drive_world, pack_drive, set_heading
from hotcold.world import WorldConfig, clearance

DEG = math.pi / 180.0
BUILT_IN = ["none", "ultrasonic", "ultrasonic_prototype"]


class ReferenceStage:
    """The stage written plainly from its documentation (section 5.2.1 of the paper)."""

    def __init__(self, rule: SafetyRule) -> None:
        self.rule = rule
        self.mode = "follow"
        self.turn = 0.0
        self.avoidances = 0

    def step(self, move: bool, left: float, right: float):
        assert self.mode == "follow"
        if not move:
            return ("stand", 0.0)
        r = self.rule
        near_l = r.senses and left < r.min_range_m  # NaN compares False: sees nothing
        near_r = r.senses and right < r.min_range_m
        if not (near_l or near_r):
            return ("forward", 0.0)
        if near_l and near_r:
            turn = math.radians(r.turn_both_deg)
        elif near_r:
            turn = math.radians(r.turn_side_deg)  # away from the right: to the left
        else:
            turn = -math.radians(r.turn_side_deg)
        self.avoidances += 1
        self.turn = turn
        if r.back_m > 0:
            self.mode = "reverse"
            return ("reverse", r.back_m)
        self.mode = "rotate"
        return ("rotate", turn)

    def done(self):
        if self.mode == "reverse":
            self.mode = "rotate"
            return ("rotate", self.turn)
        self.mode = "follow"
        return ("resume", 0.0)


NAMES = {FORWARD: "forward", STAND: "stand", REVERSE: "reverse", ROTATE: "rotate", RESUME: "resume"}


def named(result):
    primitive, value = result
    return NAMES[primitive], value


# --- the state machine --------------------------------------------------------------------


def test_both_sensors_back_up_then_turn_45_degrees() -> None:
    stage = SafetyStage(pack_safety("ultrasonic"))
    assert stage.following and stage.senses
    assert named(stage.step(True, 0.20, 0.10)) == ("reverse", pytest.approx(0.10))
    assert not stage.following
    assert named(stage.done()) == ("rotate", pytest.approx(45.0 * DEG))
    assert not stage.following
    assert named(stage.done()) == ("resume", 0.0)
    assert stage.following
    st0 = stage.state[0]
    assert (st0["avoidances"], st0["left_m"], st0["right_m"]) == (1, 0.20, 0.10)


@pytest.mark.parametrize(("left", "right", "turn"), [(1.0, 0.2, 10.0), (0.2, 1.0, -10.0)])
def test_one_side_turns_away_from_it(left: float, right: float, turn: float) -> None:
    stage = SafetyStage(pack_safety("ultrasonic"))
    assert named(stage.step(True, left, right)) == ("reverse", pytest.approx(0.10))
    assert named(stage.done()) == ("rotate", pytest.approx(turn * DEG))


def test_nan_ranges_see_nothing() -> None:
    stage = SafetyStage(pack_safety("ultrasonic"))
    assert named(stage.step(True, math.nan, math.nan)) == ("forward", 0.0)
    assert named(stage.step(True, math.nan, 0.24)) == ("reverse", pytest.approx(0.10))
    assert named(stage.done()) == ("rotate", pytest.approx(10.0 * DEG))  # to the left


def test_the_threshold_itself_is_clear_and_standing_is_never_replaced() -> None:
    stage = SafetyStage(pack_safety("ultrasonic"))
    assert named(stage.step(True, 0.25, 0.25)) == ("forward", 0.0)
    assert named(stage.step(False, 0.01, 0.01)) == ("stand", 0.0)  # only forward is guarded
    assert stage.following and stage.state["avoidances"][0] == 0


def test_the_published_program_turns_without_backing_up() -> None:
    stage = SafetyStage(pack_safety("ultrasonic_prototype"))
    assert named(stage.step(True, 0.1, 0.1)) == ("rotate", pytest.approx(math.pi))
    assert named(stage.done()) == ("resume", 0.0)


def test_no_rule_reads_nothing_and_never_replaces_a_command() -> None:
    stage = SafetyStage(pack_safety("none"))
    assert not stage.senses
    assert named(stage.step(True, 0.0, 0.0)) == ("forward", 0.0)


rng_range = st.one_of(st.just(math.nan), st.floats(0.0, 0.6))


@settings(max_examples=40, deadline=None)
@given(
    st.sampled_from(BUILT_IN),
    st.lists(st.tuples(st.booleans(), rng_range, rng_range), min_size=1, max_size=40),
)
def test_the_compiled_stage_is_the_reference(name: str, events) -> None:
    """Any sequence of commands and ranges (each manoeuvre's primitives reported done as
    they come): the compiled stage yields the reference's primitives and counts."""
    stage = SafetyStage(pack_safety(name))
    ref = ReferenceStage(get_safety_rule(name))
    for move, left, right in events:
        got, want = named(stage.step(move, left, right)), ref.step(move, left, right)
        assert got[0] == want[0] and got[1] == pytest.approx(want[1], abs=0)
        while not stage.following:
            got, want = named(stage.done()), ref.done()
            assert got[0] == want[0] and got[1] == pytest.approx(want[1], abs=0)
        assert ref.mode == "follow"
    assert stage.state["avoidances"][0] == ref.avoidances


def test_a_state_starts_following_with_no_ranges() -> None:
    s = pack_safety_state(3)
    assert list(s["mode"]) == [FORWARD] * 3 and np.isnan(s["left_m"]).all()
    assert s["avoidances"].sum() == 0


# --- the registry ---------------------------------------------------------------------


def test_the_built_in_rules_are_registered_with_the_papers_values() -> None:
    assert safety_rule_names()[:3] == BUILT_IN
    rec = pack_safety("ultrasonic")
    assert rec["senses"] == 1
    assert (rec["min_range_m"], rec["back_m"]) == (0.25, 0.10)
    assert rec["turn_both_rad"] == math.radians(45.0)
    assert rec["turn_side_rad"] == math.radians(10.0)
    assert pack_safety("none")["senses"] == 0


def test_a_users_rule_is_registered_configured_and_run() -> None:
    rule = SafetyRule(
        "test_cautious",
        "a wider berth: 50 cm, back 20 cm, 90° or 30°",
        min_range_m=0.5,
        back_m=0.2,
        turn_both_deg=90.0,
        turn_side_deg=30.0,
    )
    register_safety_rule(rule)
    register_safety_rule(rule)  # the same rule again: nothing changes
    cfg = SimConfig.paper(robot={"safety": "test_cautious"})
    assert cfg.robot.safety == "test_cautious"
    stage = SafetyStage(pack_safety(cfg.robot.safety))
    assert named(stage.step(True, 0.45, 0.9)) == ("reverse", pytest.approx(0.2))
    assert named(stage.done()) == ("rotate", pytest.approx(-30.0 * DEG))
    with pytest.raises(ConfigError, match="already registered"):
        register_safety_rule(SafetyRule("test_cautious", "other", min_range_m=0.3))


def test_unknown_and_bad_rules_are_refused_by_name() -> None:
    with pytest.raises(ValidationError, match="unknown safety rule 'ultrasonik'; did you mean"):
        SimConfig.paper(robot={"safety": "ultrasonik"})
    with pytest.raises(ConfigError, match="min_range_m must be a number"):
        SafetyRule("bad", "x", min_range_m=math.nan)
    with pytest.raises(ConfigError, match="lower-case Python identifier"):
        SafetyRule("Bad Name", "x")
    with pytest.raises(ConfigError, match="senses must be True or False"):
        SafetyRule("bad", "x", senses=1)
    with pytest.raises(ConfigError, match="expected a SAFETY_DTYPE record"):
        SafetyStage(np.zeros((), dtype=[("x", float)]))


# --- the drive executes the primitives ------------------------------------------------------


def world_drive(substep_s: float = 0.025, cycle_s: float | None = None):
    cfg = SimConfig.paper(
        robot={"speed_kmh": 3.6, "safety": "ultrasonic"}, world={"substep_s": substep_s}
    )
    rec = np.zeros(1, dtype=DRIVE_DTYPE)
    rec[0] = pack_drive(cfg)
    if cycle_s is not None:  # one integration step per call: a call per control period
        rec["cycle_s"] = cycle_s
        rec["substeps"] = 1
        rec["turn_cycles"] = 0
    return rec


def robot_at(x: float, y: float, heading: float):
    rob = np.zeros(1, dtype=ROBOT_DTYPE)
    rob["x"] = x
    rob["y"] = y
    set_heading(rob[0], heading)
    return rob


def test_a_wall_met_while_backing_up_ends_the_reverse_and_the_turn_follows() -> None:
    """A wall 24 cm ahead of the sensors and one 3 cm behind the body: the reverse of 10 cm
    stops at the wall behind, the stage is told and yields its 45° rotation at once."""
    drv = world_drive()
    seg = np.array([[0.34, -5.0, 0.34, 5.0], [-0.165, -5.0, -0.165, 5.0]])
    saf = np.zeros(1, dtype=SAFETY_DTYPE)
    saf[0] = pack_safety("ultrasonic")
    stage = pack_safety_state(1)
    rob = robot_at(0.0, 0.0, 0.0)
    trace = np.zeros((200, 2))
    moved, events, n = drive_world(rob[0], drv[0], saf[0], stage[0], seg, True, 0.0, 0.0, trace)
    assert moved and events == 1
    assert rob["x"][0] == pytest.approx(-0.03, abs=1e-8)  # 3 cm back of the asked 10 cm
    assert trace[:n, 0].min() >= -0.03 - 1e-8
    assert clearance(seg, rob["x"][0], rob["y"][0]) >= 0.135 - 1e-7
    assert stage["mode"][0] == ROTATE and stage["value"][0] == pytest.approx(45.0 * DEG)
    assert rob["heading"][0] > 0.0  # already turning
    for _ in range(3):
        h = rob["heading"][0]
        drive_world(rob[0], drv[0], saf[0], stage[0], seg, False, h, h, trace)
    assert stage["mode"][0] == FORWARD and rob["turn_left"][0] == 0
    assert rob["heading"][0] == pytest.approx(45.0 * DEG)
    assert stage["avoidances"][0] == 1


PERIOD_S = 0.05  # the runtime's control period, and the engine's integration step here
RATE = math.radians(50.0)  # [rad/s]: every turn of the rules takes whole control periods


def engine_primitives(seg, x, heading, speed, rule, duration_s):
    """The manoeuvre primitives the engine's drive executes, driving on from ``(x, 0)`` at
    ``heading`` (one call per control period), read off the stage's state:
    ``[(name, value), ...]``."""
    drv = world_drive(cycle_s=PERIOD_S)
    drv["speed_m_s"] = speed
    drv["rotation_rad_s"] = RATE
    saf = np.zeros(1, dtype=SAFETY_DTYPE)
    saf[0] = pack_safety(rule)
    stage = pack_safety_state(1)
    rob = robot_at(x, 0.0, heading)
    trace = np.zeros((0, 2))
    seen = []
    last = (FORWARD, 0)
    for _ in range(round(duration_s / PERIOD_S)):
        h = rob["heading"][0]
        drive_world(rob[0], drv[0], saf[0], stage[0], seg, True, h, h, trace)
        now = (int(stage["mode"][0]), int(stage["avoidances"][0]))
        if now != last and now[0] != FORWARD:
            seen.append((NAMES[now[0]], float(stage["value"][0])))
        last = now
    return seen


def runtime_primitives(seg, x, heading, speed, rule, duration_s):
    """The primitives the runtime's loop gives its drive among the same walls, from the
    same start: ``[(name, value), ...]`` and the run's summary."""
    from hotcold.policies import Controller, PolicyConfig
    from hotcold.radio import RadioConfig
    from hotcold.runtime.adapters.sim import SimDrive, SimRangers
    from hotcold.runtime.clock import SimClock
    from hotcold.runtime.loop import Follower, LoopConfig
    from hotcold.runtime.protocols import Reading
    from hotcold.world import ultrasonic_ranges

    class Steady:  # one reading a period that never makes Hot-Cold decide
        def poll(self, now):
            return [Reading(now, -60.0, None)]

        def close(self):
            pass

    def sensor(px, py, h):  # the engine's sensors (pack_drive of the default geometry)
        return ultrasonic_ranges(seg, px, py, h, 0.10, 0.0875, math.pi / 2, 2.55)

    clock = SimClock()
    drive = SimDrive(
        clock,
        speed_mps=speed,
        rotation_rate_rad_s=RATE,
        reverse_speed_mps=speed,
        x=x,
        heading=heading,
        walls=seg,
    )
    ctl = Controller(PolicyConfig(sws=1000, halt_dbm=-40.0), RadioConfig().link_budget())
    ctl.reset(0, heading)
    loop = Follower(
        ctl,
        Steady(),
        drive,
        clock=clock,
        safety=pack_safety(rule),
        rangers=SimRangers(drive, sensor),
        odometry=drive,
        config=LoopConfig(speed_mps=speed, control_period_s=PERIOD_S, stale_periods=10_000),
    )
    summary = loop.run(duration_s)
    out = [(c, v) for _, c, v in drive.commands if c in ("reverse", "rotate")]
    return out, summary


@pytest.mark.parametrize("rule", ["ultrasonic", "ultrasonic_prototype"])
def test_the_engine_and_the_runtime_execute_the_same_primitives(rule: str) -> None:
    """A robot told only to drive on, 1 m inside a dead end 1 m wide and 3 m deep, 5° off
    its axis, driven by the engine's drive (one integration step per 0.05 s) and by the
    runtime's loop (a check every 0.05 s) on the same walls, speeds and rates (each turn a
    whole number of periods, so that both read the same ranges): the same manoeuvres,
    primitive for primitive, both sides and both sensors among them."""
    half = 0.5
    seg = WorldConfig(walls=[[(0, half), (3, half), (3, -half), (0, -half)]]).segments()
    heading = 5.0 * DEG
    engine = engine_primitives(seg, 1.0, heading, 1.0, rule, 30.0)
    runtime, summary = runtime_primitives(seg, 1.0, heading, 1.0, rule, 30.0)
    turns = {round(v / DEG, 6) for kind, v in engine if kind == "rotate"}
    assert len(turns) >= 3  # left, right and both-sensor turns
    assert summary.avoidances >= 4
    assert runtime == engine
