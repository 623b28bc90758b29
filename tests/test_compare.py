"""hotcold compare (hotcold.experiments.compare): a small run end to end, its paired
intervals against a plain computation, Hot-Cold's best SWS, resuming, and the command line."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from hotcold.cli import run as cli_run
from hotcold.experiments.compare import (
    FOLLOWERS,
    HOTCOLD_ADAPTIVE,
    HOTCOLD_BEST,
    HOTCOLD_TUNED,
    MODELS,
    NONSTATIONARY,
    SCENARIOS,
    SIGMAS,
    SPEEDS,
    compare,
    tuned_entries,
)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    res = compare(out, seeds=3, cycles=150, particles=50, workers=0, progress=False, command=None)
    return out, res


def test_writes_the_report_figures_and_tables(small) -> None:
    out, res = small
    for name in (
        "compare.md",
        "compare.html",
        "compare-summary.csv",
        "compare-paired.csv",
        "compare-costs.csv",
        "compare.parquet",
    ):
        assert (out / name).stat().st_size > 0, name
    assert len(res.pngs) == 4 and all(
        p.exists() and p.with_suffix(".pdf").exists() for p in res.pngs
    )
    stationary = {HOTCOLD_BEST, HOTCOLD_TUNED, HOTCOLD_ADAPTIVE, *FOLLOWERS}
    for (_preset, axis), g in res.summary.groupby(["preset", "axis"]):
        if axis == "fading":  # no tuned entry for a σ that changes, nor for the hall
            assert set(g["follower"]) == stationary - {HOTCOLD_TUNED}
            assert len(g["x"].unique()) == len(SCENARIOS) == len(NONSTATIONARY) + 1
        else:
            assert set(g["follower"]) == stationary
            assert sorted(g["x"].unique()) == sorted(SIGMAS if axis == "sigma_db" else SPEEDS)
        assert (g["seeds"] == 3).all()
    assert set(res.summary["preset"]) == set(MODELS)
    cells = len(SIGMAS) + len(SPEEDS)
    assert len(res.paired) == len(MODELS) * (
        cells * (len(FOLLOWERS) + 2) + len(SCENARIOS) * (len(FOLLOWERS) + 1)
    )
    md = (out / "compare.md").read_text()
    assert "Hot-Cold's best fixed SWS" in md and "What a decision costs" in md
    assert set(res.costs["follower"]) == {"Hot-Cold (SWS 4)", HOTCOLD_ADAPTIVE, *FOLLOWERS}
    pf = res.costs.set_index("follower").loc["particle filter"]
    assert pf["buffer_bytes"] == 8 * 10 * 50  # 10 floats a particle


def test_best_sws_and_paired_intervals_match_a_plain_computation(small) -> None:
    out, res = small
    table = pd.read_parquet(out / "compare.parquet")
    for preset in MODELS:
        hc = table[
            (table["preset"] == preset)
            & (table["policy"] == "hotcold")
            & np.isclose(table["robot_speed_kmh"], 7.2)
        ]
        means = {k: g["avg_distance_m"].mean() for k, g in hc.groupby("sws")}
        assert res.best_sws[preset] == min(means, key=means.get)
    # one cell by hand: the gradient follower against Hot-Cold, paper's equation, σ = 4
    preset, k = "paper", res.best_sws["paper"]
    t = table[
        (table["preset"] == preset)
        & np.isclose(table["sigma_db"], 4.0)
        & np.isclose(table["robot_speed_kmh"], 7.2)
    ]
    a = t[t["policy"] == "gradient"].set_index("seed")["avg_distance_m"]
    b = t[(t["policy"] == "hotcold") & (t["sws"] == k)].set_index("seed")["avg_distance_m"]
    d = (a - b.loc[a.index]).to_numpy()
    half = stats.t.ppf(0.975, d.size - 1) * d.std(ddof=1) / math.sqrt(d.size)
    row = res.paired[
        (res.paired["preset"] == preset)
        & (res.paired["axis"] == "sigma_db")
        & np.isclose(res.paired["x"], 4.0)
        & (res.paired["follower"] == "gradient")
    ]
    assert row["avg_distance_m_diff"].item() == pytest.approx(d.mean())
    assert row["avg_distance_m_lo"].item() == pytest.approx(d.mean() - half)
    assert row["avg_distance_m_hi"].item() == pytest.approx(d.mean() + half)


def test_tuned_hotcold_runs_the_table_entry_of_each_condition(small) -> None:
    out, _ = small
    table = pd.read_parquet(out / "compare.parquet")
    entries = tuned_entries()
    assert table["seed"].min() == 1001  # apart from the seeds the table was tuned on
    for (s, v), (k, phi) in entries.items():
        if not (np.isclose(v, 7.2) or np.isclose(s, 2.0)):
            continue
        rows = table[
            (table["policy"] == "hotcold")
            & np.isclose(table["sigma_db"], s)
            & np.isclose(table["robot_speed_kmh"], v)
            & (table["sws"] == k)
            & np.isclose(table["phi_deg"], phi)
        ]
        assert len(rows) == 2 * 3, (s, v)  # both models, every seed


def test_common_random_numbers_the_static_control_does_not_depend_on_fading(small) -> None:
    out, _ = small
    table = pd.read_parquet(out / "compare.parquet")
    static = table[
        (table["policy"] == "static")
        & np.isclose(table["robot_speed_kmh"], 7.2)
        & (table["radio_sigma_schedule"] == "[]")
        & np.isclose(table["arena_width_m"], 100.0)  # the hall's arena: another target path
    ]
    assert len(static) > 0
    for _, g in static.groupby(["preset", "seed"]):
        assert g["avg_distance_m"].nunique() == 1  # the same target path at every σ


def test_a_second_run_reuses_every_run(small, tmp_path) -> None:
    out, res = small
    again = compare(
        out,
        seeds=3,
        cycles=150,
        particles=50,
        workers=0,
        progress=False,
        measure_costs=False,
        command=None,
    )
    assert again.rows == res.rows
    pd.testing.assert_frame_equal(again.summary, res.summary)


def test_command_line_rejects_quick_with_seeds_and_help_stays_light(tmp_path, capsys) -> None:
    assert cli_run(["compare", "--quick", "--seeds", "3", "--out", str(tmp_path)]) == 2
    assert "--seeds" in capsys.readouterr().err
    code = (
        "import sys; from hotcold.cli import app; from typer.testing import CliRunner; "
        "r = CliRunner().invoke(app, ['compare', '--help']); assert r.exit_code == 0; "
        "assert 'particle filter' in r.output; "
        "assert not {'numba', 'pandas', 'dask', 'matplotlib'} & set(sys.modules)"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
