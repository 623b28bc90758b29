"""What ``hotcold testbed`` writes: the paper's distance figures, trajectories on the hall's
floor plan, a statistics figure, every sample as CSV and a JSON summary.

Files in the output folder:

``distance_s{n}.png``       robot–target distance against time, one line per iteration,
                            panel (a) normal and (b) elevated noise (the paper's figures for
                            scenario n); scenario 2 adds the target's distance from the
                            robot's start (dashed), as the paper does
``trajectory_s{n}.png``     the same iterations on the hall's floor plan (origin top left)
``reach_statistics.png``    time to reach over the statistics' iterations, per scenario and
                            noise level (box: quartiles; the bar above: fraction reaching)
``samples.csv``             one row per scenario, noise level, iteration and cycle
``summary.json``            the ``--json`` object
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from hotcold.testbed.runner import ScenarioRun
from hotcold.testbed.scenarios import HALL_HEIGHT_M, HALL_WIDTH_M, scenario

__all__ = ["summary", "write_outputs"]

#: the times to reach the paper reports (section 5.2.3) [s]: scenario 1, normal noise, three
#: iterations at about 20 s and one at about 37 s; scenario 2, about 2 s after the target's
#: arrival at 28 s, one iteration sixteen seconds later
PAPER_REACH_S = {(1, "normal"): (20.0, 20.0, 20.0, 37.0), (2, "normal"): (30.0, 30.0, 30.0, 46.0)}

_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2")


def summary(runs: list[ScenarioRun], provenance: dict[str, Any] | None = None) -> dict:
    """The JSON summary of a set of scenario runs."""
    out: dict[str, Any] = {"runs": [r.to_json() for r in runs]}
    if provenance is not None:
        out["provenance"] = provenance
    return out


def write_outputs(runs: list[ScenarioRun], out: Path, summary_obj: dict) -> list[Path]:
    """Write every output of ``runs`` into ``out``; return the paths written.

    All or nothing: the files are written into a staging folder inside ``out`` and moved
    into ``out`` together once every one is complete, so that an interruption (Ctrl-C,
    SIGTERM) leaves the folder as it was (an ``out`` this call created is removed again)."""
    import os
    import shutil
    import tempfile

    import matplotlib

    matplotlib.use("Agg")
    import pandas as pd

    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".testbed-", suffix=".partial", dir=out))
    try:
        staged = []
        csv = staging / "samples.csv"
        pd.concat([r.samples for r in runs], ignore_index=True).to_csv(csv, index=False)
        staged.append(csv)
        js = staging / "summary.json"
        js.write_text(json.dumps(summary_obj, indent=2, allow_nan=False) + "\n")
        staged.append(js)
        for number in sorted({r.scenario for r in runs}):
            mine = [r for r in runs if r.scenario == number]
            staged.append(_distance_figure(mine, staging / f"distance_s{number}.png"))
            staged.append(_trajectory_figure(mine, staging / f"trajectory_s{number}.png"))
        if any(r.statistics for r in runs):
            staged.append(_statistics_figure(runs, staging / "reach_statistics.png"))
        written = []
        for path in staged:
            os.replace(path, out / path.name)
            written.append(out / path.name)
        return written
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        if created:
            shutil.rmtree(out, ignore_errors=True)
        raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _target_path(run: ScenarioRun) -> np.ndarray:
    s = run.samples
    first = s[s["iteration"] == 1]
    return first[["t_s", "target_x", "target_y"]].to_numpy()


def _distance_figure(runs: list[ScenarioRun], path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(runs), figsize=(6.2 * len(runs), 4.2), squeeze=False)
    top = max(float(r.samples["distance_m"].max()) for r in runs) * 1.05
    for k, (ax, run) in enumerate(zip(axes[0], runs, strict=True)):
        halt = run.config.policy.halt_distance_m
        for i, it in enumerate(run.iterations):
            s = run.samples[run.samples["iteration"] == it["iteration"]]
            reach = it["time_to_reach_s"]
            label = f"iteration {it['iteration']} (seed {it['seed']}): " + (
                f"reached at {reach:.1f} s" if reach is not None else "not reached"
            )
            ax.plot(s["t_s"], s["distance_m"], color=_COLORS[i % len(_COLORS)], lw=1.4, label=label)
        if run.scenario == 2:
            tp = _target_path(run)
            rx, ry = run.config.robot.start
            ax.plot(
                tp[:, 0],
                np.hypot(tp[:, 1] - rx, tp[:, 2] - ry),
                "k--",
                lw=1.2,
                label="target's distance from the robot's start",
            )
        ax.axhline(halt, color="0.4", ls=":", lw=1.0, label=f"halt distance {halt:g} m")
        for point in run.config.mobility.script[1:]:
            ax.axvline(point.t_s, color="0.85", lw=0.8, zorder=0)
        ax.set_xlim(0, run.config.cycles * run.config.cycle_s)
        ax.set_ylim(0, top)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("robot–target distance [m]")
        ax.set_title(f"({'ab'[k] if k < 2 else k}) {run.noise} noise")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7.5, loc="upper right")
    sc = scenario(runs[0].scenario)
    fig.suptitle(
        f"Scenario {sc.number} ({sc.name}): distance between target and robot (Hot-Cold, "
        f"SWS 4, φ 137°); grey verticals: target waypoint times",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def _trajectory_figure(runs: list[ScenarioRun], path: Path) -> Path:
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    fig, axes = plt.subplots(1, len(runs), figsize=(5.4 * len(runs), 5.6), squeeze=False)
    for k, (ax, run) in enumerate(zip(axes[0], runs, strict=True)):
        ax.add_patch(Rectangle((0, 0), HALL_WIDTH_M, HALL_HEIGHT_M, fill=False, lw=2.0, color="k"))
        for i, it in enumerate(run.iterations):
            s = run.samples[run.samples["iteration"] == it["iteration"]]
            ax.plot(
                s["robot_x"],
                s["robot_y"],
                color=_COLORS[i % len(_COLORS)],
                lw=1.1,
                label=f"robot, iteration {it['iteration']}",
            )
            ax.plot(
                s["robot_x"].iloc[-1],
                s["robot_y"].iloc[-1],
                "o",
                ms=4,
                color=_COLORS[i % len(_COLORS)],
            )
        tp = _target_path(run)
        ax.plot(tp[:, 1], tp[:, 2], "k--", lw=1.6, label="target")
        ax.plot(tp[-1, 1], tp[-1, 2], "ks", ms=6)
        sx, sy = run.config.robot.start
        h = np.radians(run.config.robot.start_heading_deg)
        ax.annotate(
            "",
            xy=(sx + 3 * np.cos(h), sy + 3 * np.sin(h)),
            xytext=(sx, sy),
            arrowprops={"arrowstyle": "->", "lw": 1.6},
        )
        ax.plot(sx, sy, "k^", ms=7, label="robot start, heading")
        itf = run.config.radio.interference
        if itf.enabled:
            xs = [p.x for p in itf.interferers]
            ys = [p.y for p in itf.interferers]
            ax.plot(xs, ys, "*", color="#ff7f0e", ms=14, mec="k", label="Wi-Fi interferers")
        xs = np.concatenate([run.samples["robot_x"], [0, HALL_WIDTH_M]])
        ys = np.concatenate([run.samples["robot_y"], [0, HALL_HEIGHT_M]])
        pad = 2.0
        ax.set_xlim(min(xs.min(), 0) - pad, max(xs.max(), HALL_WIDTH_M) + pad)
        ax.set_ylim(max(ys.max(), HALL_HEIGHT_M) + pad, min(ys.min(), 0) - pad)  # y down
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m] (origin: the hall's top-left corner)")
        ax.set_title(f"({'ab'[k] if k < 2 else k}) {run.noise} noise")
        ax.grid(alpha=0.25)
        ax.legend(fontsize=7, loc="best")
    sc = scenario(runs[0].scenario)
    fig.suptitle(f"Scenario {sc.number} ({sc.name}) in the 35 m × 40 m hall", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def _statistics_figure(runs: list[ScenarioRun], path: Path) -> Path:
    import matplotlib.pyplot as plt

    withstats = [r for r in runs if r.statistics]
    fig, ax = plt.subplots(figsize=(1.4 * len(withstats) + 3, 4.4))
    labels = []
    for i, r in enumerate(withstats):
        st = r.statistics
        q = st["time_to_reach_s"]
        color = "#1f77b4" if r.noise == "normal" else "#d62728"
        if q["median"] is not None:
            ax.add_patch(
                plt.Rectangle((i - 0.3, q["q25"]), 0.6, q["q75"] - q["q25"], fc=color, alpha=0.35)
            )
            ax.plot([i - 0.3, i + 0.3], [q["median"], q["median"]], color=color, lw=2.2)
        ax.text(
            i, 61.5, f"{100 * st['fraction_reached']:.0f} %", ha="center", va="bottom", fontsize=9
        )
        paper = PAPER_REACH_S.get((r.scenario, r.noise))
        if paper is not None:
            first = not ax.get_legend_handles_labels()[0]
            label = "the paper's four iterations (its testbed)" if first else None
            ax.plot([i + 0.38] * len(paper), paper, "kx", ms=6, label=label)
        labels.append(f"S{r.scenario}\n{r.noise}")
    ax.set_xticks(range(len(withstats)), labels)
    ax.set_xlim(-0.6, len(withstats) - 0.4)
    ax.set_ylim(0, 66)
    ax.set_ylabel("time to reach the halt distance [s]")
    n = withstats[0].statistics["iterations"]
    ax.set_title(
        f"Time to reach over {n:,} seeded iterations (box: quartiles, line: median, "
        f"of those reaching);\nabove: fraction reaching within the 60 s iteration",
        fontsize=9,
    )
    ax.grid(axis="y", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
