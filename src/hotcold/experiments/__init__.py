"""Experiments: parameter sweeps on Dask, the paper's figures, claims and report.

The sweep's runner (Dask, pandas) is imported on first use of its names: the grid alone
(``hotcold.experiments.grid``, its axes read by the command line's help) loads neither."""

from typing import Any

from hotcold.experiments.grid import Grid, Point, expand, flatten

__all__ = ["Grid", "Point", "SweepError", "expand", "flatten", "run_sweep"]


def __getattr__(name: str) -> Any:
    if name in ("SweepError", "run_sweep"):
        from hotcold.experiments import sweep

        return getattr(sweep, name)
    raise AttributeError(f"module 'hotcold.experiments' has no attribute {name!r}")
