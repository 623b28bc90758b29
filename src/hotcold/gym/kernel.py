"""The environment's compiled steps: the engine's world, one cycle at a time, for N robots.

A robot's episode is the engine's run (``hotcold.sim.kernel.run_cycles``) split at the
follower's decision: the agent takes the follower's place. The stages are the engine's own,
called in the engine's order, on the engine's records:

``observe`` (cycle ``k``, before the decision)
    the target's position at the start of the cycle (``mobility.advance_target``, one cycle
    of the run's mobility stream), ``metrics.book_cycle`` on the start-of-cycle distance
    (cycles ``0 .. cycles-1`` only), the reading (``radio.sample`` with fading draw ``k`` of
    the run's antenna-0 stream, ``rng.normal``; through the walls in a world with a wall
    loss), and, in a world, the ultrasonic ranges (``world.ultrasonic_ranges``).
``act`` (the decision)
    the command ``(move, heading + turn)`` to the drive (``motion.drive``, or
    ``motion.drive_world`` among walls, through the safety stage ``hotcold.safety`` on the
    robot's stage record), then ``metrics.after_step``.

So a robot whose actions are a follower's decisions lives the engine's run of the same seed:
the same target path, the same fading draws, the same KPIs. Every per-robot array has the
robot on axis 0; :func:`reset_envs` and :func:`step_envs` advance any set of robots in one
call (the single environment is a set of one).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hotcold.mobility import advance_target
from hotcold.policies.decision import NO_INDICATION, WINDOW_UNUSED
from hotcold.radio import sample
from hotcold.registry import CYCLE_ORDERS
from hotcold.rng import STREAM_FADING, STREAM_INTERFERENCE, STREAM_MOBILITY, normal, stream_key
from hotcold.safety import FORWARD
from hotcold.sim.metrics import after_step, book_cycle
from hotcold.sim.motion import drive, drive_world
from hotcold.world.geometry import ultrasonic_ranges, walls_crossed

# a leaf: no other module imports this one, so its compiled code is keyed by numba's check of
# this file and by the cache folder of every shared module it compiles (hotcold._jit_cache)
__hotcold_plugin__ = True

__all__ = ["ENV_DTYPE", "SETTING_DTYPE", "reset_envs", "step_envs"]

TARGET_MOVES_FIRST = CYCLE_ORDERS["target_moves_first"]

#: what the environment needs to know of its configuration besides the stages' records
SETTING_DTYPE = np.dtype(
    [
        ("cycles", np.int64),  # the episode's length
        ("target_first", np.int64),  # 1: the reading is taken after the target's move
        ("world", np.int64),  # 1: drive_world among the segments
        ("start_x", np.float64),  # the robot's start [m] and heading [rad]
        ("start_y", np.float64),
        ("start_heading", np.float64),
        ("start_cos", np.float64),  # its cosine and sine (as the engine computes them)
        ("start_sin", np.float64),
        ("target_x", np.float64),  # the target's start [m]
        ("target_y", np.float64),
        ("lost_dbm", np.float64),  # the value a lost reading shows in the observation
        ("halt_distance_m", np.float64),  # the reward's halt bonus applies within this
        ("halt_bonus", np.float64),  # added to the reward of a cycle halted that close
        ("range_fill_m", np.float64),  # a range sensor with no echo shows this
    ]
)
#: one robot's episode: the engine's per-run state outside the robot and metrics records
ENV_DTYPE = np.dtype(
    [
        ("k", np.int64),  # the cycle whose reading the robot holds
        ("mobility_key", np.uint64),
        ("fading_key", np.uint64),
        ("interference_key", np.uint64),
        ("target_x", np.float64),  # the target at the start of cycle k (ground truth)
        ("target_y", np.float64),
        ("distance_m", np.float64),  # robot-target at the start of cycle k
        ("read_distance_m", np.float64),  # where cycle k's reading was taken
        ("left_m", np.float64),  # the ultrasonic ranges at the start of cycle k
        ("right_m", np.float64),
    ]
)


@njit(cache=True, nogil=True, error_model="numpy")
def _observe(
    setting, radio, drv, mp, mob, script, segments, env, robot, metrics, tstate, rssi, lost, tgt
):
    """Cycle ``env.k``'s half before the decision (module docstring)."""
    k = env.k
    advance_target(mob, script, env.mobility_key, tstate, k, 1, tgt)
    tx = tgt[0, 0]
    ty = tgt[0, 1]
    rx = robot.x
    ry = robot.y
    d = math.sqrt((rx - tx) ** 2 + (ry - ty) ** 2)
    if k < setting.cycles:
        book_cycle(metrics, mp, k, d)
    qx = tx
    qy = ty
    d_read = d
    if setting.target_first == 1:
        qx = tgt[1, 0]
        qy = tgt[1, 1]
        d_read = math.sqrt((rx - qx) ** 2 + (ry - qy) ** 2)
    nw = 0
    if setting.world == 1 and radio.wall_loss_db > 0.0 and segments.shape[0] > 0:
        nw = walls_crossed(segments, rx, ry, qx, qy)
    reading, valid = sample(radio, d_read, normal(env.fading_key, k), nw, rx, ry,
                            env.interference_key, k)  # fmt: skip
    w = rssi.shape[0]
    for j in range(w - 1):  # the newest reading last
        rssi[j] = rssi[j + 1]
        lost[j] = lost[j + 1]
    rssi[w - 1] = reading if valid else setting.lost_dbm
    lost[w - 1] = 0 if valid else 1
    left = np.nan
    right = np.nan
    if setting.world == 1:
        left, right = ultrasonic_ranges(
            segments,
            rx,
            ry,
            robot.heading,
            drv.sensor_forward_m,
            drv.sensor_lateral_m,
            drv.sensor_half_angle_rad,
            drv.sensor_range_m,
        )
    env.left_m = setting.range_fill_m if math.isnan(left) else left
    env.right_m = setting.range_fill_m if math.isnan(right) else right
    env.target_x = tx
    env.target_y = ty
    env.distance_m = d
    env.read_distance_m = d_read


@njit(cache=True, nogil=True, error_model="numpy")
def reset_envs(
    which, seeds, settings, radios, drives, metrics_params, mobility, script, segments, envs,
    robots, stages, metrics,
    tstate, rssi, lost,
):  # fmt: skip
    """Start robot ``which[i]``'s episode with the engine's run of seed ``seeds[i]`` and
    observe its cycle 0. The configuration's records are one-record arrays."""
    setting = settings[0]
    radio = radios[0]
    drv = drives[0]
    mp = metrics_params[0]
    mob = mobility[0]
    tgt = np.empty((2, 2))
    for i in range(which.shape[0]):
        r = which[i]
        s = seeds[i]
        env = envs[r]
        env.k = 0
        env.mobility_key = stream_key(s, STREAM_MOBILITY)
        env.fading_key = stream_key(s, STREAM_FADING)  # antenna 0's stream
        env.interference_key = stream_key(s, STREAM_INTERFERENCE)
        rob = robots[r]
        rob.x = setting.start_x
        rob.y = setting.start_y
        rob.heading = setting.start_heading
        rob.cos_h = setting.start_cos
        rob.sin_h = setting.start_sin
        rob.turn_left = 0
        rob.phase = 0
        rob.rot_left = 0.0
        rob.rot_rate = 0.0
        rob.back_left = 0.0
        stg = stages[r]  # as hotcold.safety.pack_safety_state
        stg.mode = FORWARD
        stg.value = 0.0
        stg.turn_rad = 0.0
        stg.left_m = np.nan
        stg.right_m = np.nan
        stg.avoidances = 0
        m = metrics[r]
        m.sum_distance_m = 0.0
        m.cycles_in_range = 0
        m.cycles_in_halt = 0
        m.decisions = 0
        m.correct_decisions = 0
        m.window_true_sum = 0.0
        m.window_true_n = 0
        m.true_first = 0.0
        m.true_second = 0.0
        m.read_lag1 = 0.0
        m.read_lag2 = 0.0
        ts = tstate[r]
        ts[:] = 0.0
        ts[0] = ts[2] = ts[4] = setting.target_x  # initial_target_state's layout
        ts[1] = ts[3] = ts[5] = setting.target_y
        rssi[r, :] = setting.lost_dbm
        lost[r, :] = 1
        _observe(setting, radio, drv, mp, mob, script, segments, env, rob, m, ts, rssi[r],
                 lost[r], tgt)  # fmt: skip


@njit(cache=True, nogil=True, error_model="numpy")
def step_envs(
    actions, active, settings, radios, safeties, drives, metrics_params, mobility, script,
    segments, envs, robots, stages, metrics, tstate, rssi, lost, rewards, truncated, moved,
    avoidances,
):  # fmt: skip
    """Every ``active`` robot's decision ``actions[r] = (move > 0, turn [rad])``, then its
    next cycle's observation; ``rewards[r]`` is minus the new start-of-cycle distance, plus
    the halt bonus when it stood within the halt distance; ``truncated[r]`` once its
    episode's cycles are done."""
    setting = settings[0]
    radio = radios[0]
    safety = safeties[0]
    drv = drives[0]
    mp = metrics_params[0]
    mob = mobility[0]
    tgt = np.empty((2, 2))
    no_trace = np.empty((0, 2))
    for r in range(envs.shape[0]):
        if not active[r]:
            continue
        env = envs[r]
        rob = robots[r]
        m = metrics[r]
        rh = rob.heading
        move = actions[r, 0] > 0.0
        halted = not move
        heading = rh + actions[r, 1]
        events = 0
        if setting.world == 1:
            went, events, _ = drive_world(
                rob, drv, safety, stages[r], segments, move, heading, rh, no_trace
            )
        else:
            went = drive(rob, drv, move, heading)
        after_step(m, env.read_distance_m, halted, WINDOW_UNUSED, NO_INDICATION)
        env.k += 1
        _observe(setting, radio, drv, mp, mob, script, segments, env, rob, m, tstate[r],
                 rssi[r], lost[r], tgt)  # fmt: skip
        reward = -env.distance_m
        if halted and env.distance_m <= setting.halt_distance_m:
            reward += setting.halt_bonus
        rewards[r] = reward
        truncated[r] = env.k >= setting.cycles
        moved[r] = went
        avoidances[r] = events
