"""The engine's compiled loop: one short pipeline of stages per run and cycle.

Axis 0 of every per-run array is the run (one robot/target pair); a block of ``nc``
settings × ``ns`` seeds holds run ``c·ns + s``. Seeds are spread over the cores with
``prange`` (one thread start-up per block); for each seed, chunk by chunk, the target's path
(``hotcold.mobility``) and the fading draws (``hotcold.rng``) are prepared once and read by
every run of that seed. Per run and cycle ``k``:

  1. ``metrics.book_cycle``  KPIs from the distance at the start of the cycle;
  2. the reading's distance: from the target at the start of the cycle (``reading_first``)
     or after its move (``target_moves_first``, the published simulator's order);
  3. ``radio.sample_at``     path loss, shadowing (its σ from ``radio.sigma_at``: constant,
                             or by cycle and the robot's position), loss below the
                             sensitivity (a
                             three-antenna robot also samples antennas 1 and 2, placed by
                             ``motion.antenna_position``, with fading from streams of their
                             own, so antenna 0 keeps every policy's common random numbers);
  4. ``policy_step``         the decision, from the reading and the robot's own pose only;
  5. ``safety_filter``       the layer between decision and drive;
  6. ``motion.drive``        turn time, free-turn rule, one step;
  7. ``metrics.after_step``  halts, and the scoring of the Hot/Cold indication.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from hotcold.mobility import advance_target
from hotcold.policies.core import policy_step
from hotcold.radio import sample_at
from hotcold.registry import CYCLE_ORDERS
from hotcold.rng import normal
from hotcold.safety import safety_filter
from hotcold.sim.metrics import after_step, book_cycle
from hotcold.sim.motion import antenna_position, drive

__all__ = ["PARALLEL_MIN_WORK", "RUN_DTYPE", "TRAJ_FIELDS", "simulate_block"]

#: below this many robot-cycles a block runs on one thread: starting the worker threads
#: would cost more than the work
PARALLEL_MIN_WORK = 65_536

TARGET_MOVES_FIRST = CYCLE_ORDERS["target_moves_first"]

#: what the engine needs to know of each run besides its stages' records
RUN_DTYPE = np.dtype(
    [
        ("traj_row", np.int64),  # row in the trajectory buffer, or -1
        ("cycle_order", np.int64),  # CYCLE_ORDERS code
        ("antennas", np.int64),  # readings per broadcast: 1, or 3 (trilateration three_probe)
        ("antenna_spacing_m", np.float64),  # three antennas: distance between them
    ]
)
TRAJ_FIELDS = (
    "target_x",
    "target_y",
    "robot_x",
    "robot_y",
    "distance_m",
    "rssi_dbm",
    "halted",
    "moved",
)


@njit(cache=True, nogil=True, error_model="numpy")
def _advance_run(
    r: int,
    k0: int,
    nk: int,
    targets: np.ndarray,
    fading: np.ndarray,
    runs: np.ndarray,
    radio: np.ndarray,
    policy: np.ndarray,
    state: np.ndarray,
    buf: np.ndarray,
    safety: np.ndarray,
    robot: np.ndarray,
    drive_params: np.ndarray,
    metrics_params: np.ndarray,
    metrics: np.ndarray,
    traj: np.ndarray,
) -> None:
    """Advance run ``r`` by ``nk`` cycles from cycle ``k0`` (the pipeline above), its seed's
    target positions in ``targets[nk+1, 2]`` and its fading draws in ``fading[antenna, nk]``."""
    run = runs[r]
    row = run.traj_row
    target_first = run.cycle_order == TARGET_MOVES_FIRST
    rad = radio[r]
    pol = policy[r]
    st = state[r]
    bufr = buf[r]
    saf = safety[r]
    rob = robot[r]
    drv = drive_params[r]
    mp = metrics_params[r]
    m = metrics[r]
    three = run.antennas == 3
    spacing = run.antenna_spacing_m
    aux = np.full(6, np.nan)  # antennas 1 and 2: x, y, reading (NaN: none or lost)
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
        reading, valid = sample_at(rad, d_read, fading[0, j], k0 + j, rx, ry)
        if three:
            for a in range(2):
                ax, ay = antenna_position(rob, 1.0 - 2.0 * a, spacing)
                za, ok = sample_at(
                    rad, math.hypot(ax - qx, ay - qy), fading[1 + a, j], k0 + j, ax, ay
                )
                aux[3 * a] = ax
                aux[3 * a + 1] = ay
                aux[3 * a + 2] = za if ok else np.nan
        move, heading, halted, win, ind = policy_step(
            pol, st, bufr, reading, valid, rx, ry, rob.heading, aux
        )
        move, heading = safety_filter(saf, move, heading)
        moved = drive(rob, drv, move, heading)
        after_step(m, d_read, halted, win, ind)
        if row >= 0:
            traj[row, k0 + j, 0] = tx
            traj[row, k0 + j, 1] = ty
            traj[row, k0 + j, 2] = rx
            traj[row, k0 + j, 3] = ry
            traj[row, k0 + j, 4] = d
            traj[row, k0 + j, 5] = reading if valid else np.nan
            traj[row, k0 + j, 6] = 1.0 if halted else 0.0
            traj[row, k0 + j, 7] = 1.0 if moved else 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def _simulate_seed(
    s,
    ns,
    nc,
    k_start,
    k_end,
    chunk,
    mobility,
    script,
    mobility_keys,
    fading_keys,
    target_state,
    runs,
    radio,
    policy,
    state,
    buf,
    safety,
    robot,
    drive_params,
    metrics_params,
    metrics,
    traj,
):
    """All the runs of seed row ``s`` (rows ``c·ns + s``), chunk by chunk: the seed's target
    path and fading draws are prepared once per chunk and read by each of its runs."""
    targets = np.empty((chunk + 1, 2))
    antennas = fading_keys.shape[1]
    fading = np.zeros((3, chunk))
    mob = mobility[0]
    mkey = mobility_keys[s]
    k0 = k_start
    while k0 < k_end:
        nk = min(chunk, k_end - k0)
        advance_target(mob, script, mkey, target_state[s], k0, nk, targets)
        for a in range(antennas):
            fkey = fading_keys[s, a]
            for j in range(nk):
                fading[a, j] = normal(fkey, k0 + j)
        for c in range(nc):
            _advance_run(
                c * ns + s,
                k0,
                nk,
                targets,
                fading,
                runs,
                radio,
                policy,
                state,
                buf,
                safety,
                robot,
                drive_params,
                metrics_params,
                metrics,
                traj,
            )
        k0 += nk


@njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def simulate_block(
    k_start,
    k_end,
    chunk,
    mobility,
    script,
    mobility_keys,
    fading_keys,
    target_state,
    runs,
    radio,
    policy,
    state,
    buf,
    safety,
    robot,
    drive_params,
    metrics_params,
    metrics,
    traj,
):
    """Run a block of ``nc`` settings × ``ns`` seeds (run ``c·ns + s``) from cycle
    ``k_start`` to ``k_end`` (exclusive), in parallel over seeds: one thread start-up for
    the whole segment; the state records carry over to the next segment.

    ``mobility`` is a 1-element ``MOBILITY_DTYPE`` array (the world is shared), ``script``
    its scripted waypoints, ``mobility_keys[ns]`` and ``fading_keys[ns, antennas]`` the
    seeds' stream keys (one fading stream per antenna that any run of the block has: 1 or
    3), ``target_state[ns, 8]``
    the targets' state; every other array is a record array per run; ``traj[row, k, field]``.
    """
    ns = mobility_keys.shape[0]
    nc = runs.shape[0] // ns
    for s in prange(ns):
        _simulate_seed(
            s,
            ns,
            nc,
            k_start,
            k_end,
            chunk,
            mobility,
            script,
            mobility_keys,
            fading_keys,
            target_state,
            runs,
            radio,
            policy,
            state,
            buf,
            safety,
            robot,
            drive_params,
            metrics_params,
            metrics,
            traj,
        )


@njit(cache=True, nogil=True, error_model="numpy")
def simulate_block_serial(
    k_start,
    k_end,
    chunk,
    mobility,
    script,
    mobility_keys,
    fading_keys,
    target_state,
    runs,
    radio,
    policy,
    state,
    buf,
    safety,
    robot,
    drive_params,
    metrics_params,
    metrics,
    traj,
):
    """:func:`simulate_block` on one thread (small blocks: no thread start-up)."""
    ns = mobility_keys.shape[0]
    nc = runs.shape[0] // ns
    for s in range(ns):
        _simulate_seed(
            s,
            ns,
            nc,
            k_start,
            k_end,
            chunk,
            mobility,
            script,
            mobility_keys,
            fading_keys,
            target_state,
            runs,
            radio,
            policy,
            state,
            buf,
            safety,
            robot,
            drive_params,
            metrics_params,
            metrics,
            traj,
        )
