"""The report's table of the analyses' numbers: agreement to the printed precision."""

from __future__ import annotations

from hotcold.experiments.analyses_table import (
    AnalysisRow,
    _rounds_to,
    analyses_md,
    analyses_summary,
)


def test_agreement_is_to_the_printed_decimals() -> None:
    assert _rounds_to(16.7764, 16.78) and not _rounds_to(16.7851, 16.78)
    assert _rounds_to(0.73044, 0.7304) and not _rounds_to(0.7331, 0.7304)
    assert _rounds_to(-1.06494, -1.0649)


def test_the_section_names_what_disagrees() -> None:
    rows = [
        AnalysisRow("numerical (4.2)", "best φ", "139°", "139°", True),
        AnalysisRow(
            "convergence, Lemma 2", "r1 = a·s + b·t at φ = 137°", "0.7304s", "0.7331s", False,
            "the printed coefficients are attained at φ = 136.80°, 136.78°",
        ),
        AnalysisRow("convergence, Lemma 2", "the lemma's conclusion at φ = 137°", "holds",
                    "does not hold", False, "with our coefficients"),
    ]  # fmt: skip
    md = analyses_md(rows)
    assert "| numerical (4.2) | best φ | 139° | 139° | yes |" in md
    assert "| **no** |" in md and "near φ = 136.8°" in md
    words = analyses_summary(rows)
    assert words.startswith("Of the 3 numbers") and "1 agree" in words
    assert "not: convergence, Lemma 2" in words
