"""The batch simulator: configuration, engine and results.

The engine (numba) is imported on first use of its names, so that reading the configuration
(``hotcold.sim.config``: the command line's help reads its fields) loads no compiler."""

from typing import Any

from hotcold.sim.config import ArenaConfig, MetricsConfig, RobotConfig, SimConfig, load_config

__all__ = [
    "KPI_COLUMNS",
    "RUN_COLUMNS",
    "ArenaConfig",
    "MetricsConfig",
    "RobotConfig",
    "SimConfig",
    "SimResult",
    "load_config",
    "simulate",
]

_ENGINE = ("KPI_COLUMNS", "RUN_COLUMNS", "SimResult", "simulate")


def __getattr__(name: str) -> Any:
    if name in _ENGINE:
        from hotcold.sim import engine

        return getattr(engine, name)
    raise AttributeError(f"module 'hotcold.sim' has no attribute {name!r}")
