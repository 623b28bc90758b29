"""The batch simulator: configuration, engine and results."""

from hotcold.sim.config import ArenaConfig, MetricsConfig, RobotConfig, SimConfig, load_config
from hotcold.sim.engine import KPI_COLUMNS, RUN_COLUMNS, SimResult, simulate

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
