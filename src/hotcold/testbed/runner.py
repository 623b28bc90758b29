"""Run the testbed's scenarios on the engine and measure what the paper reports.

Per iteration (one seed): the time to reach the target (the first start-of-cycle time at
which the robot is within the halt distance of it; ``None`` when it never is within the
iteration), the mean, closest and final robot–target distance over the iteration, and the
packets lost (the broadcasts that gave no reading). Over many seeded iterations: the
median and quartiles of the time to reach (over the iterations that reach) and the fraction
that reach within the iteration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hotcold.errors import ConfigError
from hotcold.testbed.scenarios import scenario, scenario_config

__all__ = ["ScenarioRun", "iteration_metrics", "iteration_table", "run_scenario", "statistics"]


def iteration_metrics(
    distance_m: np.ndarray, rssi_dbm: np.ndarray, cycle_s: float, halt_m: float
) -> dict[str, Any]:
    """The KPIs of one iteration from its per-cycle distances and readings (NaN: lost)."""
    within = np.flatnonzero(distance_m <= halt_m)
    return {
        "time_to_reach_s": float(within[0] * cycle_s) if within.size else None,
        "mean_distance_m": float(np.mean(distance_m)),
        "min_distance_m": float(np.min(distance_m)),
        "final_distance_m": float(distance_m[-1]),
        "packets_lost": int(np.count_nonzero(np.isnan(rssi_dbm))),
        "packets": int(rssi_dbm.shape[0]),
    }


@dataclass
class ScenarioRun:
    """The iterations of one scenario under one noise level, and statistics over many."""

    scenario: int
    noise: str
    preset: str
    seeds: list[int]
    config: Any  # SimConfig
    note: str
    iterations: list[dict[str, Any]]
    samples: Any  # pandas table, one row per iteration and cycle
    statistics: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "noise": self.noise,
            "preset": self.preset,
            "note": self.note,
            "seeds": self.seeds,
            "halt_distance_m": self.config.policy.halt_distance_m,
            "iterations": self.iterations,
            "statistics": self.statistics,
            "config": self.config.model_dump(mode="json"),
        }


def run_scenario(
    number: int,
    noise: str,
    *,
    iterations: int = 4,
    seed: int = 1,
    statistics_iterations: int = 0,
    preset: str = "paper",
    scenario2_destination: str = "corrected",
    **overrides: Any,
) -> ScenarioRun:
    """Run scenario ``number`` under ``noise``: ``iterations`` seeded iterations
    (seeds ``seed .. seed + iterations - 1``) with every sample kept, and, when
    ``statistics_iterations`` is more than 0, statistics over that many iterations (seeds
    from ``seed`` on: the kept iterations are the first of them). One engine call."""
    import pandas as pd

    from hotcold.sim import simulate

    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise ConfigError(f"iterations: must be an integer >= 1, got {iterations!r}")
    if not isinstance(statistics_iterations, int) or statistics_iterations < 0:
        raise ConfigError(
            f"statistics_iterations: must be an integer >= 0, got {statistics_iterations!r}"
        )

    cfg = scenario_config(
        number, noise, preset=preset, scenario2_destination=scenario2_destination, **overrides
    )
    sc = scenario(number, scenario2_destination=scenario2_destination)
    halt = cfg.policy.halt_distance_m
    seeds = list(range(seed, seed + max(iterations, statistics_iterations)))
    res = simulate(cfg, seeds, trajectories=True, trajectory_tables=False)
    metrics = [
        iteration_metrics(
            res.trajectories[(0, s)]["distance_m"],
            res.trajectories[(0, s)]["rssi_dbm"],
            cfg.cycle_s,
            halt,
        )
        for s in seeds
    ]
    kept = seeds[:iterations]
    rows = [{"iteration": i + 1, "seed": s, **metrics[i]} for i, s in enumerate(kept)]
    frames = []
    for i, s in enumerate(kept):
        a = res.trajectories[(0, s)]
        df = pd.DataFrame(a)
        cycle = np.arange(a.shape[0])
        df.insert(0, "t_s", cycle * cfg.cycle_s)
        df.insert(0, "cycle", cycle)
        df.insert(0, "seed", s)
        df.insert(0, "iteration", i + 1)
        df.insert(0, "noise", noise)
        df.insert(0, "scenario", number)
        df["halted"] = df["halted"].astype(bool)
        df["moved"] = df["moved"].astype(bool)
        if "avoidances" in df:
            df["avoidances"] = df["avoidances"].astype(np.int64)
        df["lost"] = df["rssi_dbm"].isna()
        frames.append(df)
    samples = pd.concat(frames, ignore_index=True)
    run = ScenarioRun(number, noise, preset, kept, cfg, sc.note, rows, samples)
    if statistics_iterations > 0:
        run.statistics = statistics(metrics[:statistics_iterations], seeds[:statistics_iterations])
    return run


def iteration_table(
    number: int,
    noise: str,
    seeds: list[int],
    *,
    reach_m: tuple[float, ...] = (3.0,),
    preset: str = "paper",
    **overrides: Any,
):
    """One row per seeded iteration of scenario ``number`` under ``noise``: the time to reach
    within each distance of ``reach_m`` (columns ``reach_<r>m_s``, NaN when the iteration
    never comes that close; first start-of-cycle time, as :func:`iteration_metrics`), the
    closest distance and the time it is first attained, the final distance and the packets
    lost. One engine call, no samples kept."""
    import pandas as pd

    from hotcold.sim import simulate

    if not seeds:
        raise ConfigError("seeds: at least one seed is needed")
    bad = [r for r in reach_m if not (isinstance(r, int | float) and math.isfinite(r) and r > 0)]
    if bad:
        raise ConfigError(f"reach_m: distances must be positive and finite, got {bad!r}")
    cfg = scenario_config(number, noise, preset=preset, **overrides)
    res = simulate(cfg, list(seeds), trajectories=True, trajectory_tables=False)
    rows = []
    for s in seeds:
        a = res.trajectories[(0, s)]
        d = a["distance_m"]
        row: dict[str, Any] = {"seed": int(s)}
        for r in reach_m:
            within = np.flatnonzero(d <= r)
            row[f"reach_{r:g}m_s"] = float(within[0] * cfg.cycle_s) if within.size else math.nan
        closest = int(np.argmin(d))
        row.update(
            min_distance_m=float(d[closest]),
            min_distance_t_s=closest * cfg.cycle_s,
            final_distance_m=float(d[-1]),
            packets_lost=int(np.count_nonzero(np.isnan(a["rssi_dbm"]))),
        )
        rows.append(row)
    return pd.DataFrame(rows)


def statistics(metrics: list[dict[str, Any]], seeds: list[int]) -> dict[str, Any]:
    """Median and quartiles of the time to reach (over the iterations that reach), the
    fraction that reach, and the quartiles of the mean and of the closest distance, over
    many iterations."""
    times = np.array(
        [math.nan if m["time_to_reach_s"] is None else m["time_to_reach_s"] for m in metrics]
    )
    mean_d = np.array([m["mean_distance_m"] for m in metrics])
    min_d = np.array([m["min_distance_m"] for m in metrics])
    lost = np.array([m["packets_lost"] for m in metrics])
    reached = times[~np.isnan(times)]

    def quartiles(v: np.ndarray) -> dict[str, float | None]:
        if v.size == 0:
            return {"q25": None, "median": None, "q75": None}
        q = np.percentile(v, [25, 50, 75])
        return {"q25": float(q[0]), "median": float(q[1]), "q75": float(q[2])}

    return {
        "iterations": len(metrics),
        "seeds": [int(seeds[0]), int(seeds[-1])],
        "fraction_reached": float(reached.size / times.size),
        "time_to_reach_s": quartiles(reached),
        "mean_distance_m": quartiles(mean_d),
        "min_distance_m": quartiles(min_d),
        "packets_lost_mean": float(lost.mean()),
    }
