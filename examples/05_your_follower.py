"""Your own follower, defined outside the package, beside Hot-Cold.

The follower here, ``side_rise``, is simple and honest: the robot weaves left and right of
its course in legs of ``leg`` cycles (``±dither_deg``) and measures on each leg how much the
signal rose along it (the mean of the leg's second half of readings minus its first half's).
At the end of a leg it compares that rise with the previous leg's, on the other side, and
turns its course by ``turn_deg`` towards the side where the signal rose more; when it fell
on both sides the target is behind, and it turns by ``back_deg`` instead (towards the less
bad side). A reading at or above the halt threshold halts it. It sees only its readings,
never the target. It is a much weaker follower than Hot-Cold: the paired comparison below
says by how much.

Everything about it is declared in this file, in one ``Follower``: its options (a pydantic
model, with bounds and descriptions), its record fields, how the options are packed, and its
compiled step. ``register_follower`` makes it known; the engine compiles it into a loop of
its own the first time a run uses it (and caches that, keyed by this file's text).

Run it::

    python examples/05_your_follower.py            # 50 seeds beside Hot-Cold, paired
    hotcold policies show side_rise --policy-module examples/05_your_follower.py
    hotcold simulate --policy-module examples/05_your_follower.py --policy side_rise \\
        -O turn_deg=45 --runs 20
    hotcold sweep --policy-module examples/05_your_follower.py --policy hotcold,side_rise \\
        --sigma 0,2,4 --out out/side_rise.parquet
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numba import njit
from pydantic import Field

from hotcold.policies import Follower, PolicyConfig, register_follower
from hotcold.policies.decision import NO_INDICATION, WINDOW_UNUSED
from hotcold.policies.mechanics import next_leg


class SideRiseConfig(PolicyConfig):
    """The options of ``side_rise`` (the shared ones, such as the halt distance, come from
    ``PolicyConfig``)."""

    name: Literal["side_rise"] = "side_rise"
    leg: int = Field(4, ge=1, le=1000, description="cycles per weaving leg")
    dither_deg: float = Field(
        20.0, gt=0, le=60, allow_inf_nan=False, description="weave ±this about the course [°]"
    )
    turn_deg: float = Field(
        30.0,
        gt=0,
        le=180,
        allow_inf_nan=False,
        description="turn of the course towards the side where the signal rose more [°]",
    )
    back_deg: float = Field(
        120.0,
        gt=0,
        le=180,
        allow_inf_nan=False,
        description="turn when the signal fell on both sides (the target is behind) [°]",
    )


PARAM_FIELDS = [
    ("leg", np.int64),
    ("dither", np.float64),  # [rad]
    ("turn", np.float64),  # [rad]
    ("back", np.float64),  # [rad]
]
STATE_FIELDS = [
    ("course", np.float64),  # [rad]
    ("count", np.int64),  # cycles into the leg
    ("side", np.int64),  # +1 left, -1 right
    ("sum_a", np.float64),  # the current leg's valid readings, first half: sum, count
    ("n_a", np.int64),
    ("sum_b", np.float64),  # and second half
    ("n_b", np.int64),
    ("previous", np.float64),  # the previous leg's rise [dB]
    ("has_previous", np.int64),
]


def pack(cfg: SideRiseConfig, link, p: np.ndarray) -> None:
    p["leg"] = cfg.leg
    p["dither"] = math.radians(cfg.dither_deg)
    p["turn"] = math.radians(cfg.turn_deg)
    p["back"] = math.radians(cfg.back_deg)


@njit(nogil=True, error_model="numpy")
def step(p, s, buf, reading, valid, x, y, heading, aux, turning):
    """One decision: ``(move, heading, halted, window, indication)``."""
    if s.started == 0:
        s.started = 1
        s.course = heading
        s.side = 1
    if valid:
        s.halted = 1 if reading >= p.halt_dbm else 0
        if 2 * s.count < p.leg:
            s.sum_a += reading
            s.n_a += 1
        else:
            s.sum_b += reading
            s.n_b += 1
    if s.halted == 1:
        return False, heading, True, WINDOW_UNUSED, NO_INDICATION
    s.count, side = next_leg(s.count, s.side, p.leg)
    if side != s.side:  # the leg on side s.side ended
        if s.n_a > 0 and s.n_b > 0:
            rise = s.sum_b / s.n_b - s.sum_a / s.n_a
            if s.has_previous == 1:
                towards = s.side if rise > s.previous else -s.side
                if rise < 0.0 and s.previous < 0.0:  # fell on both sides: turn about
                    s.course += towards * p.back
                elif rise != s.previous:
                    s.course += towards * p.turn
            s.previous = rise
            s.has_previous = 1
        s.sum_a = 0.0
        s.n_a = 0
        s.sum_b = 0.0
        s.n_b = 0
    s.side = side
    return True, s.course + s.side * p.dither, False, WINDOW_UNUSED, NO_INDICATION


FOLLOWER = register_follower(
    Follower(
        name="side_rise",
        options=SideRiseConfig,
        step=step,
        param_fields=PARAM_FIELDS,
        state_fields=STATE_FIELDS,
        pack=pack,
        cost=lambda cfg: 2,
        needs_pose=False,
        summary="weaves left and right, turns towards the side whose readings were higher "
        "(examples/05_your_follower.py)",
    ),
    replace=True,  # running the file again in one interpreter re-registers it
)


def main() -> None:
    from scipy import stats

    from hotcold.policies import Controller
    from hotcold.sim import SimConfig, simulate

    base = SimConfig.reference(radio={"sigma_db": 2.0})
    mine = base.with_(policy={"name": "side_rise"})
    seeds = range(1, 51)
    result = simulate([base, mine], seeds).runs
    hotcold = result[result["config"] == 0].set_index("seed")["avg_distance_m"]
    side = result[result["config"] == 1].set_index("seed")["avg_distance_m"]
    diff = (side - hotcold).to_numpy()  # paired by seed: the same target path and fading
    half = stats.t.ppf(0.975, diff.size - 1) * diff.std(ddof=1) / math.sqrt(diff.size)
    print(f"average distance over {diff.size} seeds (reference model, σ = 2 dB):")
    print(f"  Hot-Cold (SWS 4, φ 137°): {hotcold.mean():6.2f} m")
    print(f"  side_rise:                {side.mean():6.2f} m")
    print(f"  side_rise - Hot-Cold:     {diff.mean():+6.2f} m, 95 % CI ±{half:.2f} m")

    ctl = Controller(mine.policy, mine.radio.link_budget())  # one robot, real readings
    ctl.reset(seed=1)
    decisions = [ctl.step(z) for z in (-70.0, -71.0, None, -69.5, -68.0, -30.0)]
    print("Controller:", [(d.move, round(math.degrees(d.heading)), d.halted) for d in decisions])


if __name__ == "__main__":
    main()
