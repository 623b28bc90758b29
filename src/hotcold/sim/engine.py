"""The batch engine: many independent runs at once, through one compiled pipeline.

A batch is the product of a list of configurations and a list of seeds. Every run is
reproducible from its seed alone: its target's path and its fading draws are counter-based
streams of the seed (``hotcold.rng``), so runs of the same seed see the same target path
and the same fading sequence whatever the policy or parameters (common random numbers, so
policies are compared under identical conditions), and a run's result never depends on the
batch, the other runs, the block or chunk sizes, or the number of threads.

Configurations that share a world (cycles, cycle length, arena, target mobility), a
follower and a radio stage (a compiled radio model's, or the one that every log-distance
model shares) run together: the target positions and fading draws of each seed are prepared once
(compiled, in parallel over seeds) and read by all the runs of that seed
(``hotcold.sim.kernel``). Each follower runs apart from the others, through entry points
compiled for it alone (``hotcold.policies.codegen``): a run of Hot-Cold beside any other
followers reuses the entry points every Hot-Cold run uses, instead of compiling a set of
its own for each combination of followers (each costs about 10 s of compilation); a batch
of several followers thus prepares its seeds' paths and draws once per follower.

Memory is bounded whatever the batch: seeds are processed in blocks of at most
``block_runs`` runs (4096), and each thread prepares a seed's target path and fading draws
``chunk_cycles`` at a time (12 kB), so the working set is about ``block_runs · 0.9 kB`` of
run state (about 3.6 MB; each setting's parameter records are packed once and shared by its
runs) plus the result columns (56 B a run), unless trajectories are requested
(96 B per cycle of each requested run). A block also holds at most ``BLOCK_BUFFER_BYTES``
(64 MB) of policy scratch buffers, so a block of particle filters (80 B a particle) holds
fewer runs.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np

from hotcold.errors import ConfigError
from hotcold.mobility import (
    initial_target_state,
    pack_mobility,
    script_array,
    start_position,
)
from hotcold.policies.codegen import kernel_module
from hotcold.policies.follower import pack_policy, state_dtype
from hotcold.radio import RADIO_DTYPE, pack_radio
from hotcold.radio_models import get_radio_model
from hotcold.registry import CYCLE_ORDERS
from hotcold.rng import (
    STREAM_FADING,
    STREAM_INTERFERENCE,
    STREAM_MOBILITY,
    STREAM_POLICY,
    stream_keys,
)
from hotcold.safety import SAFETY_DTYPE, pack_safety, pack_safety_state
from hotcold.sim import kernel as K
from hotcold.sim.config import SimConfig
from hotcold.sim.metrics import METRICS_DTYPE, METRICS_PARAMS_DTYPE, pack_metrics
from hotcold.sim.motion import DRIVE_DTYPE, pack_drive, pack_robots

__all__ = [
    "KPI_COLUMNS",
    "RUN_COLUMNS",
    "PackedWorld",
    "SimResult",
    "kernel_radio_model",
    "prepare",
    "prepare_batches",
    "simulate",
]

KPI_COLUMNS = ("avg_distance_m", "cycles_in_range", "cycles_in_halt")
#: cycles prepared at a time per seed (a thread's buffers: 24 B a cycle)
DEFAULT_CHUNK_CYCLES = 512
#: robot-cycles of one compiled call (about 0.2 s): Ctrl-C waits for no more than that
SEGMENT_WORK = 8_000_000
#: scratch-buffer bytes of one block at most (the particle filter's buffers are 80 B a
#: particle): a block of costly-buffer runs holds fewer runs
BLOCK_BUFFER_BYTES = 64 * 2**20


#: a world's sub-stepped drive among walls, relative to the open field's drive (measured in
#: benchmarks/bench_world.py: 3x with no walls, 6x in a hall, 10x with 14 wall segments)
WORLD_COST = 10


def _relative_cost(cfg: SimConfig) -> int:
    """Compute per robot-cycle relative to Hot-Cold's in the open field: the follower's
    own (``Follower.cost``), times ``WORLD_COST`` in a world."""
    cost = max(1, round(cfg.policy.cost()))
    if cfg.world is not None:
        cost *= WORLD_COST
    return cost


#: the columns of a result, in order
RUN_COLUMNS = ("config", "seed", *KPI_COLUMNS, "decisions", "correct_decisions")


@dataclass
class SimResult:
    """One entry per run in ``columns`` (numpy arrays, sorted by configuration, then seed);
    ``runs`` is the same as a pandas table; per-cycle tables in ``trajectories``."""

    configs: list[SimConfig]
    seeds: list[int]
    columns: dict[str, np.ndarray]
    trajectories: dict[tuple[int, int], Any] = field(default_factory=dict)
    _runs: Any = field(default=None, repr=False)

    @property
    def runs(self):  # -> pandas.DataFrame (pandas is imported only when it is asked for)
        """The runs as a pandas table with the columns ``RUN_COLUMNS``."""
        if self._runs is None:
            import pandas as pd

            self._runs = pd.DataFrame(self.columns)
        return self._runs

    def summary(self):
        """Mean and population standard deviation (ddof=0) of each KPI per configuration."""
        grouped = self.runs.groupby("config")[list(KPI_COLUMNS)]
        return grouped.agg(["mean", lambda v: float(np.std(v))]).rename(
            columns={"<lambda_0>": "std"}, level=1
        )


def _validate_seeds(seeds: Iterable[int]) -> np.ndarray:
    if isinstance(seeds, range) and seeds.step > 0:  # distinct by construction
        if len(seeds) == 0:
            raise ConfigError("seeds: at least one seed is required")
        if seeds.start < 0 or seeds[-1] >= 2**63:
            raise ConfigError(f"seeds: each seed must be an integer in [0, 2**63), got {seeds}")
        return np.arange(seeds.start, seeds.stop, seeds.step, dtype=np.int64)
    out = []
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or not 0 <= s < 2**63:
            raise ConfigError(f"seeds: each seed must be an integer in [0, 2**63), got {s!r}")
        out.append(int(s))
    if not out:
        raise ConfigError("seeds: at least one seed is required")
    if len(set(out)) != len(out):
        raise ConfigError("seeds: seeds must be distinct")
    return np.array(out, dtype=np.int64)


def kernel_radio_model(cfg: SimConfig) -> str | None:
    """The radio model compiled into the kernel of ``cfg``'s block: its name for a compiled
    model (``hotcold.radio_models``), ``None`` for a log-distance one (every log-distance
    model runs the one radio stage, on its record's intercept and slope)."""
    return cfg.radio.model if get_radio_model(cfg.radio.model).compiled else None


def _block_key(cfg: SimConfig) -> tuple:
    """Configurations with equal keys run in one block: a world, a follower and the radio
    stage (a compiled radio model's, or the log-distance one)."""
    return (
        cfg.cycles,
        cfg.cycle_s,
        cfg.arena,
        cfg.mobility,
        cfg.world,
        cfg.policy.name,
        kernel_radio_model(cfg),
    )


def simulate(
    configs: SimConfig | Sequence[SimConfig],
    seeds: Iterable[int],
    *,
    trajectories: bool | Iterable[tuple[int, int]] = False,
    chunk_cycles: int | None = None,
    block_runs: int = 4096,
    trajectory_tables: bool = True,
) -> SimResult:
    """Run every configuration with every seed.

    ``chunk_cycles``: cycles of target path and fading prepared at a time per seed (``None``:
    ``DEFAULT_CHUNK_CYCLES``); ``block_runs``: runs per block. Neither changes a result.
    ``trajectories``: ``True`` for all runs, or ``(config_index, seed)`` pairs; each is a
    pandas table of ``TRAJ_FIELDS`` per cycle, or with ``trajectory_tables=False`` a numpy
    array of ``kernel.TRAJ_DTYPE`` records, one per cycle (``a["distance_m"]``; no per-run
    table to build). The
    result's columns are ``config``, ``seed``, ``avg_distance_m``, ``cycles_in_range``,
    ``cycles_in_halt``, and for Hot-Cold
    ``decisions`` (window-pair comparisons) and ``correct_decisions`` (those whose Hot/Cold
    indication agreed with the sign of the true change of the mean distance over the pair).
    """
    configs, seed_arr, wanted = _checked(configs, seeds, trajectories, chunk_cycles, block_runs)
    parts: list[dict[str, np.ndarray]] = []
    trajs: dict[tuple[int, int], Any] = {}
    for world, block_seeds in _blocks(configs, seed_arr, block_runs):
        part, tr = world.run(block_seeds, wanted, chunk_cycles, trajectory_tables)
        parts.append(part)
        trajs.update(tr)
    columns = {c: np.concatenate([p[c] for p in parts]) for c in RUN_COLUMNS}
    if len(parts) > 1:
        order = np.lexsort((columns["seed"], columns["config"]))
        columns = {c: v[order] for c, v in columns.items()}
    return SimResult(configs=configs, seeds=seed_arr.tolist(), columns=columns, trajectories=trajs)


def prepare(
    configs: SimConfig | Sequence[SimConfig],
    seeds: Iterable[int],
    *,
    trajectories: bool | Iterable[tuple[int, int]] = False,
    block_runs: int = 4096,
) -> int:
    """Compile (or load from the cache) every entry point that :func:`simulate` with the
    same arguments calls, running no cycle; return how many blocks it looked at."""
    return prepare_batches([(configs, seeds)], trajectories=trajectories, block_runs=block_runs)


def prepare_batches(
    batches: Iterable[tuple[SimConfig | Sequence[SimConfig], Iterable[int]]],
    *,
    trajectories: bool | Iterable[tuple[int, int]] = False,
    block_runs: int = 4096,
) -> int:
    """:func:`prepare` for every ``(configs, seeds)`` batch, each entry point once across
    them; return how many blocks it looked at.

    A sweep calls it with its tasks before it hands them to worker processes: the
    compilation happens once, here, where its progress can be shown, and the workers load
    the cached code instead of each compiling the same entry points."""
    seen: set[tuple] = set()
    blocks = 0
    for configs, seeds in batches:
        configs, seed_arr, wanted = _checked(configs, seeds, trajectories, None, block_runs)
        for world, block_seeds in _blocks(configs, seed_arr, block_runs):
            key = world.entry_key(block_seeds, wanted)
            blocks += 1
            if key not in seen:
                seen.add(key)
                world.run(block_seeds, wanted, None, compile_only=True)
    return blocks


def _checked(configs, seeds, trajectories, chunk_cycles, block_runs):
    if isinstance(configs, SimConfig):
        configs = [configs]
    configs = list(configs)
    if not configs:
        raise ConfigError("configs: at least one configuration is required")
    seed_arr = _validate_seeds(seeds)
    if chunk_cycles is not None and chunk_cycles < 1:
        raise ConfigError(f"chunk_cycles: must be >= 1 or None, got {chunk_cycles}")
    if block_runs < 1:
        raise ConfigError(f"block_runs: must be >= 1, got {block_runs}")
    if trajectories is True:
        wanted = {(c, int(s)) for c in range(len(configs)) for s in seed_arr}
    elif trajectories is False:
        wanted = set()
    else:
        wanted = {(int(c), int(s)) for c, s in trajectories}
    return configs, seed_arr, wanted


def _blocks(configs: list[SimConfig], seed_arr: np.ndarray, block_runs: int):
    """The blocks of a batch: each world and follower's configurations, packed once, with
    one block of seeds at a time."""
    groups: dict[tuple, list[int]] = {}
    for i, cfg in enumerate(configs):
        groups.setdefault(_block_key(cfg), []).append(i)
    for members in groups.values():
        world = PackedWorld([configs[i] for i in members], members)
        buf_bytes = 8 * max(configs[i].policy.buffer_size() for i in members)
        runs_cap = max(1, min(block_runs, BLOCK_BUFFER_BYTES // buf_bytes))
        nb = max(1, runs_cap // len(members))
        for b0 in range(0, seed_arr.shape[0], nb):
            yield world, seed_arr[b0 : b0 + nb]


class PackedWorld:
    """The configurations of one block (a world and a follower, :func:`_block_key`), packed
    once into their stages' records: what the engine's entry points read, and what the
    Gymnasium environment steps on (``hotcold.gym.world``)."""

    def __init__(self, cfgs: list[SimConfig], indices: list[int]) -> None:
        self.world = cfgs[0]
        self.indices = np.asarray(indices, dtype=np.int64)
        n = len(cfgs)
        self.radio = np.empty(n, dtype=RADIO_DTYPE)
        # the block's follower, with a parameter record per setting
        self.follower = cfgs[0].policy.spec()
        if any(cfg.policy.spec() is not self.follower for cfg in cfgs):
            raise ValueError("a block's configurations share one follower (see _block_key)")
        #: the compiled radio model of the block's radio stage (None: log-distance)
        self.radio_model = kernel_radio_model(cfgs[0])
        if any(kernel_radio_model(cfg) != self.radio_model for cfg in cfgs):
            raise ValueError("a block's configurations share one radio stage (see _block_key)")
        self.policy = np.zeros(n, dtype=self.follower.params_dtype())
        self.drive = np.zeros(n, dtype=DRIVE_DTYPE)
        self.safety = np.zeros(n, dtype=SAFETY_DTYPE)
        self.metrics = np.zeros(n, dtype=METRICS_PARAMS_DTYPE)
        self.order = np.empty(n, dtype=np.int64)
        self.start = np.empty((n, 2))  # the robot's start [m], per configuration
        self.heading = np.empty(n)
        w = self.world  # the target's world is shared: its records are made once
        self.mobility = pack_mobility(
            w.mobility, width=w.arena.width_m, height=w.arena.height_m, cycle_s=w.cycle_s
        )[None]
        self.script = script_array(w.mobility)
        self.target_start = start_position(
            w.mobility, width=w.arena.width_m, height=w.arena.height_m
        )
        self.segments = np.zeros((0, 4)) if w.world is None else w.world.segments()
        self.in_world = int(w.world is not None)
        # a sweep's settings share a few radio configurations (most differ in σ alone):
        # each is packed once (packing one, with its interferers, is about a millisecond)
        radios: dict[object, tuple[object, np.ndarray, float]] = {}
        for c, cfg in enumerate(cfgs):
            known = radios.get(cfg.radio)
            if known is None:
                link = cfg.radio.link_budget()
                known = radios[cfg.radio] = (link, pack_radio(cfg.radio, link), link.range_m)
            link, self.radio[c], range_m = known
            self.policy[c] = pack_policy(cfg.policy, link)
            self.drive[c] = pack_drive(cfg)
            self.safety[c] = pack_safety(cfg.robot.safety)
            self.metrics[c] = pack_metrics(cfg.metrics, range_m)
            self.order[c] = CYCLE_ORDERS[cfg.cycle_order]
            self.start[c] = cfg.robot_start()
            self.heading[c] = math.radians(cfg.robot.start_heading_deg) % (2 * math.pi)
        self.buf_size = max(c.policy.buffer_size() for c in cfgs)
        self.cost = max(_relative_cost(c) for c in cfgs)
        self.settings = np.empty(n, dtype=K.SETTING_DTYPE)
        self.settings["cycle_order"] = self.order
        layout = [c.policy.antenna_layout() for c in cfgs]
        self.settings["antennas"] = [a for a, _ in layout]
        self.settings["antenna_spacing_m"] = [s for _, s in layout]
        self.settings["world"] = self.in_world
        self.antennas = int(self.settings["antennas"].max())

    def _traj_rows(
        self, seeds: np.ndarray, wanted: set[tuple[int, int]]
    ) -> tuple[np.ndarray, list[tuple[int, int]]]:
        """Each run's row in the block's trajectory array (-1: none), and the rows' keys."""
        ns = seeds.shape[0]
        traj_rows = np.full(self.indices.shape[0] * ns, -1, dtype=np.int64)
        traj_keys: list[tuple[int, int]] = []
        if wanted:
            for c, ci in enumerate(self.indices.tolist()):
                for j, s in enumerate(seeds.tolist()):
                    if (ci, s) in wanted:
                        traj_rows[c * ns + j] = len(traj_keys)
                        traj_keys.append((ci, s))
        return traj_rows, traj_keys

    def _parallel(self, ns: int) -> bool:
        """Whether a block of ``ns`` seeds runs on the worker threads."""
        return ns > 1 and self.indices.shape[0] * ns * self.world.cycles >= K.PARALLEL_MIN_WORK

    def entry_key(self, seeds: np.ndarray, wanted: set[tuple[int, int]]) -> tuple:
        """What selects the compiled entry point a block of ``seeds`` calls."""
        traj_rows, _ = self._traj_rows(seeds, wanted)
        paths = self._paths(traj_rows, seeds.shape[0])
        return (
            self.follower.name,
            tuple(sorted(paths)),
            self._parallel(seeds.shape[0]),
            self.radio_model,
        )

    def _paths(self, traj_rows: np.ndarray, ns: int) -> set[bool]:
        """The loops the block's runs take (``True``: the open field's), by the kernel's own
        rule (``hotcold.sim.kernel.in_open_field``, run here as Python)."""
        rule = K.in_open_field.py_func
        settings = self.settings.view(np.recarray)
        paths = set()
        for c in range(settings.shape[0]):
            rows = traj_rows[c * ns : (c + 1) * ns]
            if (rows < 0).any():  # runs without a trajectory
                paths.add(bool(rule(settings[c], -1)))
            if (rows >= 0).any():  # runs with one
                paths.add(bool(rule(settings[c], 0)))
        return paths

    def run(
        self,
        seeds: np.ndarray,
        wanted: set[tuple[int, int]],
        chunk_cycles: int | None,
        tables: bool = True,
        compile_only: bool = False,
    ) -> tuple[dict[str, np.ndarray], dict[tuple[int, int], Any]]:
        w = self.world
        ns = seeds.shape[0]
        nc = self.indices.shape[0]
        n = nc * ns
        target_state = initial_target_state(self.target_start, ns)
        mobility_keys = np.empty(ns, dtype=np.uint64)
        stream_keys(seeds, STREAM_MOBILITY, mobility_keys)
        fading_keys = np.empty((ns, self.antennas), dtype=np.uint64)
        for a in range(self.antennas):  # antenna a: stream STREAM_FADING + a
            stream_keys(seeds, STREAM_FADING + a, fading_keys[:, a])
        interference_keys = np.empty(ns, dtype=np.uint64)
        stream_keys(seeds, STREAM_INTERFERENCE, interference_keys)
        traj_rows, traj_keys = self._traj_rows(seeds, wanted)
        robot = pack_robots(
            np.repeat(self.start[:, 0], ns),
            np.repeat(self.start[:, 1], ns),
            np.repeat(self.heading, ns),
        )
        stage = pack_safety_state(n)
        policy_keys = np.empty(ns, dtype=np.uint64)
        stream_keys(seeds, STREAM_POLICY, policy_keys)
        state = np.zeros(n, dtype=state_dtype(self.follower))  # the follower's, per run
        state["rng_key"] = np.tile(policy_keys, nc)
        buf = np.zeros((n, self.buf_size))
        metrics = np.zeros(n, dtype=METRICS_DTYPE)
        if chunk_cycles is None:
            chunk_cycles = DEFAULT_CHUNK_CYCLES
        chunk = min(chunk_cycles, w.cycles)
        traj = np.empty((len(traj_keys), w.cycles if traj_keys else 0), dtype=K.TRAJ_DTYPE)
        kernel = kernel_module(self.follower, self._paths(traj_rows, ns), self.radio_model)
        if self._parallel(ns):
            block, threads = kernel.simulate_block, numba.get_num_threads()
        else:
            block, threads = kernel.simulate_block_serial, 1
        # segments of at most SEGMENT_WORK Hot-Cold-equivalent robot-cycles: Ctrl-C is
        # honoured between them
        segment = max(1, SEGMENT_WORK // (n * self.cost))
        if segment < chunk:
            chunk = segment
        else:
            segment = segment // chunk * chunk
        world = (self.mobility, self.script, self.segments)
        seed_records = (mobility_keys, fading_keys, interference_keys, target_state)
        # flat tuples, in the order of kernel.SETTING_* and kernel.RUN_*
        setting_records = (
            self.settings,
            self.radio,
            self.safety,
            self.drive,
            self.metrics,
            self.policy,
        )
        run_records = (traj_rows, buf, robot, stage, metrics, traj, state)
        scratch = K.scratch_arrays(threads, chunk)
        if compile_only:  # no cycle: the call compiles the entry point for these types
            block(0, 0, chunk, world, seed_records, setting_records, run_records, scratch)
            return {}, {}
        for k_start in range(0, w.cycles, segment):
            end = min(k_start + segment, w.cycles)
            block(k_start, end, chunk, world, seed_records, setting_records, run_records, scratch)
        part = {
            "config": np.repeat(self.indices, ns),
            "seed": np.tile(seeds, nc),
            "avg_distance_m": metrics["sum_distance_m"] / w.cycles,
            "cycles_in_range": metrics["cycles_in_range"].copy(),
            "cycles_in_halt": metrics["cycles_in_halt"].copy(),
            "decisions": metrics["decisions"].copy(),
            "correct_decisions": metrics["correct_decisions"].copy(),
        }
        trajs: dict[tuple[int, int], Any] = {}
        if traj_keys and not tables:
            trajs = {key: traj[row] for row, key in enumerate(traj_keys)}
        elif traj_keys:
            import pandas as pd

            t = np.arange(w.cycles)
            for row, key in enumerate(traj_keys):
                df = pd.DataFrame(traj[row])
                df.insert(0, "cycle", t)
                df["halted"] = df["halted"].astype(bool)
                df["moved"] = df["moved"].astype(bool)
                df["avoidances"] = df["avoidances"].astype(np.int64)
                trajs[key] = df
        return part, trajs
