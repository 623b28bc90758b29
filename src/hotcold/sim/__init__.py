"""The batch simulator: configuration, engine and results."""

from hotcold.sim.config import ArenaConfig, RobotConfig, SimConfig, load_config
from hotcold.sim.engine import KPI_COLUMNS, SimResult, run_streams, simulate

__all__ = [
    "KPI_COLUMNS",
    "ArenaConfig",
    "RobotConfig",
    "SimConfig",
    "SimResult",
    "load_config",
    "run_streams",
    "simulate",
]
