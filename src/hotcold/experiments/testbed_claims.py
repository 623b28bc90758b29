"""The testbed's results (the paper's section 5.2.3) as claims: the paper's numbers beside ours.

The paper ran four iterations of each scenario and describes them in words and a few times.
Each description becomes a claim about one event of an iteration (reached within 25 s, closest
approach right after a waypoint, close at the end, ...) and how many of the paper's four
iterations showed it (k of 4). The simulated testbed (``hotcold.testbed``: the same hall,
robot, scenarios and interference) runs many seeded iterations of each scenario and gives the
event's share p with an exact (Clopper–Pearson) 95 % interval. The claim *holds* when the
whole interval lies where the paper's k of 4 is not a surprise, P(X ≥ k | 4, p) ≥ 5 %, i.e.
p above :func:`~hotcold.experiments.sequential.least_plausible_p` (0.47 for 4 of 4, 0.25 for
3 of 4); it *does not hold* when the whole interval lies below: in the simulated testbed the
paper's observation would be a less than 5 % event. "Reached" is read two ways, within 3 m (the
halt distance) and within 5 m; each reading is its own claim.

Both robot programs are judged: the paper's Algorithm 1 (``paper``) and the authors' published
program (``prototype``). Beside the claims: the ideal time of scenario 1 under the paper's own
parameters (:func:`scenario1_bound`), and scenario 1 with the robot starting facing its target.

:func:`testbed_results` runs the iterations (one engine call per scenario, noise level and
program); :func:`testbed_claims`, :func:`testbed_md` and :func:`testbed_summary` turn them into
claims and the report's section.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from hotcold.experiments.claims import Claim, Comparison, Verdict, verdict_counts
from hotcold.experiments.sequential import ALPHA, binomial_interval, least_plausible_p

__all__ = [
    "FULL_ITERATIONS",
    "PROGRAMS",
    "QUICK_ITERATIONS",
    "REACH_M",
    "TESTBED_CLAIMS",
    "TestbedClaimSpec",
    "TestbedResults",
    "scenario1_bound",
    "testbed_claims",
    "testbed_columns",
    "testbed_md",
    "testbed_results",
    "testbed_summary",
]

#: the two readings of "reached the target": within the halt distance, and within 5 m
REACH_M = (3.0, 5.0)
#: the robot programs judged (``hotcold.testbed.scenarios.TESTBED_PRESETS``)
PROGRAMS = ("paper", "prototype")
PROGRAM_NAMES = {"paper": "Algorithm 1", "prototype": "the authors' program"}
#: seeded iterations per scenario, noise level and program: full run and ``--quick``
FULL_ITERATIONS = 1000
QUICK_ITERATIONS = 100
#: the paper's iterations per scenario and noise level
PAPER_ITERATIONS = 4
#: "about t s" is read as at most t + ABOUT_S
ABOUT_S = 5.0
#: the simulated variant that starts facing the target (scenario 1, normal noise)
FACING = "facing"
PRESET_PREFIX = "testbed-"


@dataclass(frozen=True)
class TestbedResults:
    """Per-iteration tables (``hotcold.testbed.iteration_table``) keyed by
    ``(scenario, noise, program)``, plus ``(1, "normal", "facing")``: scenario 1 with the
    robot starting facing the target (Algorithm 1)."""

    tables: dict[tuple[int, str, str], pd.DataFrame]
    iterations: int
    iteration_s: float
    facing_heading_deg: float
    cycles: int


def testbed_results(iterations: int, programs: Sequence[str] = PROGRAMS) -> TestbedResults:
    """Run every scenario under both noise levels for each program, seeds 1..``iterations``,
    and scenario 1 (normal noise, Algorithm 1) starting facing the target."""
    from hotcold.testbed import NOISE_LEVELS, SCENARIOS, iteration_table, scenario_config

    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise ValueError(f"testbed iterations: must be an integer >= 1, got {iterations!r}")
    seeds = list(range(1, iterations + 1))
    tables = {}
    for program in programs:
        for number in SCENARIOS:
            for noise in NOISE_LEVELS:
                tables[(number, noise, program)] = iteration_table(
                    number, noise, seeds, reach_m=REACH_M, preset=program
                )
    cfg = scenario_config(1, "normal")
    heading = _towards(cfg.robot.start, _target_start(cfg))
    tables[(1, "normal", FACING)] = iteration_table(
        1, "normal", seeds, reach_m=REACH_M, robot={"start_heading_deg": heading}
    )
    return TestbedResults(tables, iterations, cfg.cycles * cfg.cycle_s, heading, cfg.cycles)


def _target_start(cfg) -> tuple[float, float]:
    p = cfg.mobility.script[0]
    return (p.x, p.y)


def _towards(a: Sequence[float], b: Sequence[float]) -> float:
    """The heading from ``a`` to ``b`` [deg, 0–360, counter-clockwise from +x]."""
    return math.degrees(math.atan2(b[1] - a[1], b[0] - a[0])) % 360.0


# --- the ideal time of scenario 1 -------------------------------------------------------


def _to_wall(start: Sequence[float], heading_deg: float, bounds: Sequence[float]) -> float:
    """How far a robot at ``start`` driving on ``heading_deg`` goes before a wall of the
    rectangle ``bounds`` (x_min, y_min, x_max, y_max) stops it [m]."""
    x0, y0, x1, y1 = bounds
    dx, dy = math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg))
    out = math.inf
    for pos, d, lo, hi in ((start[0], dx, x0, x1), (start[1], dy, y0, y1)):
        if d > 1e-12:
            out = min(out, (hi - pos) / d)
        elif d < -1e-12:
            out = min(out, (lo - pos) / d)
    return max(0.0, out)


def scenario1_bound(cfg=None) -> dict[str, float]:
    """The time an ideal robot of scenario 1 needs, from the configuration alone.

    Algorithm 1 compares two windows of SWS readings, one reading a cycle, driving on
    meanwhile: the first comparison comes after ``2·SWS·cycle_s``, the robot driving on its
    start heading (straight away from the target) until then, or until the hall's wall
    stops it. The ideal correction is then one turn of 180° (``turn_cycles·cycle_s``)
    pointing straight at the target and a straight drive at full speed until within the
    halt distance. A turn of φ instead leaves a heading error of |180° − φ|; driving on
    straight from there, the robot passes the target no closer than ``d·sin(error)``."""
    from hotcold.testbed import scenario_config

    cfg = cfg or scenario_config(1, "normal")
    speed = cfg.robot.speed_kmh / 3.6
    decide_s = 2 * cfg.policy.sws * cfg.cycle_s
    turn_s = cfg.robot.turn_cycles * cfg.cycle_s
    start, target = cfg.robot.start, _target_start(cfg)
    heading = cfg.robot.start_heading_deg
    facing_error = abs((_towards(start, target) - heading + 180.0) % 360.0 - 180.0)
    hall = cfg.world.hall if cfg.world is not None else None
    bounds = hall.bounds if hall is not None else (-math.inf, -math.inf, math.inf, math.inf)
    driven = min(speed * decide_s, _to_wall(start, heading, bounds))
    h = math.radians(heading)
    at = (start[0] + driven * math.cos(h), start[1] + driven * math.sin(h))
    d_decide = math.dist(at, target)
    halt = cfg.policy.halt_distance_m
    error = abs(180.0 - cfg.policy.phi_deg)
    return {
        "start_distance_m": math.dist(start, target),
        "start_heading_error_deg": facing_error,
        "speed_mps": speed,
        "decide_s": decide_s,
        "driven_m": driven,
        "decide_distance_m": d_decide,
        "halt_m": halt,
        "to_go_m": d_decide - halt,
        "turn_s": turn_s,
        "ideal_s": decide_s + turn_s + (d_decide - halt) / speed,
        "phi_deg": cfg.policy.phi_deg,
        "phi_error_deg": error,
        "phi_pass_m": d_decide * math.sin(math.radians(error)),
        "sws": cfg.policy.sws,
        "cycle_s": cfg.cycle_s,
    }


# --- the claims -------------------------------------------------------------------------


def _reach_by(t_s: float | None) -> Callable[[pd.DataFrame, float], np.ndarray]:
    """Reached within ``r`` by ``t_s`` (None: within the iteration)."""

    def event(t: pd.DataFrame, r: float) -> np.ndarray:
        v = t[f"reach_{r:g}m_s"].to_numpy(dtype=float)
        return np.isfinite(v) if t_s is None else np.isfinite(v) & (v <= t_s)

    return event


def _final_within(t: pd.DataFrame, r: float) -> np.ndarray:
    return t["final_distance_m"].to_numpy(dtype=float) <= r


def _closest_between(a_s: float, b_s: float) -> Callable[[pd.DataFrame, float], np.ndarray]:
    def event(t: pd.DataFrame, r: float) -> np.ndarray:
        v = t["min_distance_t_s"].to_numpy(dtype=float)
        return (v >= a_s) & (v <= b_s)

    return event


@dataclass(frozen=True)
class TestbedClaimSpec:
    """One description of the paper's testbed: the event an iteration shows and in how many
    of the paper's four iterations it was seen."""

    id: str
    scenario: int
    noise: str
    paper: str  # the paper's words
    #: the event, in words ({r}: the reach distance)
    criterion: str
    event: Callable[[pd.DataFrame, float], np.ndarray]
    seen: int  # of PAPER_ITERATIONS
    #: whether the event depends on the reach distance (then one claim per reading)
    per_reach: bool = True


_AB = ABOUT_S
TESTBED_CLAIMS: tuple[TestbedClaimSpec, ...] = (
    TestbedClaimSpec(
        "tb-s1-reach-20s", 1, "normal",
        "static target, normal noise: three of the four iterations reach it in about 20 s",
        f"reached within {{r}} by {20 + _AB:g} s", _reach_by(20.0 + _AB), 3,
    ),
    TestbedClaimSpec(
        "tb-s1-reach-all", 1, "normal",
        "static target, normal noise: all four iterations reach it (the last in about 37 s)",
        f"reached within {{r}} by {37 + _AB:g} s", _reach_by(37.0 + _AB), 4,
    ),
    TestbedClaimSpec(
        "tb-s1-elevated", 1, "elevated",
        "static target, elevated noise: after several corrections it still closely "
        "approaches the target",
        "reached within {r} in the 60 s", _reach_by(None), 4,
    ),
    TestbedClaimSpec(
        "tb-s2-reach-30s", 2, "normal",
        "straight line, normal noise: reached about 2 s after the target arrives at 28 s "
        "(three iterations)",
        f"reached within {{r}} by {30 + _AB:g} s", _reach_by(30.0 + _AB), 3,
    ),
    TestbedClaimSpec(
        "tb-s2-reach-all", 2, "normal",
        "straight line, normal noise: the fourth iteration 16 s later (about 46 s)",
        f"reached within {{r}} by {46 + _AB:g} s", _reach_by(46.0 + _AB), 4,
    ),
    TestbedClaimSpec(
        "tb-s2-elevated", 2, "elevated",
        "straight line, elevated noise: realigns several times and eventually stays in the "
        "target's proximity",
        "within {r} of the target at the end of the 60 s", _final_within, 4,
    ),
    TestbedClaimSpec(
        "tb-s3-closest", 3, "normal",
        "zigzag, normal noise: the minimum distance right after the second waypoint (30 s)",
        f"closest approach between 30 s and {30 + _AB:g} s", _closest_between(30.0, 30.0 + _AB),
        4, per_reach=False,
    ),
    TestbedClaimSpec(
        "tb-s3-elevated", 3, "elevated",
        "zigzag, elevated noise: eventually approaches the target closely by the end",
        "within {r} of the target at the end of the 60 s", _final_within, 4,
    ),
)  # fmt: skip


def _reach_words(r: float) -> str:
    return f"{r:g} m"


def _claim(spec: TestbedClaimSpec, t: pd.DataFrame, program: str, r: float | None) -> Claim:
    hits = spec.event(t, r if r is not None else REACH_M[0])
    n, k = int(hits.size), int(np.count_nonzero(hits))
    share, lo, hi = binomial_interval(k, n, 1 - ALPHA)
    need = least_plausible_p(spec.seen, PAPER_ITERATIONS)
    criterion = spec.criterion.format(r=_reach_words(r) if r is not None else "")
    label = f"share of iterations {criterion}"
    c = Comparison(label, "", share, lo, hi, n, (need, math.inf))
    words = {
        Verdict.HOLDS: "the paper's observation is plausible in the simulated testbed",
        Verdict.FAILS: "the paper's observation would be a less than 5 % event in the "
        "simulated testbed",
        Verdict.UNRESOLVED: "the interval straddles the bound",
    }[c.verdict]
    measured = (
        f"{k} of {n} simulated iterations ({100 * share:.1f} %, exact 95 % interval "
        f"{100 * lo:.1f}–{100 * hi:.1f} %) against the least share under which the paper's "
        f"{spec.seen} of {PAPER_ITERATIONS} has a 5 % chance, {100 * need:.1f} %: {words}"
    )
    return Claim(
        id=spec.id + (f"-{r:g}m" if r is not None else ""),
        figure="testbed",
        paper=spec.paper,
        criterion=f"{criterion} in at least {spec.seen} of {PAPER_ITERATIONS} iterations is "
        f"plausible (P ≥ 5 %): share > {100 * need:.1f} %",
        verdict=c.verdict,
        seeds=n,
        measured=measured,
        key=f"{100 * share:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] (k = {k})",
        comparisons=(c,),
        preset=PRESET_PREFIX + program,
        reading=f"within {_reach_words(r)}" if r is not None else "",
    )


def testbed_claims(results: TestbedResults) -> list[Claim]:
    """Every claim of :data:`TESTBED_CLAIMS` per program and reading of "reached"."""
    out = []
    for spec in TESTBED_CLAIMS:
        for program in PROGRAMS:
            t = results.tables.get((spec.scenario, spec.noise, program))
            if t is None:
                continue
            for r in REACH_M if spec.per_reach else (None,):
                out.append(_claim(spec, t, program, r))
    return out


# --- the report's section ---------------------------------------------------------------

_PAPER_SAYS = {
    (1, "normal"): "reached in all four: three in about 20 s, one in about 37 s",
    (1, "elevated"): "several corrections, still closely approaches the target",
    (2, "normal"): "reached about 2 s after the target arrives (about 30 s); one iteration "
    "16 s later (about 46 s)",
    (2, "elevated"): "realigns several times, eventually stays in the target's proximity",
    (3, "normal"): "minimum distance right after the second waypoint (30 s); proximity "
    "kept, not stably close in the last 9.5 s",
    (3, "elevated"): "hard to stay close at the second waypoint; eventually approaches "
    "closely by the end",
}


def _quartiles(v: np.ndarray) -> str:
    v = v[np.isfinite(v)]
    if v.size == 0:
        return "–"
    q = np.percentile(v, [25, 50, 75])
    return f"{q[1]:.1f} ({q[0]:.1f}–{q[2]:.1f})"


def _share(mask: np.ndarray) -> str:
    return f"{100 * np.count_nonzero(mask) / mask.size:.1f} %"


def _numbers_row(label: str, t: pd.DataFrame, paper: str) -> str:
    cells = []
    for r in REACH_M:
        v = t[f"reach_{r:g}m_s"].to_numpy(dtype=float)
        cells += [_share(np.isfinite(v)), _share(np.isfinite(v) & (v <= 20.0 + ABOUT_S))]
        cells.append(_quartiles(v))
    return (
        f"| {label} | {paper} | "
        + " | ".join(cells)
        + f" | {np.median(t['min_distance_m']):.1f} | {t['packets_lost'].mean():.1f} |"
    )


def testbed_columns(claims: Sequence[Claim]) -> str:
    """The testbed claims' verdicts per robot program, e.g. ``"Algorithm 1: 2 hold, 13 do
    not hold; the authors' program: 15 do not hold"``."""
    parts = []
    for program in PROGRAMS:
        mine = [c for c in claims if c.preset == PRESET_PREFIX + program]
        if mine:
            parts.append(f"{PROGRAM_NAMES[program]}: {verdict_counts([c.verdict for c in mine])}")
    return "; ".join(parts)


def testbed_summary(claims: Sequence[Claim], results: TestbedResults) -> str:
    """One paragraph for the report's opening."""
    if not claims:
        return ""
    b = scenario1_bound()
    facing = results.tables.get((1, "normal", FACING))
    facing_words = ""
    if facing is not None:
        v = facing[f"reach_{REACH_M[0]:g}m_s"].to_numpy(dtype=float)
        if np.isfinite(v).any():
            facing_words = (
                f"; a robot starting facing the target reaches {REACH_M[0]:g} m in a median "
                f"{np.nanmedian(v):.1f} s"
            )
    return (
        f"The testbed (section 5.2; [the testbed](#testbed)): {len(claims)} readings of the "
        f"paper's descriptions of its four iterations per scenario, each against "
        f"{results.iterations:,} simulated iterations of the same hall — "
        + testbed_columns(claims)
        + f". Scenario 1's times look unattainable under the paper's own set-up: starting "
        f"{b['start_distance_m']:.1f} m away facing away, even an ideal single 180° "
        f"correction needs {b['decide_s']:.1f} + {b['turn_s']:.1f} + "
        f"{b['to_go_m']:.1f} m / {b['speed_mps']:.2f} m/s ≈ {b['ideal_s']:.1f} s, and one "
        f"{b['phi_deg']:g}° turn leaves a {b['phi_error_deg']:g}° heading error"
        + facing_words
        + "."
    )


def testbed_md(claims: Sequence[Claim], results: TestbedResults) -> str:
    """The report's section: the paper's numbers beside ours, the claims, the bound."""
    b = scenario1_bound()
    n = results.iterations
    head = []
    for r in REACH_M:
        head += [
            f"≤ {r:g} m in {results.iteration_s:g} s",
            f"≤ {r:g} m by {20 + ABOUT_S:g} s",
            f"time to {r:g} m, median (q25–q75) [s]",
        ]
    lines = [
        '<a id="testbed"></a>',
        "",
        "## The testbed (section 5.2): the paper's numbers beside ours",
        "",
        f"The paper's hall, robot and scenarios in the simulator (`hotcold testbed`; "
        f"docs/testbed.md), {n:,} seeded iterations of {results.iteration_s:g} s per scenario, "
        "noise level and robot program (seeds 1.."
        f"{n}); the paper ran four of each. Reach: the first start-of-cycle time within the "
        "distance; closest: the median closest approach; lost: broadcasts without a reading "
        "per iteration.",
        "",
        "| setting | the paper (four iterations) | "
        + " | ".join(head)
        + f" | closest, median [m] | lost / {results.cycles} |",
        "|---" * (len(head) + 4) + "|",
    ]
    for program in PROGRAMS:
        for (number, noise), paper in _PAPER_SAYS.items():
            t = results.tables.get((number, noise, program))
            if t is not None:
                label = f"S{number} {noise}, {PROGRAM_NAMES[program]}"
                lines.append(_numbers_row(label, t, paper if program == PROGRAMS[0] else "″"))
    facing = results.tables.get((1, "normal", FACING))
    if facing is not None:
        lines.append(
            _numbers_row(
                f"S1 normal, Algorithm 1, starting facing the target "
                f"({results.facing_heading_deg:.1f}°)",
                facing,
                "– (the paper's robot starts facing away)",
            )
        )
    lines += [
        "",
        "**Scenario 1's times under the paper's own set-up.** The robot starts "
        f"{b['start_distance_m']:.2f} m from the target, facing "
        f"{b['start_heading_error_deg']:.1f}° away from it, at {b['speed_mps']:.2f} m/s "
        f"({3.6 * b['speed_mps']:g} km/h), SWS "
        f"{b['sws']}, φ {b['phi_deg']:g}°, turns of {b['turn_s']:g} s. Algorithm 1 first "
        f"compares two windows of {b['sws']} readings, one every {b['cycle_s']:g} s: "
        f"{b['decide_s']:g} s, in which it drives on, straight away from the target, "
        f"{b['driven_m']:.1f} m until the hall's wall stops it, "
        f"{b['decide_distance_m']:.1f} m from the target. An ideal single correction — one "
        "180° turn pointing straight at the target, then straight at full speed until within "
        f"the halt distance — needs {b['decide_s']:g} s + {b['turn_s']:g} s + "
        f"{b['to_go_m']:.1f} m / {b['speed_mps']:.2f} m/s ≈ **{b['ideal_s']:.1f} s**, more "
        "than the paper's three iterations at about 20 s. And Hot-Cold does not turn by 180°: "
        f"one {b['phi_deg']:g}° turn leaves a heading error of {b['phi_error_deg']:g}°, and "
        f"driving on straight the robot passes the target {b['phi_pass_m']:.1f} m away, so "
        "at least one more comparison and turn are needed. Only a robot that starts facing "
        "the target (the last row) comes near the paper's times. So the paper's scenario-1 "
        "times look unattainable under its own set-up, not merely not reproduced.",
        "",
        "### Claims",
        "",
        "Each description of the paper's four iterations is an event of one iteration and the "
        "number k of the four that showed it. A claim *holds* when the simulated share's exact "
        f"95 % interval lies wholly above the least share under which k of "
        f"{PAPER_ITERATIONS} has a 5 % chance (k = 4: {100 * least_plausible_p(4, 4):.1f} %; "
        f"k = 3: {100 * least_plausible_p(3, 4):.1f} %); *does not hold* when it lies wholly "
        "below (the paper's observation would be a less than 5 % event in the simulated "
        'testbed); *not resolved* otherwise. "About t s" is read as at most '
        f't + {ABOUT_S:g} s; "reached" as within 3 m (the halt distance) and, a second '
        "reading, within 5 m.",
        "",
        "| claim | the paper says | criterion | "
        + " | ".join(PROGRAM_NAMES[p] for p in PROGRAMS)
        + " |",
        "|---|---|---|" + "---|" * len(PROGRAMS),
    ]
    by = {(c.id, c.preset): c for c in claims}
    from hotcold.experiments.report import verdict_md

    for cid in dict.fromkeys(c.id for c in claims):
        first = next(c for c in claims if c.id == cid)
        reading = f" (reading: {first.reading})" if first.reading else ""
        cells = []
        for p in PROGRAMS:
            c = by.get((cid, PRESET_PREFIX + p))
            cells.append("n/a" if c is None else f"{verdict_md(c)}: {c.key}")
        lines.append(
            f"| {cid} | {first.paper}{reading} | {first.criterion} | " + " | ".join(cells) + " |"
        )
    return "\n".join(lines) + "\n"
