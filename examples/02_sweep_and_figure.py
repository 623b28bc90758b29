"""Example 2: a small sweep (sigma x SWS) to a resumable table, and a figure of it.

``run_sweep`` writes one row per run to a Parquet table and keeps finished parts beside it,
so a rerun (or a run killed half-way and started again) only computes what is missing. It
runs on a local Dask cluster of two worker processes; they import this script again, so the
work sits under ``if __name__ == "__main__":``.

Run: .venv/bin/python examples/02_sweep_and_figure.py   (writes sweep.parquet, sweep.png)
"""

from hotcold.experiments import Grid, run_sweep


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")  # files only, no window
    import matplotlib.pyplot as plt

    # Hot-Cold in the reference model (the grid's default preset), 20 seeds per setting
    grid = Grid(sws=[1, 4, 8], sigma_db=[0, 2, 4, 6], seeds=list(range(1, 21)))
    table = run_sweep(grid, "sweep.parquet", progress=False)
    mean = table.groupby(["sws", "sigma_db"])["avg_distance_m"].mean().unstack("sws")

    fig, ax = plt.subplots(figsize=(6, 4))
    for sws in mean.columns:
        ax.plot(mean.index, mean[sws], marker="o", label=f"SWS {sws}")
    ax.set_xlabel("shadowing σ [dB]")
    ax.set_ylabel("average robot-person distance [m]")
    ax.set_title("Hot-Cold, reference model, 20 seeds per point")
    ax.legend()
    fig.tight_layout()
    fig.savefig("sweep.png", dpi=120)
    print("average distance [m] by shadowing σ [dB] (rows) and SWS (columns):")
    print(mean.round(2).to_string())
    print(f"{len(table)} runs in sweep.parquet; figure: sweep.png")


if __name__ == "__main__":
    main()
