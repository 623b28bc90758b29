"""The compiled per-cycle loop of the batch simulator.

Axis 0 of every per-run array is the run (one robot/target pair); runs are independent and
are spread over the cores with ``prange``. One call advances all runs by ``nk`` cycles.

Order inside a cycle, for each run (as in the published simulator):
  1. d = |robot - target| at the start of the cycle; KPIs use this d
     (sum of d, d < range counts as in range);
  2. reading = A - 10·n·log10(d) + σ·z, z ~ N(0, 1) from the run's radio stream; a reading
     below the sensitivity is lost when dropping is on;
  3. the policy decides (move, heading, halted) - halted cycles are counted;
  4. the robot executes the command; the target's next position comes from mobility.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from hotcold.policies.core import policy_step
from hotcold.sim.motion import RB_HEADING, RB_X, RB_Y, drive

# per-run float parameters
RF_INTERCEPT = 0
RF_SLOPE = 1
RF_SIGMA = 2
RF_SENSITIVITY = 3
RF_RANGE = 4
RF_STEP = 5
RF_FREE_TURN = 6
RF_SIZE = 7
# per-run integer parameters
RI_SEED = 0  # row of the run's seed in the per-seed target/noise arrays
RI_DROP = 1  # drop readings below the sensitivity
RI_TURN_CYCLES = 2
RI_TRAJ = 3  # row in the trajectory buffer, or -1
RI_SIZE = 4
# KPI accumulators
K_SUM_D = 0
K_IN_RANGE = 1
K_IN_HALT = 2
K_SIZE = 3
# trajectory fields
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
MIN_DISTANCE_M = 1e-3  # below this the log-distance model is evaluated at 1 mm
LN10 = math.log(10.0)


@njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def run_chunk(
    nk: int,
    targets: np.ndarray,
    noise: np.ndarray,
    rf: np.ndarray,
    ri: np.ndarray,
    pf: np.ndarray,
    pi: np.ndarray,
    sf: np.ndarray,
    si: np.ndarray,
    buf: np.ndarray,
    robot: np.ndarray,
    kpi: np.ndarray,
    traj: np.ndarray,
) -> None:
    """Advance every run by ``nk`` cycles; ``targets[s, k, 2]`` and ``noise[s, k]`` per seed."""
    n = rf.shape[0]
    for r in prange(n):
        s = ri[r, RI_SEED]
        row = ri[r, RI_TRAJ]
        pfr = pf[r]
        pir = pi[r]
        sfr = sf[r]
        sir = si[r]
        bufr = buf[r]
        rob = robot[r]
        intercept = rf[r, RF_INTERCEPT]
        slope_ln = rf[r, RF_SLOPE] / LN10  # log10(d) = ln(d) / ln(10)
        sigma = rf[r, RF_SIGMA]
        sens = rf[r, RF_SENSITIVITY]
        rng_m = rf[r, RF_RANGE]
        step = rf[r, RF_STEP]
        free_turn = rf[r, RF_FREE_TURN]
        drop = ri[r, RI_DROP] == 1
        turn_cycles = ri[r, RI_TURN_CYCLES]
        sum_d = kpi[r, K_SUM_D]
        in_range = kpi[r, K_IN_RANGE]
        in_halt = kpi[r, K_IN_HALT]
        for k in range(nk):
            tx = targets[s, k, 0]
            ty = targets[s, k, 1]
            dx = rob[RB_X] - tx
            dy = rob[RB_Y] - ty
            d = math.sqrt(dx * dx + dy * dy)
            sum_d += d
            if d < rng_m:
                in_range += 1.0
            z = intercept - slope_ln * math.log(max(d, MIN_DISTANCE_M)) + sigma * noise[s, k]
            valid = not (drop and z < sens)
            move, new_heading, halted = policy_step(
                pfr, pir, sfr, sir, bufr, z, valid, rob[RB_X], rob[RB_Y], rob[RB_HEADING], d
            )
            if halted:
                in_halt += 1.0
            moved = drive(rob, move, new_heading, step, turn_cycles, free_turn)
            if row >= 0:
                traj[row, k, 0] = tx
                traj[row, k, 1] = ty
                traj[row, k, 2] = tx + dx
                traj[row, k, 3] = ty + dy
                traj[row, k, 4] = d
                traj[row, k, 5] = z if valid else np.nan
                traj[row, k, 6] = 1.0 if halted else 0.0
                traj[row, k, 7] = 1.0 if moved else 0.0
        kpi[r, K_SUM_D] = sum_d
        kpi[r, K_IN_RANGE] = in_range
        kpi[r, K_IN_HALT] = in_halt
