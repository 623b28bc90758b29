"""The engine's compiled loop: one short pipeline of stages per run and cycle.

Axis 0 of every per-run array is the run (one robot/target pair); a block of ``nc``
settings × ``ns`` seeds holds run ``c·ns + s``. Seeds are spread over the cores with
``prange`` (one thread start-up per block); for each seed, chunk by chunk, the target's path
(``hotcold.mobility``) and the fading draws (``hotcold.rng``) are prepared once and read by
every run of that seed. Per run and cycle ``k``:

  1. ``metrics.book_cycle``  KPIs from the distance at the start of the cycle;
  2. the reading's distance: from the target at the start of the cycle (``reading_first``)
     or after its move (``target_moves_first``, the published simulator's order);
  3. ``radio.sample``        path loss, shadowing (its σ from ``radio.sigma_at``: constant,
                             or by cycle and the robot's position), loss below the
                             sensitivity, Wi-Fi interference at the robot's position (a
                             three-antenna robot also samples antennas 1 and 2, placed by
                             ``motion.antenna_position``, with fading from streams of their
                             own, so antenna 0 keeps every policy's common random numbers;
                             the three share the cycle's interference draws);
  4. ``follower_step``       the decision, from the reading and the robot's own pose only,
                             then ``signal_loss_rule`` (``hotcold.policies.core``);
  5. ``motion.drive``        turn time, free-turn rule, one step; or, in a world with walls
                             (``runs.world``), ``motion.drive_world``: sub-stepped motion
                             with the ultrasonic ranges and the safety stage
                             (``hotcold.safety``: the command and the ranges become drive
                             primitives) before every forward step, cut at the first contact
                             with a wall (in the open field nothing can be hit and the
                             command is driven as it is);
  6. ``metrics.after_step``  halts, and the scoring of the Hot/Cold indication.

The loop and the seed loop are templates: ``hotcold.policies.codegen`` binds
``follower_step`` to each follower a run uses (and ``GENERAL``, ``advance_run``) and
compiles the entry points ``simulate_block``/``simulate_block_serial`` for exactly those
followers; no follower is named here. A run's loop is the open field's (``GENERAL`` false: no
world, one antenna, no trajectory recorded; :func:`in_open_field`) or the general one.

A world's walls are ``segments[n, 4]`` (``hotcold.world``; empty in an open field); with
``wall_loss_db`` the reading of step 3 loses that much per wall between robot and target
(``radio.through_walls``, inside ``radio.sample``, before any interference).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hotcold.mobility import advance_target
from hotcold.policies.core import signal_loss_rule
from hotcold.radio import sample
from hotcold.registry import CYCLE_ORDERS
from hotcold.rng import normal
from hotcold.sim.metrics import after_step, book_cycle
from hotcold.sim.motion import antenna_position, drive, drive_world
from hotcold.world.geometry import ultrasonic_ranges, walls_crossed

__all__ = [
    "PARALLEL_MIN_WORK",
    "SETTING_DTYPE",
    "TRAJ_DTYPE",
    "TRAJ_FIELDS",
    "in_open_field",
    "run_cycles",
    "simulate_seed",
]

#: below this many robot-cycles a block runs on one thread: starting the worker threads
#: would cost more than the work
PARALLEL_MIN_WORK = 65_536

TARGET_MOVES_FIRST = CYCLE_ORDERS["target_moves_first"]

#: what the engine needs to know of each setting (configuration) besides its stages' records
SETTING_DTYPE = np.dtype(
    [
        ("cycle_order", np.int64),  # CYCLE_ORDERS code
        ("antennas", np.int64),  # readings per broadcast: 1, or 3 (trilateration three_probe)
        ("antenna_spacing_m", np.float64),  # three antennas: distance between them
        ("world", np.int64),  # 1: drive_world among the segments (0: the open field's drive)
    ]
)
#: one cycle of a recorded trajectory (``simulate(..., trajectories=...)``): a record per
#: cycle, every field a float64 (``halted``, ``moved``: 1.0 or 0.0), written by name
TRAJ_DTYPE = np.dtype(
    [
        ("target_x", np.float64),
        ("target_y", np.float64),
        ("robot_x", np.float64),
        ("robot_y", np.float64),
        ("distance_m", np.float64),
        ("rssi_dbm", np.float64),  # NaN: the reading was lost
        ("halted", np.float64),
        ("moved", np.float64),
        ("robot_heading", np.float64),  # [rad] at the start of the cycle
        ("left_m", np.float64),  # ultrasonic ranges at the start of the cycle (NaN: no echo,
        ("right_m", np.float64),  # or no world)
        ("avoidances", np.float64),  # avoidance manoeuvres started in the cycle
    ]
)
#: the trajectory's columns, in order
TRAJ_FIELDS = TRAJ_DTYPE.names


#: the records of ``setting_records`` (one entry per setting), by position, the block's
#: follower's parameters last. A flat tuple: numba's parallel loop does not take a tuple of
#: arrays nested in its arguments
(
    SETTING_SETTINGS,
    SETTING_RADIO,
    SETTING_SAFETY,
    SETTING_DRIVE,
    SETTING_METRICS,
    SETTING_FOLLOWER,
) = range(6)
#: the records of ``run_records`` (one entry per run), the follower's state last
RUN_TRAJ_ROWS, RUN_BUF, RUN_ROBOT, RUN_SAFETY, RUN_METRICS, RUN_TRAJ, RUN_FOLLOWER = range(7)

#: bound by ``hotcold.policies.codegen``: False in the loop of the runs in the open field,
#: True in the general one (a constant of each compiled copy)
GENERAL = True


def follower_step(p, s, buf, reading, valid, x, y, h, aux, turning):  # pragma: no cover
    """Placeholder: ``hotcold.policies.codegen.bind`` replaces it by a follower's step."""
    raise NotImplementedError("run_cycles runs only as bound by hotcold.policies.codegen")


def advance_run(  # pragma: no cover
    c, r, k0, nk, targets, fading, ikey, segments, setting_records, run_records, aux, no_trace
):
    """Placeholder: ``hotcold.policies.codegen`` binds the generated ``_advance_run``."""
    raise NotImplementedError("simulate_seed runs only as bound by hotcold.policies.codegen")


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def in_open_field(setting, traj_row: int) -> bool:
    """Whether a run takes the open field's loop: no world, one antenna, no trajectory."""
    return setting.world == 0 and setting.antennas == 1 and traj_row < 0


def run_cycles(
    pol,
    st,
    c: int,
    r: int,
    k0: int,
    nk: int,
    targets: np.ndarray,
    fading: np.ndarray,
    ikey: np.uint64,
    segments: np.ndarray,
    settings: np.ndarray,
    radio: np.ndarray,
    safety: np.ndarray,
    drive_params: np.ndarray,
    metrics_params: np.ndarray,
    traj_rows: np.ndarray,
    buf: np.ndarray,
    robot: np.ndarray,
    stage: np.ndarray,
    metrics: np.ndarray,
    traj: np.ndarray,
    aux: np.ndarray,
    no_trace: np.ndarray,
) -> None:
    """Advance run ``r`` of setting ``c`` by ``nk`` cycles from cycle ``k0`` (the pipeline
    above), its follower's parameter record ``pol`` and state record ``st``, its seed's
    target positions in ``targets[nk+1, 2]``, its fading draws in ``fading[antenna, nk]``
    and its interference stream's key ``ikey``; the other records are the fixed ones of
    ``setting_records`` and ``run_records`` (``SETTING_*``, ``RUN_*``), passed one by one so
    that the loop's compiled code depends on its own follower's records only (and so serves
    every block in which that follower runs). A template (module docstring): ``GENERAL``
    false says that the run has no world, one antenna and no trajectory, and the loop is
    specialised to it. ``aux`` (6 values) and ``no_trace`` (0 × 2) are scratch arrays."""
    setting = settings[c]
    target_first = setting.cycle_order == TARGET_MOVES_FIRST
    rad = radio[c]
    saf = safety[c]
    drv = drive_params[c]
    mp = metrics_params[c]
    bufr = buf[r]
    rob = robot[r]
    stg = stage[r]
    m = metrics[r]
    spacing = setting.antenna_spacing_m
    aux[:] = np.nan  # antennas 1 and 2: x, y, reading (NaN: none or lost)
    # the general loop's cases; ``if GENERAL:`` blocks (a constant) are left out of the open
    # field's loop when it is compiled
    row = -1
    three = False
    world = False
    walls = False
    if GENERAL:
        row = traj_rows[r]
        three = setting.antennas == 3
        world = setting.world == 1
        walls = world and rad.wall_loss_db > 0.0 and segments.shape[0] > 0
    for j in range(nk):
        tx = targets[j, 0]
        ty = targets[j, 1]
        rx = rob.x
        ry = rob.y
        dx = rx - tx
        dy = ry - ty
        d = math.sqrt(dx * dx + dy * dy)
        book_cycle(m, mp, k0 + j, d)
        d_read = d
        qx = tx  # where the target is when the reading is taken
        qy = ty
        if target_first:
            qx = targets[j + 1, 0]
            qy = targets[j + 1, 1]
            ex = rx - qx
            ey = ry - qy
            d_read = math.sqrt(ex * ex + ey * ey)
        nw = 0
        if GENERAL:  # noqa: SIM102 - a constant alone: the open field's copy drops the block
            if walls:
                nw = walls_crossed(segments, rx, ry, qx, qy)
        reading, valid = sample(rad, d_read, fading[0, j], nw, rx, ry, ikey, k0 + j)
        if GENERAL:  # noqa: SIM102 - (as above)
            if three:
                for a in range(2):
                    ax, ay = antenna_position(rob, 1.0 - 2.0 * a, spacing)
                    nw = walls_crossed(segments, ax, ay, qx, qy) if walls else 0
                    za, ok = sample(
                        rad,
                        math.hypot(ax - qx, ay - qy),
                        fading[1 + a, j],
                        nw,
                        ax,
                        ay,
                        ikey,
                        k0 + j,
                    )
                    aux[3 * a] = ax
                    aux[3 * a + 1] = ay
                    aux[3 * a + 2] = za if ok else np.nan
        rh = rob.heading
        turning = rob.turn_left > 0
        move, heading, halted, win, ind = follower_step(
            pol, st, bufr, reading, valid, rx, ry, rh, aux, turning
        )
        move, heading, halted, win, ind = signal_loss_rule(
            pol, st, valid, rh, move, heading, halted, win, ind
        )
        if GENERAL:
            left = np.nan
            right = np.nan
            if row >= 0 and world:
                left, right = ultrasonic_ranges(
                    segments,
                    rx,
                    ry,
                    rh,
                    drv.sensor_forward_m,
                    drv.sensor_lateral_m,
                    drv.sensor_half_angle_rad,
                    drv.sensor_range_m,
                )
            events = 0
            if world:
                moved, events, _ = drive_world(
                    rob, drv, saf, stg, segments, move, heading, rh, no_trace
                )
            else:
                moved = drive(rob, drv, move, heading)
            after_step(m, d_read, halted, win, ind)
            if row >= 0:
                out = traj[row, k0 + j]
                out.target_x = tx
                out.target_y = ty
                out.robot_x = rx
                out.robot_y = ry
                out.distance_m = d
                out.rssi_dbm = reading if valid else np.nan
                out.halted = 1.0 if halted else 0.0
                out.moved = 1.0 if moved else 0.0
                out.robot_heading = rh
                out.left_m = left
                out.right_m = right
                out.avoidances = events
        else:
            drive(rob, drv, move, heading)
            after_step(m, d_read, halted, win, ind)


#: the work arrays of one thread's seed loop, in the order of ``scratch``
SCRATCH_TARGETS, SCRATCH_FADING, SCRATCH_AUX, SCRATCH_NO_TRACE = range(4)


def scratch_arrays(threads: int, chunk: int) -> tuple[np.ndarray, ...]:
    """The seed loops' work arrays, one set per thread (row ``t`` is thread ``t``'s): the
    chunk's target positions ``[chunk + 1, 2]``, its fading draws ``[3, chunk]`` (one row per
    antenna), the extra antennas' ``aux[6]``, and the empty trace ``[0, 2]`` of a drive that
    records none. They are made here, in Python, once per block: an array made in compiled
    code would make every load of the cached kernel import numba's array module (23 ms of
    a start), which rebuilds the environment of its ``np.empty``."""
    return (
        np.empty((threads, chunk + 1, 2)),
        np.zeros((threads, 3, chunk)),
        np.empty((threads, 6)),
        np.empty((0, 2)),
    )


def simulate_seed(
    s, k_start, k_end, chunk, world, seed_records, setting_records, run_records, scratch
):
    """All the runs of seed row ``s`` (run ``c·ns + s`` of setting ``c``), chunk by chunk:
    the seed's target path and fading draws are prepared once per chunk and read by each of
    its runs. ``scratch``: the calling thread's work arrays (one row of each of
    :func:`scratch_arrays`; every value is written before it is read)."""
    mobility, script, segments = world
    mobility_keys, fading_keys, interference_keys, target_state = seed_records
    ns = mobility_keys.shape[0]
    nc = setting_records[SETTING_SETTINGS].shape[0]
    targets = scratch[SCRATCH_TARGETS]
    fading = scratch[SCRATCH_FADING]
    aux = scratch[SCRATCH_AUX]
    no_trace = scratch[SCRATCH_NO_TRACE]
    antennas = fading_keys.shape[1]
    mob = mobility[0]
    mkey = mobility_keys[s]
    ikey = interference_keys[s]
    k0 = k_start
    while k0 < k_end:
        nk = min(chunk, k_end - k0)
        advance_target(mob, script, mkey, target_state[s], k0, nk, targets)
        for a in range(antennas):
            fkey = fading_keys[s, a]
            for j in range(nk):
                fading[a, j] = normal(fkey, k0 + j)
        for c in range(nc):
            advance_run(
                c,
                c * ns + s,
                k0,
                nk,
                targets,
                fading,
                ikey,
                segments,
                setting_records,
                run_records,
                aux,
                no_trace,
            )
        k0 += nk
