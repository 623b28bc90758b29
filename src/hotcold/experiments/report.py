"""The reproduction report: the paper's claims with their verdicts, every figure, provenance.

The report is written once, as Markdown (``report.md``); ``report.html`` is that Markdown
rendered by markdown-it-py (CommonMark with tables), so the two never disagree.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from hotcold.experiments.claims import LEVEL, Claim, Verdict
from hotcold.experiments.figures import FIGURES, FigureData, model_details
from hotcold.experiments.grid import PRESETS

__all__ = [
    "MATERIAL_DIFFERENCE",
    "html_page",
    "markdown_html",
    "model_difference",
    "verdict_md",
    "write_report",
]

#: median relative difference of the plotted values above which the models "differ materially"
MATERIAL_DIFFERENCE = 0.10

_PRESET_NAMES = {"reference": "reference model", "paper": "paper's equation"}
TITLE = "Hot-Cold: reproduction of the simulation evaluation (paper, section 5.1)"


def model_difference(a: FigureData, b: FigureData) -> float:
    """Median relative difference of two figures' values over their common (series, x)."""
    m = a.data.merge(b.data, on=["series", "x"], suffixes=("_a", "_b"))
    if m.empty:
        return float("nan")
    scale = np.maximum(np.abs(m["y_a"]), np.abs(m["y_b"]))
    # relative to the figure's own scale, so that values near zero do not dominate
    scale = np.maximum(scale, 0.05 * float(np.nanmax(scale)) if len(scale) else 1.0)
    rel = np.abs(m["y_a"] - m["y_b"]) / np.where(scale > 0, scale, 1.0)
    return float(np.nanmedian(rel))


@dataclass
class _Section:
    name: str
    title: str
    caption: str
    figs: dict[str, FigureData]
    difference: float
    claims: list[str]  # claim ids drawn on this figure


def verdict_md(c: Claim | None) -> str:
    """A claim's verdict as a short Markdown cell: holds / **does not hold** / *not resolved*."""
    if c is None:
        return "n/a"
    if c.verdict is Verdict.FAILS:
        return f"**{c.verdict_text}**"
    if c.verdict is Verdict.UNRESOLVED or c.verdict is None:
        return f"*{c.verdict_text}*"
    return c.verdict_text


def _sections(figs: Sequence[FigureData], claims: Sequence[Claim]) -> list[_Section]:
    out = []
    for name in FIGURES:
        by = {f.preset: f for f in figs if f.name == name}
        if not by:
            continue
        first = by.get("reference") or next(iter(by.values()))
        diff = (
            model_difference(by["reference"], by["paper"])
            if "reference" in by and "paper" in by
            else float("nan")
        )
        ids = list(dict.fromkeys(c.id for c in claims if c.figure == name))
        out.append(_Section(name, first.title.split("\n")[0], first.caption, by, diff, ids))
    return out


def _seconds(s: float) -> str:
    return f"{s:.1f} s"


def _setup_lines(
    table: pd.DataFrame,
    seeds: Sequence[int],
    rows_computed: int,
    rows_reused: int,
    partial: Sequence[str] | None,
) -> list[str]:
    cycles = int(table["cycles"].iloc[0])
    cycle_s = float(table["cycle_s"].iloc[0])
    lines = []
    if partial:
        lines += [
            f"**Partial report**: only {', '.join(f'`{n}`' for n in partial)} and the claims "
            "about it were regenerated (`--figure`); `report.md` is the whole report.",
            "",
        ]
    lines += [
        f"The sweep table (`sweep.parquet`) holds {len(table)} runs "
        f"({table['point_key'].nunique()} settings × seeds {seeds[0]}..{seeds[-1]}, "
        f"{cycles} cycles of {cycle_s:g} s each): {rows_computed} computed by this "
        f"invocation, {rows_reused} reused from an earlier one (see Provenance). Every number "
        "comes from that table; every figure's series are in the CSV beside its PNG and PDF.",
        "",
        "Two models are run and shown side by side:",
        "",
    ]
    for preset in PRESETS:
        t = table[table["preset"] == preset]
        if len(t):
            lines.append(f"- **{_PRESET_NAMES[preset]}**: {model_details(preset, t)}.")
    lines += [
        "",
        "The reference model is the published simulator's behaviour (its link budget, no lost "
        "readings, its per-cycle window logic, instant turns); it is the one that reproduces "
        "the paper's figures, so the paper's claims are judged on it. The paper's equation "
        "(eq. 2 with Friis at 1 m, Algorithm 1, turns of 2 cycles, readings below the "
        "sensitivity lost, a robot without a signal stands until a reading arrives) is the "
        "physically honest model; its verdicts are shown beside. Trilateration is the same in "
        "both (docs/simulator.md).",
        "",
        "KPIs: each cycle the robot–target distance is measured at the start of the cycle, "
        "before the robot and the target move (as the published simulator does); average "
        "distance is its mean over the run, cycles in range count distances below the "
        "communication range R, cycles in halt count cycles in which the robot was halted. "
        "A figure's KPI value of a setting is the mean over its seeds, with a "
        f"{100 * LEVEL:g} % bootstrap interval of it as error bars. Correct Hot/Cold "
        "indications: the share of window-pair comparisons whose Hot/Cold indication agreed "
        "with the sign of the true change of the mean distance over the same pair of windows "
        "(pooled over seeds in the figure, per seed in the claim's test).",
    ]
    return lines


def provenance_lines(
    prov: Mapping,
    rows_computed: int,
    rows_reused: int,
    timings: Mapping[str, float],
    earlier: Sequence[Mapping],
) -> list[str]:
    """The report's provenance section: version, commit, libraries, command, compute time,
    and the earlier invocations whose runs were reused."""
    total = float(prov.get("compute_seconds", sum(timings.values())))
    parts = ", ".join(f"{k} {_seconds(v)}" for k, v in timings.items())
    reused = (
        f"; {rows_reused} runs were reused from an earlier invocation and their compute "
        "time is not included"
        if rows_reused
        else ""
    )
    lines = [
        "## Provenance",
        "",
        "| | |",
        "|---|---|",
        f"| hotcold | {prov.get('hotcold')} |",
        f"| git commit | {prov.get('git_commit') or 'not a git checkout'} |",
        f"| Python, numpy, numba | {prov.get('python')}, {prov.get('numpy')}, "
        f"{prov.get('numba')} |",
        f"| command | `{prov.get('command')}` |",
        f"| compute time | {_seconds(total)} in this invocation ({parts}); {rows_computed} runs "
        f"simulated in the sweep{reused} |",
    ]
    if rows_reused:
        if earlier:
            who = "; ".join(
                f"{e.get('time', '?')}: {e.get('rows_computed')} runs by hotcold "
                f"{e.get('hotcold')} at {e.get('git_commit') or 'no commit'} "
                f"({_seconds(float(e.get('compute_seconds', 0.0)))})"
                for e in earlier
            )
        else:
            who = "not recorded (no `provenance.jsonl` entry computed runs)"
        lines.append(f"| earlier invocations that computed runs | {who} |")
    return lines + [""]


def _verdict_rules() -> list[str]:
    return [
        "Each claim is tested on the per-seed results. Runs with the same seed share their "
        "random numbers (the same target path and fading) whatever the policy or setting, so "
        "a comparison A − B is the Student-t interval of the per-seed differences. A claim "
        "made of k comparisons uses k simultaneous intervals (each at "
        f"1 − {1 - LEVEL:g}/k, Bonferroni), so that all of them cover with probability at "
        f"least {100 * LEVEL:g} %. A comparison holds when its whole interval is on the "
        "claim's side of the criterion, does not hold when it is wholly on the other side, "
        "and is not resolved otherwise; a claim combines its comparisons as its words say "
        "(every, some, at least half). Claims about the best SWS hold when some named SWS is "
        "significantly better than every other one, do not hold when every named SWS is "
        "significantly worse than some other one, and are not resolved otherwise; the "
        "*plausible best* are the SWS not significantly worse than the observed best "
        "(docs/reproduce.md).",
    ]


def _claims_md(claims: Sequence[Claim], claims_csv: str | None) -> list[str]:
    ids = list(dict.fromkeys(c.id for c in claims))
    by = {(c.id, c.preset): c for c in claims}
    lines = [
        "## Claims",
        "",
        "| claim | the paper says | criterion | reference model | paper's equation |",
        "|---|---|---|---|---|",
    ]
    for cid in ids:
        c = by.get((cid, "reference")) or by.get((cid, "paper"))
        assert c is not None
        lines.append(
            f"| [{cid}](#claim-{cid}) | {c.paper} | {c.criterion} | "
            f"{verdict_md(by.get((cid, 'reference')))} | {verdict_md(by.get((cid, 'paper')))} |"
        )
    lines += [""] + _verdict_rules() + [""]
    if claims_csv:
        lines += [
            f"Every comparison of every claim, with its interval and verdict: "
            f"[{claims_csv}]({claims_csv}).",
            "",
        ]
    lines += ["### What was measured", ""]
    for cid in ids:
        c = by.get((cid, "reference")) or by.get((cid, "paper"))
        lines.append(
            f'- <a id="claim-{cid}"></a>**{cid}** ([{c.figure}](#{c.figure})): {c.paper}. '
            f"Criterion: {c.criterion}."
        )
        for preset in PRESETS:
            o = by.get((cid, preset))
            if o is not None:
                lines.append(f"  - {_PRESET_NAMES[preset]}: {verdict_md(o)}. {o.measured}.")
    return lines + [""]


def _difference_words(diff: float) -> str:
    if np.isnan(diff):
        return "only one model was run"
    verdict = "differ materially" if diff > MATERIAL_DIFFERENCE else "agree closely"
    return (
        f"the two models {verdict} (median relative difference of the plotted values "
        f"{100 * diff:.0f}%; threshold {100 * MATERIAL_DIFFERENCE:.0f}%)"
    )


def _details(f: FigureData) -> str:
    """The model's details from a figure's title (its last line: "name (details)")."""
    return f.title.splitlines()[-1].split(" (", 1)[-1].removesuffix(")")


def _figures_md(sections: Sequence[_Section], claims: Sequence[Claim]) -> list[str]:
    by = {(c.id, c.preset): c for c in claims}
    lines = ["## Figures", ""]
    for s in sections:
        lines += [f'<a id="{s.name}"></a>', "", f"### {s.title}", "", s.caption, ""]
        lines += [f"Models: {_difference_words(s.difference)}.", "", '<div class="row">']
        for preset in PRESETS:
            f = s.figs.get(preset)
            if f is None:
                continue
            stem = f"figures/{f.stem}"
            lines += [
                "<figure>",
                "",
                f"**{_PRESET_NAMES[preset]}** ({_details(f)}): "
                f"[PDF]({stem}.pdf), [CSV]({stem}.csv)",
                "",
                f"![{s.title} ({_PRESET_NAMES[preset]})]({stem}.png)",
                "",
                "</figure>",
            ]
        lines += ["</div>", ""]
        for cid in s.claims:
            r, p = by.get((cid, "reference")), by.get((cid, "paper"))
            lines.append(
                f"- [{cid}](#claim-{cid}): reference model {verdict_md(r)}"
                + (f" ({r.key})" if r is not None and r.key else "")
                + f"; paper's equation {verdict_md(p)}"
                + (f" ({p.key})" if p is not None and p.key else "")
            )
        if not s.claims:
            lines.append("- no claim of the paper refers to this figure alone")
        lines.append("")
    return lines


def markdown_html(md: str, *, allow_html: bool = False) -> str:
    """Markdown (CommonMark with tables) as HTML, rendered by markdown-it-py.

    ``allow_html``: pass raw HTML in the Markdown through (the report's own anchors and
    figure rows); otherwise it is escaped.
    """
    from markdown_it import MarkdownIt

    return MarkdownIt("commonmark", {"html": allow_html}).enable("table").render(md)


_STYLE = (
    "body{font-family:sans-serif;max-width:1400px;margin:auto;padding:1em;line-height:1.4}"
    "table{border-collapse:collapse;font-size:90%}td,th{border:1px solid #ccc;"
    "padding:4px;vertical-align:top}.row{display:flex;flex-wrap:wrap;gap:1em}"
    "figure{margin:0;max-width:680px}img{max-width:100%}td strong{color:#b00}"
    "td em{color:#a60}code{background:#f4f4f4;padding:0 2px}"
)


def html_page(md: str, title: str = "Hot-Cold reproduction report") -> str:
    """A whole HTML page of the report's Markdown."""
    return (
        '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
        f"<title>{title}</title><style>{_STYLE}</style></head><body>\n"
        + markdown_html(md, allow_html=True)
        + "</body></html>\n"
    )


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def report_markdown(
    figs: Sequence[FigureData],
    claims: Sequence[Claim],
    table: pd.DataFrame,
    *,
    seeds: Sequence[int],
    provenance: Mapping,
    rows_computed: int,
    rows_reused: int,
    timings: Mapping[str, float],
    earlier: Sequence[Mapping] = (),
    appendix: Sequence[str] = (),
    partial: Sequence[str] | None = None,
    claims_csv: str | None = None,
) -> str:
    """The whole report as Markdown."""
    lines = [f"# {TITLE}", ""]
    lines += _setup_lines(table, seeds, rows_computed, rows_reused, partial) + [""]
    if claims:
        lines += _claims_md(claims, claims_csv)
    lines += _figures_md(_sections(figs, claims), claims)
    lines += [md.rstrip() + "\n" for md in appendix]
    lines += provenance_lines(provenance, rows_computed, rows_reused, timings, earlier)
    return "\n".join(lines).rstrip() + "\n"


def write_report(
    out_dir: str | Path,
    figs: Sequence[FigureData],
    claims: Sequence[Claim],
    table: pd.DataFrame,
    *,
    stem: str = "report",
    **kwargs,
) -> tuple[Path, Path]:
    """Write ``<stem>.md`` and ``<stem>.html`` into ``out_dir``; return their paths.

    ``kwargs``: those of :func:`report_markdown` (``appendix``: further Markdown sections,
    placed after the figures).
    """
    out_dir = Path(out_dir)
    text = report_markdown(figs, claims, table, **kwargs)
    md, page = out_dir / f"{stem}.md", out_dir / f"{stem}.html"
    _write(md, text)
    _write(page, html_page(text))
    return md, page
