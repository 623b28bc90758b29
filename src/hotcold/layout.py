"""Index layout of the per-robot parameter and state rows used by the compiled policy core.

A batch of ``n`` robots keeps its policy parameters and state as 2-D arrays with the batch
on axis 0 (one row per robot): ``params_f[n, PF_SIZE]``, ``params_i[n, PI_SIZE]``,
``state_f[n, SF_SIZE]``, ``state_i[n, SI_SIZE]`` and a scratch buffer ``buf[n, B]`` (the
samples window of Hot-Cold, the anchors of trilateration). The constants below name the
columns; numba reads them as compile-time constants.
"""

from __future__ import annotations

# --- policy codes ------------------------------------------------------------------------
POLICY_HOTCOLD = 0
POLICY_TRILATERATION = 1
POLICY_STATIC = 2

# --- Hot-Cold cycle logic ----------------------------------------------------------------
VARIANT_ALGORITHM1 = 0  # literal Algorithm 1 of the paper
VARIANT_REFERENCE = 1  # the published simulator's per-cycle logic (REFERENCE-SIM.md)

# --- estimator codes ---------------------------------------------------------------------
ESTIMATOR_MEAN = 0
ESTIMATOR_MEDIAN = 1
ESTIMATOR_KALMAN = 2

# --- what a robot does when the signal is lost ------------------------------------------
LOSS_CONTINUE = 0  # keep doing what the policy says for a missing reading
LOSS_STOP = 1  # stand still until a reading arrives
LOSS_REVERSE = 2  # turn back (180°), again after every further run of lost cycles

# --- float parameters --------------------------------------------------------------------
PF_PHI = 0  # rotation angle φ [rad], signed: + is counter-clockwise
PF_HALT_DBM = 1  # halt threshold [dBm]
PF_KF_Q = 2  # Kalman process-noise covariance [dB²]
PF_KF_R = 3  # Kalman observation-noise covariance [dB²]
PF_INTERCEPT = 4  # noise-free link budget: RSS at 1 m [dBm] (trilateration inverse)
PF_SLOPE = 5  # noise-free link budget: dB per decade (10·n)
PF_PROBE = 6  # trilateration probing offset from the bearing [rad]
PF_SIZE = 7

# --- integer parameters ------------------------------------------------------------------
PI_POLICY = 0
PI_SWS = 1  # samples window size
PI_VARIANT = 2
PI_ESTIMATOR = 3
PI_ANCHORS = 4  # trilateration: anchors used in the least-squares fix
PI_LEG = 5  # trilateration: cycles per probing leg
PI_RANGE_CLAMP = 6  # trilateration: 1 = put the fix at the newest measured range
PI_LOSS_MODE = 7  # signal loss: LOSS_* code
PI_LOSS_CYCLES = 8  # signal loss: consecutive missing readings that make a lost signal
PI_SIZE = 9

# --- float state -------------------------------------------------------------------------
SF_SLOT0 = 0  # first window value of the pair
SF_SLOT1 = 1  # second window value of the pair
SF_KF_X = 2  # Kalman estimate of the true RSSI [dBm]
SF_KF_P = 3  # Kalman estimate variance [dB²]
SF_EST_X = 4  # trilateration target estimate [m]
SF_EST_Y = 5
SF_BASE_HEADING = 6  # trilateration: heading to zig-zag around before the first fix
SF_TRUE_SUM = 7  # scoring: sum of the true distances of the current window [m]
SF_TRUE0 = 8  # scoring: mean true distance of the pair's first window [m]
SF_TRUE1 = 9  # scoring: mean true distance of the pair's second window [m]
SF_SIZE = 10

# --- integer state -----------------------------------------------------------------------
SI_COUNT = 0  # samples in the current window
SI_SLOT = 1  # reference variant: slot the next window value goes to (0/1)
SI_HALTED = 2  # halted at the last reading
SI_STARTED = 3  # at least one reading seen
SI_PAIR = 4  # Algorithm 1: index j of the window in the pair (0/1)
SI_KF_INIT = 5  # Kalman filter initialised
SI_RING = 6  # trilateration: next anchor slot
SI_NANCH = 7  # trilateration: anchors stored
SI_LEGCOUNT = 8  # trilateration: cycles into the current leg
SI_SIGN = 9  # trilateration: side of the current leg (+1/-1)
SI_HAS_EST = 10  # trilateration: an estimate exists
SI_DECISIONS = 11  # scoring: Hot/Cold comparisons made with a known truth
SI_CORRECT = 12  # scoring: comparisons whose indication matched the true distance change
SI_MISSING = 13  # consecutive missing readings up to now
SI_SIZE = 14
