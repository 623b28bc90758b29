"""The numbers of the paper's section 4 (the analyses of φ), the paper's printed value beside ours.

:func:`analyses_rows` runs the analyses on the paper's own ranges (φ 121–143 for the
numerical and exhaustive ones) and returns one row per printed number: the geometric
interval, the numerical optimum and its mean rotations, the exhaustive optimum, its mean
steps and the number of walks, and Lemma 2's coefficients at 137° with the φ at which the
printed coefficients are attained. :func:`analyses_md` is the report's section.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["AnalysisRow", "analyses_md", "analyses_rows", "analyses_summary"]

#: the paper's printed numbers of section 4
PAPER_INTERVAL = (120.0, 144.0)
PAPER_NUMERICAL = (139, 16.78)
PAPER_EXHAUSTIVE = (135, 75.87639, 7_534_800)
ATTAINED_AT = "the printed coefficients are attained at φ = "


@dataclass(frozen=True)
class AnalysisRow:
    """One printed number: what it is, the paper's value, ours, and whether they agree."""

    analysis: str
    quantity: str
    paper: str
    ours: str
    agrees: bool
    note: str = ""


def _rounds_to(ours: float, printed: float) -> bool:
    """``ours`` rounded to the printed number of decimals equals ``printed``."""
    text = repr(printed)
    decimals = len(text.split(".")[1]) if "." in text else 0
    return round(ours, decimals) == round(printed, decimals)


def analyses_rows() -> list[AnalysisRow]:
    """Run the analyses on the paper's ranges; one row per number the paper prints."""
    from hotcold.analysis.convergence import PRINTED_137, printed_phi, thresholds_at
    from hotcold.analysis.exhaustive import run_exhaustive
    from hotcold.analysis.geometric import target_interval
    from hotcold.analysis.numerical import run_numerical

    rows = []
    lo, hi = target_interval()
    rows.append(
        AnalysisRow(
            "geometric (4.1)",
            "interval of φ reaching the target area in three steps",
            f"{PAPER_INTERVAL[0]:g}° < φ < {PAPER_INTERVAL[1]:g}°",
            f"{lo:.6f}° < φ < {hi:.6f}°",
            abs(lo - PAPER_INTERVAL[0]) < 1e-6 and abs(hi - PAPER_INTERVAL[1]) < 1e-6,
        )
    )
    num = run_numerical(121, 143)
    rows.append(
        AnalysisRow(
            "numerical (4.2), φ 121–143",
            "best φ, mean rotations (eq. 9)",
            f"{PAPER_NUMERICAL[0]}°, {PAPER_NUMERICAL[1]}",
            f"{num.best_phi}°, {num.best_mean:.4f}",
            num.best_phi == PAPER_NUMERICAL[0] and _rounds_to(num.best_mean, PAPER_NUMERICAL[1]),
        )
    )
    ex = run_exhaustive(121, 143)
    rows.append(
        AnalysisRow(
            "exhaustive (4.3), φ 121–143",
            "best φ, mean steps, walks",
            f"{PAPER_EXHAUSTIVE[0]}°, {PAPER_EXHAUSTIVE[1]}, {PAPER_EXHAUSTIVE[2]:,}",
            f"{ex.best_phi}°, {ex.best_mean:.6f}, {ex.runs:,}",
            ex.best_phi == PAPER_EXHAUSTIVE[0]
            and abs(ex.best_mean - PAPER_EXHAUSTIVE[1]) < 1e-4
            and ex.runs == PAPER_EXHAUSTIVE[2],
            "ours differs by "
            f"{abs(ex.best_mean - PAPER_EXHAUSTIVE[1]):.1e} steps (docs/analysis.md: the "
            "conventions of the walk)",
        )
    )
    thr = thresholds_at(137.0)
    at = printed_phi()
    for name, printed in PRINTED_137.items():
        a, b = thr.coef[name]
        where = [at[k] for k in (f"{name}.s", f"{name}.t") if k in at]
        rows.append(
            AnalysisRow(
                "convergence, Lemma 2",
                f"{name} = a·s + b·t at φ = 137°",
                f"{printed['s']:.4f}s {printed['t']:+.4f}t",
                f"{a:.4f}s {b:+.4f}t",
                _rounds_to(a, printed["s"]) and _rounds_to(b, printed["t"]),
                ATTAINED_AT + ", ".join(f"{w:.2f}°" for w in where) if where else "",
            )
        )
    rows.append(
        AnalysisRow(
            "convergence, Lemma 2",
            "the lemma's conclusion at φ = 137° (r1 < r2 and r1 < r3 for t > s/2)",
            "holds (proof)",
            "holds" if thr.lemma2_holds else "does not hold",
            thr.lemma2_holds,
            "with our coefficients",
        )
    )
    return rows


def analyses_summary(rows: list[AnalysisRow]) -> str:
    """One sentence for the report's opening."""
    bad = [f"{r.analysis}: {r.quantity}" for r in rows if not r.agrees]
    return (
        f"Of the {len(rows)} numbers of the paper's analyses of φ (section 4), "
        f"{len(rows) - len(bad)} agree with ours"
        + (f"; not: {'; '.join(bad)}" if bad else "")
        + " ([the analyses](#analyses))."
    )


def analyses_md(rows: list[AnalysisRow]) -> str:
    """The report's section on the analyses' numbers."""
    lines = [
        '<a id="analyses"></a>',
        "",
        "## The analyses of φ (section 4): the paper's numbers beside ours",
        "",
        "Each analysis run on the paper's own ranges (`hotcold analyze`; docs/analysis.md).",
        "",
        "| analysis | quantity | paper | ours | agrees | note |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.analysis} | {r.quantity} | {r.paper} | {r.ours} | "
            f"{'yes' if r.agrees else '**no**'} | {r.note} |"
        )
    prefix = ATTAINED_AT
    phis = [
        float(w.rstrip("°"))
        for r in rows
        if not r.agrees and r.note.startswith(prefix)
        for w in r.note.removeprefix(prefix).split(", ")
    ]
    if phis:
        lines += [
            "",
            f"Lemma 2's printed coefficients are not those of 137°: they are attained near "
            f"φ = {np.mean(phis):.1f}° (the mean of the φ above), not at 137° "
            "(docs/analysis.md).",
        ]
    return "\n".join(lines) + "\n"
