"""Tuning Hot-Cold: the best (SWS, φ) per condition by simulation with common random numbers.

A *condition* is a fading σ, a robot speed and a target speed on top of a base configuration
(radio model, estimator, arena, ...). Its *candidates* are every (SWS, φ) of the given lists;
every candidate is run with the same seeds (the engine gives runs of one seed the same
target path and fading draws whatever the policy), so candidates are compared seed by seed:
the difference of two candidates on a seed has none of the seed's own luck in it.

Search, per condition, in one process (``tune``; one batched ``simulate`` call per stage):

successive halving
    The seeds are taken in stages (``stage_seeds``: an eighth of them, then doubling). After
    each stage but the last, a candidate is dropped when it is *clearly* worse than the
    current best: the one-sided bound ``mean(d) - z·se(d) > 0`` of its paired difference
    ``d`` from the best (``z`` = ``drop_z``, 3 by default) says so. The survivors go on to the
    next seeds; the last stage runs every survivor on every seed.
full search
    ``halving=False``: every candidate on every seed.

The answer of a condition: the candidate with the best mean over all seeds, and the
runner-up among the candidates run on all seeds, with the paired 95 % confidence interval
(Student t) of the runner-up's mean difference from the best (in the objective's units:
for ``avg_distance_m`` positive means the runner-up is farther from the target).

Grids too large for one process run on Dask (``run_dask``): the full search of every
condition as one resumable sweep (``hotcold.experiments.sweep.run_sweep``), reduced the same
way. The table (``TUNE_COLUMNS``, one row per condition) is what adaptive Hot-Cold loads
(``hotcold.policies.adaptive_table.load_table``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import product
from pathlib import Path

import numpy as np

from hotcold.errors import ConfigError
from hotcold.sim.config import SimConfig

__all__ = [
    "METRICS",
    "TUNE_COLUMNS",
    "Condition",
    "SearchResult",
    "condition_config",
    "paired_ci",
    "run_dask",
    "search",
    "stage_seeds",
    "tune",
    "write_table",
]

#: objective -> +1 to minimise, -1 to maximise
METRICS = {"avg_distance_m": 1.0, "cycles_in_range": -1.0, "cycles_in_halt": -1.0}

TUNE_COLUMNS = (
    "radio_model",
    "estimator",
    "sigma_db",
    "robot_speed_kmh",
    "robot_step_m",
    "target_speed_kmh",
    "cycles",
    "seeds",
    "metric",
    "sws",
    "phi_deg",
    "value",
    "runner_up_sws",
    "runner_up_phi_deg",
    "runner_up_value",
    "diff_mean",
    "diff_ci_low",
    "diff_ci_high",
    "candidates",
    "candidates_final",
    "robot_cycles",
)


@dataclass(frozen=True)
class Condition:
    """Fading σ [dB], robot and target speeds [km/h]."""

    sigma_db: float
    robot_speed_kmh: float
    target_speed_kmh: float


@dataclass
class SearchResult:
    """One condition's answer (see the module docstring)."""

    condition: Condition
    config: SimConfig
    candidates: list[tuple[int, float]]
    best: tuple[int, float]
    best_value: float
    runner_up: tuple[int, float] | None
    runner_up_value: float
    diff_mean: float
    diff_ci: tuple[float, float]
    survivors: list[int]  # candidates left after each stage
    robot_cycles: int
    means: dict[tuple[int, float], float] = field(default_factory=dict)


def condition_config(base: SimConfig, cond: Condition) -> SimConfig:
    """``base`` under condition ``cond`` (plain Hot-Cold; SWS and φ set per candidate)."""
    return base.with_(
        radio={"sigma_db": cond.sigma_db},
        robot={"speed_kmh": cond.robot_speed_kmh},
        mobility={"speed_kmh": cond.target_speed_kmh},
        policy={"name": "hotcold"},
    )


def stage_seeds(n: int, first: int | None = None) -> list[int]:
    """Cumulative seed counts of the halving stages: ``first`` (default ``max(8, n // 8)``),
    doubling, ending with ``n``."""
    first = max(8, n // 8) if first is None else first
    stages = []
    k = min(first, n)
    while k < n:
        stages.append(k)
        k *= 2
    stages.append(n)
    return stages


def paired_ci(diff: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """Mean and two-sided Student-t confidence interval of paired differences."""
    from scipy import stats

    n = diff.shape[0]
    m = float(np.mean(diff))
    if n < 2:
        return m, -math.inf, math.inf
    half = float(stats.t.ppf(0.5 + level / 2, n - 1) * np.std(diff, ddof=1) / math.sqrt(n))
    return m, m - half, m + half


def _values(cfgs: Sequence[SimConfig], seeds: Sequence[int], metric: str) -> np.ndarray:
    from hotcold.sim.engine import simulate

    res = simulate(list(cfgs), seeds=list(seeds), block_runs=max(4096, 4 * len(cfgs)))
    return res.columns[metric].astype(float).reshape(len(cfgs), len(seeds))


def search(
    base: SimConfig,
    cond: Condition,
    sws: Sequence[int],
    phi_deg: Sequence[float],
    seeds: Sequence[int],
    *,
    metric: str = "avg_distance_m",
    halving: bool = True,
    first_stage: int | None = None,
    drop_z: float = 3.0,
) -> SearchResult:
    """The best (SWS, φ) for one condition (module docstring)."""
    if metric not in METRICS:
        raise ConfigError(f"metric: {metric!r} is not one of {', '.join(METRICS)}")
    seeds = list(seeds)
    if len(seeds) < 2:
        raise ConfigError("seeds: at least 2 seeds are needed for a confidence interval")
    cands = list(product(sorted(set(sws)), sorted(set(phi_deg))))
    if not cands:
        raise ConfigError("candidates: give at least one SWS and one phi")
    cfg = condition_config(base, cond)
    configs = [cfg.with_(policy={"sws": s, "phi_deg": p}) for s, p in cands]
    sign = METRICS[metric]
    stages = stage_seeds(len(seeds), first_stage) if halving else [len(seeds)]
    # scores[c, j]: the objective (lower is better) of candidate c on seed j
    scores = np.full((len(cands), len(seeds)), np.nan)
    alive = np.arange(len(cands))
    done = 0
    survivors = []
    work = 0
    for i, upto in enumerate(stages):
        block = seeds[done:upto]
        scores[np.ix_(alive, np.arange(done, upto))] = sign * _values(
            [configs[c] for c in alive], block, metric
        )
        work += len(alive) * len(block) * cfg.cycles
        done = upto
        if i < len(stages) - 1 and len(alive) > 2:
            part = scores[alive, :done]
            best = int(np.argmin(part.mean(axis=1)))
            d = part - part[best]
            se = d.std(axis=1, ddof=1) / math.sqrt(done)
            clearly_worse = d.mean(axis=1) - drop_z * se > 0
            if (~clearly_worse).sum() < 2:  # keep the two best for the final comparison
                order = np.argsort(part.mean(axis=1))
                clearly_worse[order[:2]] = False
            alive = alive[~clearly_worse]
        survivors.append(int(len(alive)))
    final = scores[alive]
    means = final.mean(axis=1)
    order = np.argsort(means, kind="stable")
    b = int(alive[order[0]])
    result = SearchResult(
        condition=cond,
        config=cfg,
        candidates=cands,
        best=cands[b],
        best_value=float(sign * means[order[0]]),
        runner_up=None,
        runner_up_value=math.nan,
        diff_mean=math.nan,
        diff_ci=(math.nan, math.nan),
        survivors=survivors,
        robot_cycles=work,
        means={cands[int(c)]: float(sign * m) for c, m in zip(alive, means, strict=True)},
    )
    if len(order) > 1:
        r = int(alive[order[1]])
        m, lo, hi = paired_ci(scores[r] - scores[b])
        result.runner_up = cands[r]
        result.runner_up_value = float(sign * means[order[1]])
        result.diff_mean, result.diff_ci = m, (lo, hi)
    return result


def _row(res: SearchResult, metric: str, n_seeds: int) -> dict[str, object]:
    cfg = res.config
    ru = res.runner_up
    return {
        "radio_model": cfg.radio.model,
        "estimator": cfg.policy.estimator,
        "sigma_db": res.condition.sigma_db,
        "robot_speed_kmh": res.condition.robot_speed_kmh,
        "robot_step_m": cfg.robot_step_m,
        "target_speed_kmh": res.condition.target_speed_kmh,
        "cycles": cfg.cycles,
        "seeds": n_seeds,
        "metric": metric,
        "sws": res.best[0],
        "phi_deg": res.best[1],
        "value": res.best_value,
        "runner_up_sws": ru[0] if ru else -1,
        "runner_up_phi_deg": ru[1] if ru else math.nan,
        "runner_up_value": res.runner_up_value,
        "diff_mean": res.diff_mean,
        "diff_ci_low": res.diff_ci[0],
        "diff_ci_high": res.diff_ci[1],
        "candidates": len(res.candidates),
        "candidates_final": res.survivors[-1],
        "robot_cycles": res.robot_cycles,
    }


def tune(
    base: SimConfig,
    conditions: Sequence[Condition],
    sws: Sequence[int],
    phi_deg: Sequence[float],
    seeds: Sequence[int],
    *,
    metric: str = "avg_distance_m",
    halving: bool = True,
    on_condition=None,
):
    """One row per condition (``TUNE_COLUMNS``, a pandas table), searched in this process."""
    import pandas as pd

    rows = []
    for cond in conditions:
        res = search(base, cond, sws, phi_deg, seeds, metric=metric, halving=halving)
        rows.append(_row(res, metric, len(list(seeds))))
        if on_condition is not None:
            on_condition(res)
    return pd.DataFrame(rows, columns=list(TUNE_COLUMNS))


def run_dask(
    base: SimConfig,
    conditions: Sequence[Condition],
    sws: Sequence[int],
    phi_deg: Sequence[float],
    seeds: Sequence[int],
    runs_out: str | Path,
    *,
    metric: str = "avg_distance_m",
    scheduler: str | None = None,
    workers: int = 2,
    progress: bool = True,
):
    """The full search of every condition as one resumable sweep on Dask (its per-run
    table at ``runs_out``), reduced to one row per condition like :func:`tune`."""
    import pandas as pd

    from hotcold.experiments.grid import Point
    from hotcold.experiments.sweep import run_sweep

    if metric not in METRICS:
        raise ConfigError(f"metric: {metric!r} is not one of {', '.join(METRICS)}")
    seeds = tuple(sorted(set(seeds)))
    if len(seeds) < 2:
        raise ConfigError("seeds: at least 2 seeds are needed for a confidence interval")
    cands = list(product(sorted(set(sws)), sorted(set(phi_deg))))
    points, owner = [], {}
    for ci, cond in enumerate(conditions):
        cfg = condition_config(base, cond)
        for s, p in cands:
            pt = Point("tune", cfg.with_(policy={"sws": s, "phi_deg": p}), seeds)
            owner[pt.key] = (ci, (s, p))
            points.append(pt)
    table = run_sweep(
        points,
        runs_out,
        scheduler=scheduler,
        workers=workers,
        progress=progress,
        description="tune",
    )
    sign = METRICS[metric]
    rows = []
    for ci, cond in enumerate(conditions):
        keys = [pt.key for pt in points[ci * len(cands) : (ci + 1) * len(cands)]]
        part = table[table["point_key"].isin(keys)]
        wide = part.pivot(index="point_key", columns="seed", values=metric).loc[keys]
        scores = sign * wide.to_numpy(dtype=float)
        means = scores.mean(axis=1)
        order = np.argsort(means, kind="stable")
        b = int(order[0])
        cfg = condition_config(base, cond)
        res = SearchResult(
            condition=cond,
            config=cfg,
            candidates=cands,
            best=cands[b],
            best_value=float(sign * means[b]),
            runner_up=None,
            runner_up_value=math.nan,
            diff_mean=math.nan,
            diff_ci=(math.nan, math.nan),
            survivors=[len(cands)],
            robot_cycles=len(cands) * len(seeds) * cfg.cycles,
        )
        if len(order) > 1:
            r = int(order[1])
            m, lo, hi = paired_ci(scores[r] - scores[b])
            res.runner_up, res.runner_up_value = cands[r], float(sign * means[r])
            res.diff_mean, res.diff_ci = m, (lo, hi)
        rows.append(_row(res, metric, len(seeds)))
    return pd.DataFrame(rows, columns=list(TUNE_COLUMNS))


def write_table(table, out: str | Path) -> Path:
    """Write the tuned table to ``out``: Parquet, or CSV when it ends in ``.csv``."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix == ".csv":
        table.to_csv(out, index=False)
    else:
        table.to_parquet(out, index=False)
    return out
