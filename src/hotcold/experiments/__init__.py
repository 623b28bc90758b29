"""Experiments: parameter sweeps on Dask, the paper's figures, claims and report."""

from hotcold.experiments.grid import Grid, Point, expand, flatten
from hotcold.experiments.sweep import SweepError, run_sweep

__all__ = ["Grid", "Point", "SweepError", "expand", "flatten", "run_sweep"]
