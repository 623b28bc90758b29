"""Training the optimised follower on the engine: CMA-ES over common random numbers.

The follower (``hotcold.policies.optimised``) has six options; the optimiser searches the
unit cube ``[0, 1]⁶`` (:func:`decode` maps a point to options, :func:`encode` back) with
CMA-ES (the ``cma`` package, the ``learn`` extra). A candidate's fitness is its average
distance [m] over every training condition and seed, each condition weighted equally: one
``hotcold.sim.simulate`` call runs the whole population (every candidate × condition × seed)
in one batch, and since every run of a seed sees the same target path and fading whatever
its follower's options (the engine's common random numbers), candidates are compared on
identical conditions and the ranking is not blurred by luck of the draw.

Training and held-out evaluation use disjoint seeds (``TRAIN_SEEDS`` and ``HELD_OUT_SEEDS``)
and the held-out evaluation adds conditions that training never saw
(``HELD_OUT_CONDITIONS``).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hotcold.errors import ConfigError
from hotcold.policies.optimised import HOTCOLD_LIKE, OPTION_NAMES
from hotcold.sim.config import SimConfig
from hotcold.sim.engine import simulate

__all__ = [
    "HELD_OUT_CONDITIONS",
    "HELD_OUT_SEEDS",
    "TRAIN_CONDITIONS",
    "TRAIN_SEEDS",
    "Training",
    "decode",
    "encode",
    "evaluate",
    "held_out_comparison",
    "response_figure",
    "train",
    "turn_response",
]

#: the options' ranges searched (decode maps [0, 1] onto them; the window is rounded)
RANGES = {
    "window": (1.0, 12.0),
    "turn_cold_deg": (-180.0, 180.0),
    "turn_hot_deg": (-90.0, 90.0),
    "threshold_db": (-6.0, 6.0),
    "softness_db": (0.05, 5.0),
    "halt_margin_db": (-10.0, 10.0),
}
#: training: the paper's preset over σ and two robot speeds (as overrides of it)
TRAIN_CONDITIONS: tuple[dict[str, Any], ...] = tuple(
    {"radio": {"sigma_db": s}, "robot": {"speed_kmh": v}}
    for s in (0.0, 2.0, 4.0, 6.0)
    for v in (7.2, 14.4)
)
TRAIN_SEEDS = range(1, 41)
#: held out: other seeds, and conditions training never saw
HELD_OUT_SEEDS = range(100_001, 100_101)
HELD_OUT_CONDITIONS: tuple[dict[str, Any], ...] = (
    *TRAIN_CONDITIONS,
    {"radio": {"sigma_db": 3.0}, "robot": {"speed_kmh": 3.6}},
    {"radio": {"sigma_db": 3.0}, "robot": {"speed_kmh": 18.0}},
    {"radio": {"sigma_db": 5.0}, "robot": {"speed_kmh": 10.0}},
    {"radio": {"model": "reference", "sigma_db": 3.0}},
)


def decode(x: Sequence[float]) -> dict[str, float]:
    """The options at point ``x`` of the unit cube (clipped into it)."""
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    if x.shape != (len(OPTION_NAMES),):
        raise ConfigError(f"x: expected {len(OPTION_NAMES)} coordinates, got {x.shape}")
    out: dict[str, float] = {}
    for v, name in zip(x, OPTION_NAMES, strict=True):
        lo, hi = RANGES[name]
        out[name] = lo + float(v) * (hi - lo)
    out["window"] = int(round(out["window"]))
    return out


def encode(options: dict[str, float]) -> np.ndarray:
    """The point of the unit cube whose options are ``options`` (the inverse of
    :func:`decode` up to the window's rounding)."""
    x = []
    for name in OPTION_NAMES:
        lo, hi = RANGES[name]
        x.append((float(options[name]) - lo) / (hi - lo))
    return np.clip(np.array(x), 0.0, 1.0)


@dataclass(frozen=True)
class Training:
    """What a candidate is scored on: ``conditions`` (overrides of the ``preset``), each run
    for ``cycles`` cycles on every seed of ``seeds``."""

    seeds: Sequence[int] = TRAIN_SEEDS
    cycles: int = 2000
    conditions: tuple[dict[str, Any], ...] = TRAIN_CONDITIONS
    preset: str = "paper"

    def base(self, condition: dict[str, Any]) -> SimConfig:
        return SimConfig.preset(self.preset, cycles=self.cycles, **condition)

    def configs(self, options: dict[str, float]) -> list[SimConfig]:
        """The candidate's configuration in every condition."""
        policy = {"name": "optimised", **options}
        return [self.base(c).with_(policy=policy) for c in self.conditions]

    @staticmethod
    def x0() -> np.ndarray:
        """Where the search starts: Hot-Cold's paper values in the follower's form."""
        return encode(HOTCOLD_LIKE)


def evaluate(training: Training, population: Sequence[Sequence[float]]) -> np.ndarray:
    """Each candidate's fitness: its average distance [m], averaged over the conditions
    (each the mean over the seeds). One engine batch for the whole population."""
    configs: list[SimConfig] = []
    for x in population:
        configs.extend(training.configs(decode(x)))
    result = simulate(configs, training.seeds)
    per_config = _mean_by_config(result.columns, len(configs))
    return per_config.reshape(len(population), len(training.conditions)).mean(axis=1)


def _mean_by_config(columns: dict[str, np.ndarray], n: int) -> np.ndarray:
    sums = np.bincount(columns["config"], weights=columns["avg_distance_m"], minlength=n)
    counts = np.bincount(columns["config"], minlength=n)
    return sums / counts


@dataclass
class TrainingResult:
    """The best candidate found and the course of the search."""

    options: dict[str, float]
    fitness: float
    start_fitness: float
    history: list[dict[str, float]] = field(default_factory=list)
    seconds: float = 0.0


def train(
    training: Training,
    *,
    generations: int = 25,
    popsize: int = 16,
    sigma0: float = 0.2,
    seed: int = 1,
    progress: Callable[[int, float, float], None] | None = None,
) -> TrainingResult:
    """CMA-ES from :meth:`Training.x0` for ``generations`` generations of ``popsize``
    candidates (``seed``: CMA-ES's own sampling; the engine's seeds are the training's).
    Deterministic: the same arguments give the same result."""
    import cma

    for name, v in (("generations", generations), ("popsize", popsize)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ConfigError(f"{name}: expected an integer >= 1, got {v!r}")
    if popsize < 2:
        raise ConfigError(f"popsize: CMA-ES needs at least 2 candidates, got {popsize}")
    if not (isinstance(sigma0, (int, float)) and 0 < sigma0 <= 1):
        raise ConfigError(f"sigma0: expected a step size in (0, 1], got {sigma0!r}")
    t0 = time.perf_counter()
    x0 = training.x0()
    start = float(evaluate(training, [x0])[0])
    es = cma.CMAEvolutionStrategy(
        x0,
        sigma0,
        {"bounds": [0.0, 1.0], "popsize": popsize, "seed": seed, "verbose": -9},
    )
    best_x, best_f = x0, start
    history = []
    for g in range(generations):
        xs = es.ask()
        fs = evaluate(training, xs)
        es.tell(xs, fs.tolist())
        i = int(np.argmin(fs))
        if fs[i] < best_f:
            best_x, best_f = np.asarray(xs[i]), float(fs[i])
        history.append({"generation": g + 1, "best": best_f, "mean": float(fs.mean())})
        if progress is not None:
            progress(g + 1, best_f, float(fs.mean()))
    return TrainingResult(
        options=decode(best_x),
        fitness=best_f,
        start_fitness=start,
        history=history,
        seconds=time.perf_counter() - t0,
    )


def held_out_comparison(
    options: dict[str, float],
    *,
    seeds: Sequence[int] = HELD_OUT_SEEDS,
    conditions: Sequence[dict[str, Any]] = HELD_OUT_CONDITIONS,
    cycles: int = 2000,
    preset: str = "paper",
    others: dict[str, dict[str, Any]] | None = None,
) -> list[dict[str, Any]]:
    """Per condition: the optimised follower's mean average distance against each of
    ``others`` (default: Hot-Cold with the paper's values) on ``seeds``, with the paired
    95 % interval of the difference (optimised minus other; negative: the optimised
    follower is closer)."""
    from scipy import stats

    if others is None:
        others = {"hotcold": {"name": "hotcold"}}
    training = Training(seeds=seeds, cycles=cycles, conditions=tuple(conditions), preset=preset)
    rows = []
    names = ["optimised", *others]
    policies = [{"name": "optimised", **options}, *others.values()]
    configs = [training.base(c).with_(policy=p) for c in conditions for p in policies]
    result = simulate(configs, seeds)
    dist = result.columns["avg_distance_m"].reshape(len(configs), len(list(seeds)))
    k = len(policies)
    for i, cond in enumerate(conditions):
        mine = dist[i * k]
        row: dict[str, Any] = {"condition": json.dumps(cond, sort_keys=True)}
        row["optimised_m"] = float(mine.mean())
        for j, name in enumerate(names[1:], start=1):
            other = dist[i * k + j]
            diff = mine - other
            half = stats.t.ppf(0.975, diff.size - 1) * diff.std(ddof=1) / math.sqrt(diff.size)
            row[f"{name}_m"] = float(other.mean())
            row[f"minus_{name}_m"] = float(diff.mean())
            row[f"minus_{name}_ci95_m"] = float(half)
        rows.append(row)
    return rows


def turn_response(options: dict[str, float], delta_db: np.ndarray) -> np.ndarray:
    """The optimised follower's turn [°] after a window pair whose mean changed by
    ``delta_db`` (``hotcold.policies.optimised``)."""
    z = np.clip(
        (np.asarray(delta_db, dtype=float) - options["threshold_db"]) / options["softness_db"],
        -700,
        700,
    )
    cold = 1.0 / (1.0 + np.exp(z))
    return cold * options["turn_cold_deg"] + (1.0 - cold) * options["turn_hot_deg"]


def response_figure(options: dict[str, float], path, *, phi_deg: float = 137.0):
    """A figure of what the follower learned: its turn against the change of the window
    mean, beside Hot-Cold's (φ when the mean fell, else none). Writes ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    delta = np.linspace(-8.0, 8.0, 801)
    fig, ax = plt.subplots(figsize=(6.4, 3.8), dpi=120)
    ax.plot(delta, turn_response(options, delta), color="tab:brown", lw=2,
            label=f"optimised (window {options['window']})")  # fmt: skip
    ax.step(delta, np.where(delta < 0, phi_deg, 0.0), where="post", color="tab:blue", ls="--",
            label=f"Hot-Cold (SWS 4, φ {phi_deg:g}°)")  # fmt: skip
    ax.axvline(options["threshold_db"], color="grey", lw=0.8, ls=":")
    ax.axhline(0.0, color="black", lw=0.5)
    ax.set_xlabel("change of the window mean, second window minus first [dB]")
    ax.set_ylabel("turn [°] (+: counter-clockwise)")
    ax.set_title("What the optimised follower learned: its turn after a window pair")
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
