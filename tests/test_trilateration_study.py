"""The trilateration design-space study writes its figure, tables and report section."""

from __future__ import annotations

import pandas as pd

from hotcold.experiments import trilateration_study as ts


def test_study_writes_figure_tables_and_markdown(tmp_path) -> None:
    md = ts.run_study(tmp_path, seeds=[1, 2], cycles=60, models=["reference"])
    assert (tmp_path / "trilateration-scan.png").stat().st_size > 10_000
    scan = pd.read_csv(tmp_path / "trilateration-scan.csv")
    comp = pd.read_csv(tmp_path / "trilateration-sigma.csv")
    n_scan = len(ts.SCAN_WINDOWS) * len(ts.SCAN_LEGS) + len(ts.SCAN_SPACINGS) + 1 + 7
    n_scan += len(ts.SCAN_PROBE_DEG) + len(ts.SCAN_PROBE_STD)
    assert len(scan) == n_scan * len(ts.SCAN_SIGMAS)
    assert len(comp) == 6 * len(ts.COMPARE_SIGMAS)
    assert (scan.avg_distance_m > 0).all() and (scan.seeds == 2).all()
    for design in ("moving_lsq", "three_probe", "static_lls", "hotcold SWS 4"):
        assert design in md
    # every row of the σ table is in the markdown, in the tables' own format
    row = comp[(comp.design == "three_probe") & (comp.sigma_db == 6.0)].iloc[0]
    assert f"{row.avg_distance_m:.2f} ± {row.sem_m:.2f}" in md
