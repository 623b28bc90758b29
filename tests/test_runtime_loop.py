"""The robot runtime's loop: the same decisions as the batch engine, and a drive that is
always stopped (lost packets, bad readings, a source that dies, a drive that raises,
Ctrl-C, no readings)."""

from __future__ import annotations

import csv
import math
import time
from pathlib import Path

import numpy as np
import pytest

from hotcold.errors import ConfigError
from hotcold.policies import Controller, PolicyConfig
from hotcold.radio import RadioConfig
from hotcold.runtime.adapters.replay import ReplaySource
from hotcold.runtime.adapters.sim import SimDrive, SimRadio, SimRangers, SimWorld, rotation_rate
from hotcold.runtime.clock import SimClock
from hotcold.runtime.log import ReadingLog
from hotcold.runtime.loop import Follower, LoopConfig
from hotcold.runtime.protocols import Reading, SourceLost
from hotcold.safety import pack_safety
from hotcold.sim import SimConfig, simulate

LINK = RadioConfig().link_budget()


def follower_for(cfg: SimConfig, seed: int, source=None, **kw):
    """A runtime on the simulated world of ``cfg`` and ``seed``."""
    clock = SimClock()
    world = SimWorld(cfg, seed, clock)
    ctl = Controller(cfg.policy, world.link)
    ctl.reset(seed, math.radians(cfg.robot.start_heading_deg))
    loop = Follower(
        ctl,
        SimRadio(world) if source is None else source,
        world.drive,
        clock=clock,
        safety=pack_safety(cfg.robot.safety),
        rangers=SimRangers(world.drive),
        odometry=world.drive,
        config=LoopConfig(
            period_s=cfg.cycle_s, speed_mps=cfg.robot.speed_kmh / 3.6, stale_periods=10_000
        ),
        **kw,
    )
    return loop, world


class Recording:
    """Wraps a source: the robot's pose at each poll, and what the source returned."""

    def __init__(self, source, drive) -> None:
        self.source, self.drive = source, drive
        self.poses: list = []
        self.readings: list = []

    def poll(self, now):
        self.poses.append(self.drive.pose())
        out = self.source.poll(now)
        self.readings.extend(out)
        return out

    def close(self):
        self.source.close()


@pytest.mark.parametrize(
    "preset, overrides",
    [
        ("paper", {"radio": {"sigma_db": 4.0}}),  # turns of 2 cycles, lost readings
        ("reference", {"radio": {"sigma_db": 2.0}}),  # instant turns, target moves first
        ("prototype", {"radio": {"sigma_db": 4.0}}),  # 2.5 s turns, cleared windows
    ],
)
def test_a_simulated_follow_is_the_engine_s_run(preset: str, overrides: dict) -> None:
    """Same configuration and seed: the runtime on the simulated adapters gets the engine's
    readings and its robot is where the engine's robot is, cycle by cycle."""
    cfg = SimConfig.preset(preset, cycles=300, **overrides)
    seed = 7
    tr = simulate(cfg, [seed], trajectories=True).trajectories[(0, seed)]
    loop, world = follower_for(cfg, seed)
    rec = Recording(loop.source, world.drive)
    loop.source = rec
    summary = loop.run(cfg.cycles * cfg.cycle_s)
    assert summary.stop_reason == "duration" and summary.ticks == cfg.cycles
    assert summary.turns > 3
    z = np.array([np.nan if r.rssi_dbm is None else r.rssi_dbm for r in rec.readings])
    np.testing.assert_array_equal(np.isnan(z), np.isnan(tr["rssi_dbm"].to_numpy()))
    np.testing.assert_allclose(z, tr["rssi_dbm"].to_numpy(), atol=1e-9)
    np.testing.assert_allclose([p.x for p in rec.poses], tr["robot_x"], atol=1e-9)
    np.testing.assert_allclose([p.y for p in rec.poses], tr["robot_y"], atol=1e-9)


def write_replay(path: Path, readings) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time_s", "rssi_dbm"])
        for k, z in enumerate(readings):
            w.writerow([k * 0.5, "" if np.isnan(z) else repr(float(z))])


@pytest.mark.parametrize("preset", ["paper", "prototype"])
def test_the_replayed_readings_make_the_engine_s_decisions(preset: str, tmp_path: Path) -> None:
    """The engine's readings of a run, written as a CSV and replayed through the runtime,
    make its decisions: the robot moves when and where the engine's moved."""
    cfg = SimConfig.preset(preset, cycles=240, radio={"sigma_db": 5.0})
    seed = 11
    tr = simulate(cfg, [seed], trajectories=True).trajectories[(0, seed)]
    path = tmp_path / "engine.csv"
    write_replay(path, tr["rssi_dbm"].to_numpy())
    loop, world = follower_for(cfg, seed, source=None)
    loop.source = Recording(ReplaySource(path), world.drive)
    loop.log = ReadingLog(tmp_path / "replayed.csv")
    summary = loop.run()  # until the replay ends
    assert summary.source_lost and summary.ticks == cfg.cycles + 1
    poses = loop.source.poses[: cfg.cycles]
    np.testing.assert_allclose([p.x for p in poses], tr["robot_x"], atol=1e-9)
    np.testing.assert_allclose([p.y for p in poses], tr["robot_y"], atol=1e-9)
    rows = [r for r in csv.DictReader((tmp_path / "replayed.csv").open()) if r["x_m"]]
    assert len(rows) == cfg.cycles
    assert sum(float(r["turn_rad"]) != 0 for r in rows) == summary.turns >= 2


class ScriptedSource:
    """Returns the scripted list of readings at each poll; then ``end`` (an exception)."""

    def __init__(self, script, end=None) -> None:
        self.script = list(script)
        self.end = end
        self.polls = 0
        self.closed = False

    def poll(self, now):
        self.polls += 1
        if not self.script:
            if self.end is not None:
                raise self.end
            return []
        item = self.script.pop(0)
        if isinstance(item, BaseException):
            raise item
        return [Reading(now, z, None) if not isinstance(z, Reading) else z for z in item]

    def close(self):
        self.closed = True


class CountingDrive(SimDrive):
    """A simulated drive that records its stops and can fail on a command."""

    def __init__(self, clock, fail_on: str | None = None, fail_after: int = 0) -> None:
        super().__init__(clock, rotation_rate_rad_s=rotation_rate(1.0))
        self.fail_on = fail_on
        self.fail_after = fail_after
        self.stops = 0

    def _maybe_fail(self, name):
        if name == self.fail_on:
            if self.fail_after <= 0:
                raise OSError(f"motor port disconnected during {name}")
            self.fail_after -= 1

    def forward(self, speed_mps):
        self._maybe_fail("forward")
        super().forward(speed_mps)

    def rotate(self, angle_rad):
        self._maybe_fail("rotate")
        super().rotate(angle_rad)

    def stop(self):
        self.stops += 1
        super().stop()
        self._maybe_fail("stop")


def make_loop(source, drive=None, *, policy=None, stale=10, log=None):
    clock = SimClock()
    drive = drive or CountingDrive(clock)
    drive.clock = clock
    ctl = Controller(policy or PolicyConfig(sws=2, halt_dbm=-40.0), LINK)
    ctl.reset(0, 0.0)
    loop = Follower(
        ctl,
        source,
        drive,
        clock=clock,
        odometry=drive,
        config=LoopConfig(stale_periods=stale, speed_mps=1.0),
        log=log,
    )
    return loop, drive


def test_bad_readings_are_rejected_counted_and_the_period_counts_as_lost(
    tmp_path: Path,
) -> None:
    script = [
        [-60.0],
        [float("nan")],
        [float("inf"), 25.0],
        [-151.0, -160.0],
        [None],  # a lost packet, reported as such
        ["-60"],  # not a number
        [],  # nothing arrived
        [-61.0],
    ]
    log = ReadingLog(tmp_path / "log.csv")
    loop, drive = make_loop(ScriptedSource(script), log=log)
    s = loop.run(len(script) * 0.5)
    assert s.stop_reason == "duration" and s.ticks == len(script)
    assert s.rejected == {
        "rssi NaN": 1,
        "rssi infinite": 1,
        "rssi above 20 dBm": 1,
        "rssi below -150 dBm": 2,
        "rssi not a number": 1,
    }
    assert (s.accepted, s.lost, s.missing) == (2, 1, 5)  # NaN, inf+25, <-150, "-60", []
    assert s.steps == 2 + 1 + 5  # one controller step per period at least
    assert drive.stops >= 1 and s.drive_stopped
    events = [r["event"] for r in csv.DictReader((tmp_path / "log.csv").open())]
    assert events.count("rejected") == 6 and events[-1] == "stop"


def test_time_going_backwards_is_rejected() -> None:
    script = [[Reading(1.0, -60.0)], [Reading(0.5, -61.0), Reading(2.0, -62.0)]]
    loop, _ = make_loop(ScriptedSource(script))
    s = loop.run(1.0)
    assert s.rejected == {"time went backwards": 1} and s.accepted == 2


@pytest.mark.parametrize(
    "end, reason",
    [
        (SourceLost("unplugged"), "source lost: unplugged"),
        (OSError("serial read failed"), "source failed: OSError: serial read failed"),
    ],
)
def test_a_source_that_dies_stops_the_drive(end, reason: str) -> None:
    source = ScriptedSource([[-60.0]] * 6, end=end)
    loop, drive = make_loop(source)
    s = loop.run(100.0)
    assert s.stop_reason == reason and s.ticks == 7  # the 7th poll fails
    assert drive.commands[-1][1] == "stop" and s.drive_stopped and source.closed


@pytest.mark.parametrize("command", ["forward", "rotate"])
def test_a_drive_that_raises_is_stopped(command: str) -> None:
    # falling readings: cold after every pair of windows, so the loop rotates
    source = ScriptedSource([[-50.0 - k] for k in range(40)])
    clock = SimClock()
    drive = CountingDrive(clock, fail_on=command)
    loop, _ = make_loop(source, drive)
    s = loop.run(20.0)
    assert s.stop_reason == f"drive failed: OSError: motor port disconnected during {command}"
    assert not s.ok and drive.commands[-1][1] == "stop" and s.drive_stopped


def test_a_drive_whose_stop_fails_is_reported() -> None:
    clock = SimClock()
    drive = CountingDrive(clock, fail_on="stop")
    # the reference logic drives on at every reading: the only stop is the final one
    policy = PolicyConfig(variant="reference", sws=2, halt_dbm=-40.0)
    loop, _ = make_loop(ScriptedSource([[-60.0]] * 4), drive, policy=policy)
    s = loop.run(2.0)
    assert s.stop_reason == "duration" and not s.drive_stopped and drive.stops == 1


def test_ctrl_c_stops_the_drive() -> None:
    source = ScriptedSource([[-60.0], [-61.0], KeyboardInterrupt()])
    loop, drive = make_loop(source)
    with pytest.raises(KeyboardInterrupt):
        loop.run(60.0)
    assert loop.summary.stop_reason == "interrupted" and loop.summary.drive_stopped
    assert drive.commands[-1][1] == "stop"


def test_no_reading_for_n_periods_stops_the_drive() -> None:
    source = ScriptedSource([[-60.0], [-61.0]] + [[None]] * 3 + [[]] * 100)
    loop, drive = make_loop(source, stale=7)
    s = loop.run(100.0)
    assert s.stop_reason == "stale: no valid reading for 7 periods (3.5 s)"
    assert s.ticks == 2 + 7 and drive.commands[-1][1] == "stop" and not s.ok


def test_a_direction_change_is_rotate_then_forward() -> None:
    # SWS 2, cold at the 4th reading: rotate by φ (1 s at this drive's rate), then forward
    source = ScriptedSource([[-50.0], [-50.0], [-60.0], [-60.0]] + [[-60.0]] * 6)
    loop, drive = make_loop(source)
    loop.run(5.0)
    cmds = [(round(t, 6), c) for t, c, _ in drive.commands]
    i = next(k for k, (_, c) in enumerate(cmds) if c == "rotate")
    assert cmds[i][0] == 1.5  # the 4th reading's period
    assert math.degrees(drive.commands[i][2]) == pytest.approx(137.0)
    # the rotation takes 1 s (to 2.5 s); the reading of 2.0 s asks to move, but forward
    # waits for the rotation; at 2.5 s Algorithm 1 stands (the first window of the next
    # pair closes), so forward driving resumes at 3.0 s
    assert cmds[i + 1] == (3.0, "forward")


def test_an_obstacle_is_avoided_by_the_rule_of_section_5_2_1() -> None:
    """A wall 0.2 m ahead of both sensors while driving: back 10 cm, turn 45°, drive on."""
    clock = SimClock()
    drive = SimDrive(clock, rotation_rate_rad_s=rotation_rate(1.0))
    seen = []

    def wall(x, y, h):  # a wall across the robot's path at x = 3 m
        d = 3.0 - x if abs(math.cos(h)) > 0.9 and math.cos(h) > 0 else math.inf
        seen.append(d)
        return (d, d) if d < 2.55 else (math.nan, math.nan)

    ctl = Controller(PolicyConfig(sws=1000, halt_dbm=-40.0), LINK)  # never decides
    loop = Follower(
        ctl,
        ScriptedSource([[-60.0]] * 40),
        drive,
        clock=clock,
        safety=pack_safety("ultrasonic"),
        rangers=SimRangers(drive, wall),
        odometry=drive,
        config=LoopConfig(speed_mps=1.0, stale_periods=100),
    )
    s = loop.run(6.0)
    names = [c for _, c, _ in drive.commands]
    i = names.index("reverse")
    assert s.avoidances == 1 and names[i : i + 3] == ["reverse", "rotate", "forward"]
    assert drive.commands[i][2] == pytest.approx(0.10)
    assert drive.commands[i + 1][2] == pytest.approx(math.radians(45.0))
    # at 1 m/s from x = 0, checked every 0.05 s: triggered within 5 cm of the 25 cm
    assert 2.75 < drive.commands[i][0] * 1.0 <= 2.80 + 1e-9


def test_readings_while_turning_clear_the_prototype_s_window(tmp_path: Path) -> None:
    cfg = SimConfig.preset("prototype", cycles=200, radio={"sigma_db": 6.0})
    loop, _ = follower_for(cfg, 3, log=ReadingLog(tmp_path / "p.csv"))
    s = loop.run(100.0)
    rows = list(csv.DictReader((tmp_path / "p.csv").open()))
    cleared = [r for r in rows if r["window"] == "cleared"]
    assert s.turns > 0 and len(cleared) >= 4 * s.turns - 4  # 4 readings per 2.5 s turn
    assert all(r["turning"] == "1" for r in cleared)


def test_a_simulated_minute_runs_faster_than_real_time() -> None:
    cfg = SimConfig.preset("paper", radio={"sigma_db": 3.0})
    loop, _ = follower_for(cfg, 1)
    loop.run(1.0)  # compile and load first
    loop, world = follower_for(cfg, 1)
    t0 = time.perf_counter()
    s = loop.run(60.0)
    wall = time.perf_counter() - t0
    assert s.ticks == 120 and world.clock.now() == pytest.approx(60.0)
    assert wall < 60.0 / 10  # a property of the simulated clock, not a benchmark


def test_bad_loop_settings_are_refused() -> None:
    with pytest.raises(ConfigError, match="period_s"):
        LoopConfig(period_s=0.0)
    with pytest.raises(ConfigError, match="stale_periods"):
        LoopConfig(stale_periods=0)
    with pytest.raises(ConfigError, match="control_period_s"):
        LoopConfig(period_s=0.5, control_period_s=1.0)
    with pytest.raises(ConfigError, match="speed_mps"):
        LoopConfig(speed_mps=math.nan)
    loop, _ = make_loop(ScriptedSource([]))
    with pytest.raises(ConfigError, match="duration_s"):
        loop.run(-1.0)


def test_a_follow_in_the_testbed_hall_avoids_its_walls() -> None:
    """The simulated rangers are the world's compiled ultrasonic model and the simulated
    drive stops its disc at walls: driving at the hall's east wall triggers the avoidance
    rule, and the robot stays inside the hall."""
    cfg = SimConfig.preset(
        "paper",
        arena={"width_m": 35.0, "height_m": 40.0},
        mobility={"model": "static", "start": (5.0, 5.0)},
        robot={"start": (30.0, 20.0), "start_heading_deg": 0.0, "safety": "ultrasonic"},
        world={"hall": {"width_m": 35.0, "height_m": 40.0}},
        radio={"sigma_db": 2.0},
    )
    loop, world = follower_for(cfg, 2)
    loop.rangers = world.rangers()
    xs = []
    drive_pose = world.drive.pose

    def pose():
        p = drive_pose()
        xs.append((p.x, p.y))
        return p

    world.drive.pose = pose
    s = loop.run(60.0)
    assert s.avoidances >= 1 and world.drive.contacts == 0
    r = cfg.robot.geometry.radius_m
    assert all(r <= x <= 35.0 - r and r <= y <= 40.0 - r for x, y in xs)


def test_the_status_of_each_period_shows_the_compared_windows() -> None:
    cfg = SimConfig.preset("paper", cycles=200, radio={"sigma_db": 5.0})
    seen = []
    loop, _ = follower_for(cfg, 4, on_tick=seen.append)
    s = loop.run(100.0)
    assert len(seen) == s.ticks == 200
    assert [round(t.time_s, 9) for t in seen] == [k * 0.5 for k in range(200)]
    compared = {(t.compared_dbm, t.indication) for t in seen if t.indication}
    assert len(compared) > 5
    for values, indication in compared:  # Algorithm 1: cold when the second value is lower
        assert len(values) == 2 and indication == ("cold" if values[1] < values[0] else "hot")
