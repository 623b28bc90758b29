"""Run a parameter sweep on Dask distributed, resumably, into one tidy results table.

The sweep's settings (:func:`hotcold.experiments.grid.expand`) times their seeds are split
into *tasks*; a task is a group of settings that share a world (cycles, arena, mobility)
times a block of seeds, computed by one batched :func:`hotcold.sim.simulate` call. Every
task's rows are written, as soon as they arrive, to their own Parquet part file (written to
a temporary name, then atomically renamed) under ``<out>.parts/``; the client writes them,
so workers need no shared file system. When every task is done the parts are combined into
``out`` (Parquet, or CSV when ``out`` ends in ``.csv``), one row per run, every parameter
and the seed in its own column, sorted in grid order then by seed.

Resuming: a sweep started again with the same output path reads the existing parts, and
plans tasks only for the ``(setting, seed)`` rows that are missing; a finished row is never
lost (its part is on disk before the next task is awaited) or duplicated (rows are keyed by
setting key and seed and checked when combined). Runs are reproducible from their seed
alone, so the table does not depend on how the rows were split into tasks or workers.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import signal
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from hotcold.errors import ConfigError, HotColdError, Interrupted
from hotcold.experiments.grid import Grid, Point, expand, flatten
from hotcold.sim import SimConfig, simulate

__all__ = [
    "KPI_OUTPUTS",
    "SweepError",
    "Task",
    "check_scheduler_address",
    "parts_dir",
    "plan_tasks",
    "read_parts",
    "run_sweep",
    "run_task",
]

#: the per-run outputs of the simulator, after the parameter columns
KPI_OUTPUTS = (
    "avg_distance_m",
    "cycles_in_range",
    "cycles_in_halt",
    "decisions",
    "correct_decisions",
)

_ADDRESS = re.compile(r"^(tcp|tls|inproc|ucx|ws|wss)://[^\s/:]+(:\d{1,5})?$|^[^\s/:]+:\d{1,5}$")


#: how long to wait for an existing scheduler before giving up
SCHEDULER_TIMEOUT = "5s"


class SweepError(HotColdError, RuntimeError):
    """A sweep could not run or its stored results are inconsistent."""


@dataclass(frozen=True)
class Task:
    """A group of settings (same world) times a block of seeds: one ``simulate()`` call."""

    key: str
    presets: tuple[str, ...]
    configs: tuple[SimConfig, ...]
    point_keys: tuple[str, ...]
    seeds: tuple[int, ...]

    @property
    def rows(self) -> int:
        return len(self.configs) * len(self.seeds)


def check_scheduler_address(address: str) -> str:
    """``address`` if it looks like a Dask scheduler address (``tcp://host:port``)."""
    if not _ADDRESS.match(address):
        raise ConfigError(
            f"scheduler: {address!r} is not a scheduler address like tcp://127.0.0.1:8786"
        )
    return address


def probe_scheduler(address: str, timeout_s: float = 2.0) -> None:
    """Fail fast, before anything is written, when nothing listens at a TCP scheduler
    address (a refused or timed-out connection); other protocols are left to Dask."""
    import socket

    m = re.match(r"^(?:tcp://)?\[?([^\s\]/]+?)\]?:(\d{1,5})$", address)
    if m is None:
        return
    host, port = m.group(1), int(m.group(2))
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError as exc:
        raise SweepError(
            f"scheduler: nothing answers at {address} ({exc.strerror or type(exc).__name__}); "
            "start the scheduler or leave --scheduler out for a local cluster"
        ) from None


def parts_dir(out: str | Path) -> Path:
    """The folder of part files of the sweep whose combined table is ``out``."""
    out = Path(out)
    return out.with_name(out.name + ".parts")


def _world(cfg: SimConfig) -> str:
    return cfg.model_dump_json(include={"cycles", "cycle_s", "arena", "mobility"})


def plan_tasks(
    points: Sequence[Point],
    done: set[tuple[str, int]] | None = None,
    *,
    seed_block: int = 10,
    max_configs: int = 256,
) -> list[Task]:
    """Tasks covering every ``(point, seed)`` not in ``done``.

    Settings sharing a world and the same missing seeds are batched together, at most
    ``max_configs`` per task; seeds go in blocks of ``seed_block``.
    """
    if seed_block < 1 or max_configs < 1:
        raise ConfigError("seed_block and max_configs must be >= 1")
    done = done or set()
    groups: dict[tuple[str, tuple[int, ...]], list[Point]] = {}
    for p in points:
        missing = tuple(s for s in p.seeds if (p.key, s) not in done)
        if missing:
            groups.setdefault((_world(p.config), missing), []).append(p)
    tasks = []
    for (_, seeds), members in groups.items():
        for c0 in range(0, len(members), max_configs):
            chunk = members[c0 : c0 + max_configs]
            for s0 in range(0, len(seeds), seed_block):
                block = seeds[s0 : s0 + seed_block]
                blob = ",".join(p.key for p in chunk) + "|" + ",".join(map(str, block))
                tasks.append(
                    Task(
                        key=hashlib.sha256(blob.encode()).hexdigest()[:20],
                        presets=tuple(p.preset for p in chunk),
                        configs=tuple(p.config for p in chunk),
                        point_keys=tuple(p.key for p in chunk),
                        seeds=block,
                    )
                )
    return tasks


def run_task(task: Task) -> pd.DataFrame:
    """Compute one task (in a worker): its rows, parameters and seed in columns."""
    res = simulate(list(task.configs), seeds=list(task.seeds))
    runs = res.runs
    params = pd.DataFrame(
        [
            {"point_key": k, **flatten(p, c)}
            for k, p, c in zip(task.point_keys, task.presets, task.configs, strict=True)
        ]
    )
    rows = params.iloc[runs["config"].to_numpy()].reset_index(drop=True)
    rows["seed"] = runs["seed"].to_numpy()
    for col in KPI_OUTPUTS:
        rows[col] = runs[col].to_numpy()
    return rows


def prepare_tasks(tasks: Sequence[Task]) -> None:
    """Compile here, once, every entry point the tasks call
    (``hotcold.sim.engine.prepare_batches``, which calls each once whatever the number of
    tasks that need it), before they go to worker processes, which then load the cached
    code instead of each compiling it."""
    from hotcold.sim.engine import prepare_batches

    prepare_batches((t.configs, t.seeds) for t in tasks)


def _write_atomic(df: pd.DataFrame, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    if path.suffix == ".csv":
        df.to_csv(tmp, index=False)
    else:
        df.to_parquet(tmp, index=False)
    os.replace(tmp, path)


def read_parts(folder: Path) -> pd.DataFrame | None:
    """Every finished part under ``folder`` (temporary files are ignored), or None."""
    if not folder.is_dir():
        return None
    frames = [pd.read_parquet(p) for p in sorted(folder.glob("part-*.parquet"))]
    if not frames:
        return None
    table = pd.concat(frames, ignore_index=True)
    # a follower's option is a column of its rows only: a part without that follower lacks
    # the column (NaN after concat) where another has None; one empty value whatever the split
    # (text columns: object, and pandas 3's str, which select_dtypes("object") stops taking)
    text = [
        c
        for c, dt in table.dtypes.items()
        if pd.api.types.is_object_dtype(dt) or isinstance(dt, pd.StringDtype)
    ]
    for col in text:
        table[col] = table[col].where(table[col].notna(), None)
    return table


def _forget_clusters(everything: bool = False) -> None:
    """A local cluster whose start or close was interrupted (Ctrl-C) cannot be closed
    cleanly; take it (or, with ``everything``, every cluster) out of distributed's list of
    clusters to close at exit, which would wait and fail with a traceback on it. Its worker
    processes are daemons and end with this process."""
    try:
        from distributed.deploy.spec import SpecCluster

        instances = SpecCluster._instances  # a WeakSet of every SpecCluster
    except (ImportError, AttributeError):  # pragma: no cover - other distributed versions
        return
    for cluster in list(instances):
        status = getattr(getattr(cluster, "status", None), "name", "")
        if everything or status in ("init", "created"):
            instances.discard(cluster)


@contextmanager
def _client(scheduler: str | None, workers: int) -> Iterator[Any]:
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
        except (OSError, TimeoutError) as exc:
            raise SweepError(
                f"scheduler: cannot reach the Dask scheduler at {scheduler} "
                f"within {SCHEDULER_TIMEOUT} ({type(exc).__name__})"
            ) from None
        try:
            yield client
        finally:
            client.close()
        return
    # The worker processes are started with SIGINT ignored (a disposition they inherit, and
    # with which Python installs no KeyboardInterrupt handler): Ctrl-C in a terminal reaches
    # the whole process group, and only this process should answer it; the workers end when
    # the cluster closes. (A Ctrl-C in the second or two of the start-up itself is lost.)
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            # the scheduler serves its health routes over HTTP even without a dashboard, by
            # default on port 8787, and warns in four lines when another cluster holds it: a
            # free loopback port instead (the dashboard is not used)
            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
            silence_logs=40,
        )
    except BaseException:
        _forget_clusters(everything=True)
        raise
    finally:
        signal.signal(signal.SIGINT, previous)
    client = Client(cluster)
    try:
        yield client
    except BaseException:  # Ctrl-C or a failure: do not wait long for the workers
        for closing in (client, cluster):
            with contextlib.suppress(Exception):  # the workers end with this process anyway
                closing.close(timeout=0.5)
        _forget_clusters(everything=True)
        raise
    # every result is stored by now: a worker slow to shut down on a loaded machine must not
    # fail the command (the workers end with this process anyway)
    try:
        client.close(timeout=5)
        cluster.close(timeout=5)
    except TimeoutError:
        _forget_clusters(everything=True)


def run_sweep(
    grids: Grid | Iterable[Grid] | Sequence[Point],
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int = 2,
    seed_block: int = 10,
    max_configs: int = 256,
    progress: bool = True,
    description: str = "sweep",
    crash_after: int | None = None,
    on_task: Callable[[Task], None] | None = None,
) -> pd.DataFrame:
    """Run (or resume) a sweep and return its combined table, also saved to ``out``; its
    ``attrs`` say how many runs were computed now (``runs_computed``) and how many were
    found done by an earlier invocation (``runs_reused``).

    ``scheduler``: address of an existing Dask scheduler; otherwise a local cluster of
    ``workers`` processes (one thread each) on 127.0.0.1, or, with ``workers=0``, the tasks
    run in this process (no Dask). ``crash_after``: testing aid that kills this process
    (SIGKILL, no clean-up) after that many parts were written.
    """
    if isinstance(grids, Grid):
        points = grids.points()
    else:
        items = list(grids)
        points = expand(items) if items and isinstance(items[0], Grid) else items
    if not points:
        raise SweepError("the sweep has no settings")
    if scheduler is not None:
        probe_scheduler(check_scheduler_address(scheduler))
    out = Path(out)
    from hotcold.experiments.lock import output_lock

    with output_lock(out, "sweep table"):  # a second run on ``out`` stops here, in one line
        return _run_locked(
            points,
            out,
            scheduler,
            workers,
            seed_block,
            max_configs,
            progress,
            description,
            crash_after,
            on_task,
        )


def _run_locked(
    points: Sequence[Point],
    out: Path,
    scheduler: str | None,
    workers: int,
    seed_block: int,
    max_configs: int,
    progress: bool,
    description: str,
    crash_after: int | None,
    on_task: Callable[[Task], None] | None,
) -> pd.DataFrame:
    folder = parts_dir(out)
    folder.mkdir(parents=True, exist_ok=True)
    for stale in folder.glob(".*.tmp"):
        stale.unlink(missing_ok=True)
    existing = read_parts(folder)
    done: set[tuple[str, int]] = set()
    if existing is not None:
        done = set(zip(existing["point_key"], existing["seed"].astype(int), strict=True))
    tasks = plan_tasks(points, done, seed_block=seed_block, max_configs=max_configs)
    total = sum(len(p.seeds) for p in points)
    written = 0

    def store(task: Task, rows: pd.DataFrame) -> None:
        nonlocal written
        _write_atomic(rows, folder / f"part-{task.key}.parquet")
        written += 1
        if on_task is not None:
            on_task(task)
        if crash_after is not None and written >= crash_after:
            os.kill(os.getpid(), signal.SIGKILL)

    initial = total - sum(t.rows for t in tasks)
    bar = None
    try:
        prepare_tasks(tasks)
        bar = _progress(progress, total, initial, description)
        if tasks and workers == 0 and scheduler is None:
            for task in tasks:
                store(task, run_task(task))
                bar.update(task.rows)
        elif tasks:
            from distributed import as_completed

            with _client(scheduler, workers) as client:
                futures = {
                    client.submit(run_task, t, key=f"hotcold-{t.key}", pure=False): t for t in tasks
                }
                for fut in as_completed(futures):
                    task = futures[fut]
                    store(task, fut.result())
                    bar.update(task.rows)
                    fut.release()
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        saved = initial + sum(t.rows for t in tasks if (folder / f"part-{t.key}.parquet").exists())
        if saved == 0:  # nothing to resume from: leave no empty folder behind
            for stale in folder.glob(".*.tmp"):
                stale.unlink(missing_ok=True)
            with contextlib.suppress(OSError):  # not empty: someone else's files
                folder.rmdir()
            raise Interrupted(
                f"no run of {total:,} was finished, nothing was saved; run the same command "
                "again to start over"
            ) from None
        raise Interrupted(
            f"{saved:,} of {total:,} runs are saved in {folder}; run the same command again "
            "to resume"
        ) from None
    finally:
        if bar is not None:
            bar.close()
    table = _combine(points, folder, out)
    table.attrs["runs_reused"] = initial  # found in the parts of an earlier invocation
    table.attrs["runs_computed"] = total - initial
    return table


def _progress(enabled: bool, total: int, initial: int, desc: str) -> Any:
    from tqdm.auto import tqdm

    return tqdm(
        total=total,
        initial=initial,
        desc=desc,
        unit="run",
        disable=not enabled,
        dynamic_ncols=True,
    )


def _combine(points: Sequence[Point], folder: Path, out: Path) -> pd.DataFrame:
    table = read_parts(folder)
    if table is None:
        raise SweepError(f"{folder}: no results")
    order = {p.key: i for i, p in enumerate(points)}
    wanted = {(p.key, s) for p in points for s in p.seeds}
    keys = list(zip(table["point_key"], table["seed"].astype(int), strict=True))
    table = table[[k in wanted for k in keys]]
    if table.duplicated(["point_key", "seed"]).any():
        raise SweepError(f"{folder}: duplicated rows")
    if len(table) != len(wanted):
        raise SweepError(f"{folder}: {len(wanted) - len(table)} rows missing")
    table = (
        table.assign(_order=table["point_key"].map(order))
        .sort_values(["_order", "seed"], kind="stable")
        .drop(columns="_order")
        .reset_index(drop=True)
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    _write_atomic(table, out)
    return table
