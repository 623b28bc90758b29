"""The batch simulator: many independent runs at once, in one compiled loop.

A batch is the product of a list of configurations and a list of seeds. Every run is
reproducible from its seed alone: seed ``s`` gives ``SeedSequence(s).spawn(2)``, one
stream for the target's mobility and one for the radio's standard-normal fading samples
(one per cycle, scaled by each configuration's σ). Runs of the same seed therefore see the
same target path and the same fading sequence whatever the policy or parameters - common
random numbers, so policies are compared under identical conditions - and a run's result
never depends on the batch size, the other runs, the chunking or the number of threads.

Memory is bounded: cycles are processed in chunks of ``chunk_cycles``; only per-run state and
KPI accumulators persist, unless trajectories are requested.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from hotcold import layout as L
from hotcold.errors import ConfigError
from hotcold.mobility import TargetBatch
from hotcold.policies.config import pack_policy
from hotcold.sim import kernel as K
from hotcold.sim.config import SimConfig
from hotcold.sim.motion import ROBOT_SIZE

__all__ = ["KPI_COLUMNS", "SimResult", "run_streams", "simulate"]

KPI_COLUMNS = ("avg_distance_m", "cycles_in_range", "cycles_in_halt")


def run_streams(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """The ``(mobility, radio)`` generators of the run with this seed."""
    mob, radio = np.random.SeedSequence(seed).spawn(2)
    return np.random.Generator(np.random.PCG64(mob)), np.random.Generator(np.random.PCG64(radio))


@dataclass
class SimResult:
    """One row per run in ``runs``; per-cycle tables in ``trajectories`` when requested."""

    configs: list[SimConfig]
    seeds: list[int]
    runs: pd.DataFrame
    trajectories: dict[tuple[int, int], pd.DataFrame] = field(default_factory=dict)

    def summary(self) -> pd.DataFrame:
        """Mean and population standard deviation (ddof=0) of each KPI per configuration."""
        grouped = self.runs.groupby("config")[list(KPI_COLUMNS)]
        return grouped.agg(["mean", lambda v: float(np.std(v))]).rename(
            columns={"<lambda_0>": "std"}, level=1
        )


def _validate_seeds(seeds: Iterable[int]) -> list[int]:
    out = []
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0:
            raise ConfigError(f"seeds: each seed must be a non-negative integer, got {s!r}")
        out.append(int(s))
    if not out:
        raise ConfigError("seeds: at least one seed is required")
    if len(set(out)) != len(out):
        raise ConfigError("seeds: seeds must be distinct")
    return out


def _world_key(cfg: SimConfig) -> str:
    return cfg.model_dump_json(include={"cycles", "cycle_s", "arena", "mobility"})


def simulate(
    configs: SimConfig | Sequence[SimConfig],
    seeds: Iterable[int],
    *,
    trajectories: bool | Iterable[tuple[int, int]] = False,
    chunk_cycles: int = 2048,
) -> SimResult:
    """Run every configuration with every seed.

    ``trajectories``: ``True`` for all runs, or ``(config_index, seed)`` pairs.
    Returns a :class:`SimResult` whose ``runs`` table has the columns ``config``, ``seed``,
    ``avg_distance_m``, ``cycles_in_range``, ``cycles_in_halt``, and for Hot-Cold
    ``decisions`` (window-pair comparisons) and ``correct_decisions`` (those whose Hot/Cold
    indication agreed with the sign of the true change of the mean distance over the pair).
    """
    if isinstance(configs, SimConfig):
        configs = [configs]
    configs = list(configs)
    if not configs:
        raise ConfigError("configs: at least one configuration is required")
    seeds = _validate_seeds(seeds)
    if chunk_cycles < 1:
        raise ConfigError(f"chunk_cycles: must be >= 1, got {chunk_cycles}")
    if trajectories is True:
        wanted = {(c, s) for c in range(len(configs)) for s in seeds}
    elif trajectories is False:
        wanted = set()
    else:
        wanted = {(int(c), int(s)) for c, s in trajectories}
    groups: dict[str, list[int]] = {}
    for i, cfg in enumerate(configs):
        groups.setdefault(_world_key(cfg), []).append(i)
    frames = []
    trajs: dict[tuple[int, int], pd.DataFrame] = {}
    for members in groups.values():
        frame, tr = _simulate_world(
            [configs[i] for i in members], members, seeds, wanted, chunk_cycles
        )
        frames.append(frame)
        trajs.update(tr)
    runs = pd.concat(frames).sort_values(["config", "seed"], kind="stable").reset_index(drop=True)
    return SimResult(configs=configs, seeds=seeds, runs=runs, trajectories=trajs)


def _simulate_world(
    cfgs: list[SimConfig],
    indices: list[int],
    seeds: list[int],
    wanted: set[tuple[int, int]],
    chunk_cycles: int,
) -> tuple[pd.DataFrame, dict[tuple[int, int], pd.DataFrame]]:
    world = cfgs[0]
    streams = [run_streams(s) for s in seeds]
    targets = TargetBatch(
        world.mobility,
        [m for m, _ in streams],
        width=world.arena.width_m,
        height=world.arena.height_m,
        cycle_s=world.cycle_s,
    )
    n_seeds = len(seeds)
    n = len(cfgs) * n_seeds
    buf_size = max(c.policy.buffer_size() for c in cfgs)
    rf = np.zeros((n, K.RF_SIZE))
    ri = np.zeros((n, K.RI_SIZE), dtype=np.int64)
    pf = np.zeros((n, L.PF_SIZE))
    pi = np.zeros((n, L.PI_SIZE), dtype=np.int64)
    robot = np.zeros((n, ROBOT_SIZE))
    traj_keys: list[tuple[int, int]] = []
    for c, cfg in enumerate(cfgs):
        link = cfg.radio.link_budget()
        pfc, pic = pack_policy(cfg.policy, link)
        rows = slice(c * n_seeds, (c + 1) * n_seeds)
        pf[rows] = pfc
        pi[rows] = pic
        rf[rows, K.RF_INTERCEPT] = link.intercept_dbm
        rf[rows, K.RF_SLOPE] = link.slope_db
        rf[rows, K.RF_SIGMA] = cfg.radio.sigma_db
        rf[rows, K.RF_SENSITIVITY] = link.sensitivity_dbm
        rf[rows, K.RF_RANGE] = link.range_m
        rf[rows, K.RF_STEP] = cfg.robot_step_m
        rf[rows, K.RF_FREE_TURN] = math.radians(cfg.robot.free_turn_deg)
        ri[rows, K.RI_SEED] = np.arange(n_seeds)
        ri[rows, K.RI_DROP] = int(cfg.radio.drop_below_sensitivity)
        ri[rows, K.RI_TURN_CYCLES] = cfg.robot.turn_cycles
        ri[rows, K.RI_TRAJ] = -1
        if cfg.robot.start is not None:
            start = cfg.robot.start
        else:
            off = cfg.robot.start_offset or (0.0, link.range_m / 2.0)
            start = (targets.start[0] + off[0], targets.start[1] + off[1])
        robot[rows, 0] = start[0]
        robot[rows, 1] = start[1]
        h0 = math.radians(cfg.robot.start_heading_deg) % (2 * math.pi)
        robot[rows, 2] = h0
        robot[rows, 4] = math.cos(h0)
        robot[rows, 5] = math.sin(h0)
        for j, s in enumerate(seeds):
            if (indices[c], s) in wanted:
                ri[c * n_seeds + j, K.RI_TRAJ] = len(traj_keys)
                traj_keys.append((indices[c], s))
    sf = np.zeros((n, L.SF_SIZE))
    si = np.zeros((n, L.SI_SIZE), dtype=np.int64)
    buf = np.zeros((n, buf_size))
    kpi = np.zeros((n, K.K_SIZE))
    chunk = min(chunk_cycles, world.cycles)
    noise = np.empty((n_seeds, chunk))
    pos = np.empty((n_seeds, chunk, 2))
    traj = np.empty((len(traj_keys), chunk, len(K.TRAJ_FIELDS)))
    traj_parts: list[np.ndarray] = []
    done = 0
    while done < world.cycles:
        nk = min(chunk, world.cycles - done)
        targets.advance(nk, out=pos[:, :nk])
        for j, (_, radio) in enumerate(streams):
            radio.standard_normal(out=noise[j, :nk])
        K.run_chunk(nk, pos, noise, rf, ri, pf, pi, sf, si, buf, robot, kpi, traj)
        if traj_keys:
            traj_parts.append(traj[:, :nk].copy())
        done += nk
    cycles = world.cycles
    frame = pd.DataFrame(
        {
            "config": np.repeat(indices, n_seeds),
            "seed": np.tile(seeds, len(cfgs)),
            "avg_distance_m": kpi[:, K.K_SUM_D] / cycles,
            "cycles_in_range": kpi[:, K.K_IN_RANGE].astype(np.int64),
            "cycles_in_halt": kpi[:, K.K_IN_HALT].astype(np.int64),
            "decisions": si[:, L.SI_DECISIONS],
            "correct_decisions": si[:, L.SI_CORRECT],
        }
    )
    trajs = {}
    if traj_keys:
        full = np.concatenate(traj_parts, axis=1)
        t = np.arange(cycles)
        for row, key in enumerate(traj_keys):
            df = pd.DataFrame(full[row], columns=list(K.TRAJ_FIELDS))
            df.insert(0, "cycle", t)
            df["halted"] = df["halted"].astype(bool)
            df["moved"] = df["moved"].astype(bool)
            trajs[key] = df
    return frame, trajs
