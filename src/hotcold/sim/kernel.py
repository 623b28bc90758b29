"""The engine's compiled loop: one short pipeline of stages per run and cycle.

Axis 0 of every per-run array is the run (one robot/target pair); runs are independent and
spread over the cores with ``prange``. One call advances every run by ``nk`` cycles. Per run
and cycle ``k``, with the target's positions at the start of cycles ``k`` and ``k + 1``
prepared per seed (``hotcold.mobility``) and its fading draw (``hotcold.rng``):

  1. ``metrics.book_cycle``  KPIs from the distance at the start of the cycle;
  2. the reading's distance: from the target at the start of the cycle (``reading_first``)
     or after its move (``target_moves_first``, the published simulator's order);
  3. ``radio.sample``        path loss, shadowing, loss below the sensitivity;
  4. ``policy_step``         the decision, from the reading and the robot's own pose only;
  5. ``safety_filter``       the layer between decision and drive;
  6. ``motion.drive``        turn time, free-turn rule, one step;
  7. ``metrics.after_step``  halts, and the scoring of the Hot/Cold indication.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from hotcold.policies.core import policy_step
from hotcold.radio import sample
from hotcold.registry import CYCLE_ORDERS
from hotcold.rng import normal
from hotcold.safety import safety_filter
from hotcold.sim.metrics import after_step, book_cycle
from hotcold.sim.motion import drive

__all__ = [
    "PARALLEL_MIN_WORK",
    "RUN_DTYPE",
    "TRAJ_FIELDS",
    "fading_draws",
    "fading_draws_serial",
    "run_chunk",
    "run_chunk_serial",
]

#: below this many run-cycles (or seed-cycles) a call runs on one thread: starting the
#: worker threads would cost more than the work
PARALLEL_MIN_WORK = 65_536

TARGET_MOVES_FIRST = CYCLE_ORDERS["target_moves_first"]

#: what the engine needs to know of each run besides its stages' records
RUN_DTYPE = np.dtype(
    [
        ("seed_row", np.int64),  # row of the run's seed in the per-seed target/fading arrays
        ("traj_row", np.int64),  # row in the trajectory buffer, or -1
        ("cycle_order", np.int64),  # CYCLE_ORDERS code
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


@njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def fading_draws(keys: np.ndarray, k0: int, nk: int, out: np.ndarray) -> None:
    """``out[s, j]`` = standard-normal draw ``k0 + j`` of the fading stream ``keys[s]``."""
    for s in prange(keys.shape[0]):
        key = keys[s]
        for j in range(nk):
            out[s, j] = normal(key, k0 + j)


@njit(cache=True, nogil=True, error_model="numpy")
def fading_draws_serial(keys: np.ndarray, k0: int, nk: int, out: np.ndarray) -> None:
    """:func:`fading_draws` on one thread (small batches: no thread start-up)."""
    for s in range(keys.shape[0]):
        key = keys[s]
        for j in range(nk):
            out[s, j] = normal(key, k0 + j)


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
    """Advance run ``r`` by ``nk`` cycles, from cycle ``k0`` (the pipeline above)."""
    run = runs[r]
    s = run.seed_row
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
    for j in range(nk):
        tx = targets[s, j, 0]
        ty = targets[s, j, 1]
        rx = rob.x
        ry = rob.y
        dx = rx - tx
        dy = ry - ty
        d = math.sqrt(dx * dx + dy * dy)
        book_cycle(m, mp, k0 + j, d)
        d_read = d
        if target_first:
            ex = rx - targets[s, j + 1, 0]
            ey = ry - targets[s, j + 1, 1]
            d_read = math.sqrt(ex * ex + ey * ey)
        reading, valid = sample(rad, d_read, fading[s, j])
        move, heading, halted, win, ind = policy_step(
            pol, st, bufr, reading, valid, rx, ry, rob.heading
        )
        move, heading = safety_filter(saf, move, heading)
        moved = drive(rob, drv, move, heading)
        after_step(m, d_read, halted, win, ind)
        if row >= 0:
            traj[row, j, 0] = tx
            traj[row, j, 1] = ty
            traj[row, j, 2] = rx
            traj[row, j, 3] = ry
            traj[row, j, 4] = d
            traj[row, j, 5] = reading if valid else np.nan
            traj[row, j, 6] = 1.0 if halted else 0.0
            traj[row, j, 7] = 1.0 if moved else 0.0


@njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def run_chunk(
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
):
    """Advance every run by ``nk`` cycles, from cycle ``k0``, in parallel over runs.

    ``targets[s, j, 2]`` (``j`` in ``0..nk``) and ``fading[s, j]`` are per seed row; every
    other array is a record array per run (module docstring); ``traj[row, j, field]``.
    """
    for r in prange(runs.shape[0]):
        _advance_run(
            r,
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


@njit(cache=True, nogil=True, error_model="numpy")
def run_chunk_serial(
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
):
    """:func:`run_chunk` on one thread (small batches: no thread start-up)."""
    for r in range(runs.shape[0]):
        _advance_run(
            r,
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
