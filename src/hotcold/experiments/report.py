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

from hotcold.experiments.claims import (
    BASELINES,
    CLAIMS,
    CYCLES_MARGIN_SHARE,
    DISTANCE_MARGIN_M,
    LEVEL,
    Claim,
    Verdict,
)
from hotcold.experiments.figures import FIGURES, FigureData, model_details
from hotcold.experiments.grid import PRESETS
from hotcold.experiments.sequential import ALPHA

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
TITLE = (
    "Hot-Cold: reproduction of the paper's evaluation (section 5.1, with section 4's analyses "
    "and section 5.2's testbed in simulation)"
)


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
    if c.verdict is Verdict.EQUIVALENT:
        return f"_{c.verdict_text}_"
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


def _looks_lines(seed_looks: Sequence[int], record: Sequence[Mapping]) -> list[str]:
    """What the looks at the claims did: seeds, claims open, cells given more seeds."""
    budget = seed_looks[-1]
    if len(seed_looks) == 1:
        return [
            f"Claims are looked at once, at {seed_looks[0]} seeds (the budget, `--max-seeds`, "
            "allows no further look).",
            "",
        ]
    lines = [
        f"Claims not resolved at the first look get more seeds, up to a budget of {budget} "
        f"per cell (`--max-seeds`); looks at {', '.join(map(str, seed_looks))} seeds. "
    ]
    if not record:
        lines[0] += "No further look was needed."
    for r in record:
        lines[0] += (
            f"Look {r['look']} ({r['seeds']} seeds): {r['claims_open']} claims open, "
            f"{r['cells']} cells given more seeds, {r['runs_computed']} runs simulated "
            f"({_seconds(float(r['seconds']))}). "
        )
    return [lines[0].rstrip(), ""]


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


def _verdict_rules(seed_looks: Sequence[int]) -> list[str]:
    n_looks = len(seed_looks)
    looks = ", ".join(map(str, seed_looks))
    return [
        "Each claim is tested on the per-seed results. Runs with the same seed share their "
        "random numbers (the same target path and fading) whatever the policy or setting, so "
        "a comparison A − B is the Student-t interval of the per-seed differences. A claim "
        "made of k comparisons is looked at up to L times, at a number of seeds fixed before "
        f"any data is seen (here L = {n_looks}: {looks} seeds); every interval is at level "
        f"1 − {ALPHA:g}/(k·L) (Bonferroni over the comparisons and the looks), so that with "
        f"probability at least {100 * (1 - ALPHA):g} % every interval the claim ever shows "
        "covers its true value, at whichever look it stopped. A claim not resolved at a look "
        "gets more seeds at the next one, only in the cells (settings) of its comparisons not "
        "resolved. A comparison holds when its whole interval is on the claim's side of the "
        "criterion, does not hold when it is wholly on the other side, and is not resolved "
        "otherwise; a claim combines its comparisons as its words say (every, some, at least "
        "half). A claim left unresolved only by differences that are zero within a stated "
        f"margin (±{DISTANCE_MARGIN_M:g} m of average distance, ±{100 * CYCLES_MARGIN_SHARE:g} "
        "% of the run's cycles of cycles in range or halt; two one-sided t-tests at the "
        "comparison's share of the error) is *equivalent within ±δ*: a tie more seeds "
        "cannot break. Claims about the best SWS hold when some named SWS is significantly "
        "better than every other one, do not hold when every named SWS is significantly "
        "worse than some other one; the *plausible best* are the SWS not significantly worse "
        "than the observed best (docs/reproduce.md).",
    ]


def _cell(c: Claim | None) -> str:
    if c is None:
        return "n/a"
    n = "" if c.verdict in (Verdict.UNRESOLVED, None) else f" (N = {c.seeds})"
    return verdict_md(c) + n


def _model_cell(by: Mapping, cid: str, preset: str, comparative: bool) -> str:
    if not comparative:
        return _cell(by.get((cid, preset, "")))
    return "<br>".join(
        f"{'eq. 1' if b == 'static_lls' else 'strongest'}: {_cell(by.get((cid, preset, b)))}"
        for b in BASELINES
    )


def _ids_words(ids: Sequence[str]) -> str:
    return ", ".join(f"[{i}](#claim-{i})" for i in ids) if ids else "none"


def summary_lines(claims: Sequence[Claim], table: pd.DataFrame) -> list[str]:
    """The report's opening: what holds, what does not, and why, in plain words."""
    if not claims:
        return []
    first_baseline = next(iter(BASELINES))
    strongest = list(BASELINES)[-1]

    def main(c: Claim) -> bool:
        return c.baseline in ("", first_baseline)

    ref = [c for c in claims if c.preset == "reference" and main(c)]
    by_verdict: dict[str, list[str]] = {}
    for c in ref:
        word = "not evaluated" if c.verdict is None else c.verdict.value
        by_verdict.setdefault(word, []).append(c.id)
    parts = []
    for v in [*(x.value for x in Verdict), "not evaluated"]:
        if v in by_verdict:
            parts.append(f"**{v}** ({len(by_verdict[v])}): {_ids_words(by_verdict[v])}")
    lines = [
        "## In short",
        "",
        f"{len(ref)} readings of the paper's claims, judged in the reference model (the "
        "published simulator's link budget: the model whose figures match the paper's) and, "
        "for claims about trilateration, against the paper's own eq.-1 trilateration: "
        + "; ".join(parts)
        + ".",
        "",
    ]
    idx = {(c.id, c.preset, c.baseline): c for c in claims}
    flips = [
        f"[{c.id}](#claim-{c.id}) {c.verdict_text} → {o.verdict_text}"
        for c in ref
        if c.baseline == first_baseline
        and (o := idx.get((c.id, "reference", strongest))) is not None
        and o.verdict is not c.verdict
    ]
    lines += [
        "Against the project's strongest trilateration (`moving_lsq`: a least-squares fit of "
        "the target's position and velocity over 24 readings, with probing legs) instead of "
        "the paper's eq. 1 over three anchors: "
        + ("; ".join(flips) if flips else "no comparative verdict changes")
        + ". Where a verdict changes, Hot-Cold's advantage is one over the paper's baseline, "
        "not over trilateration as such.",
        "",
    ]
    model_flips = [
        f"[{c.id}](#claim-{c.id}) {c.verdict_text} → {o.verdict_text}"
        for c in ref
        if (o := idx.get((c.id, "paper", c.baseline))) is not None and o.verdict is not c.verdict
    ]
    ranges = {
        p: float(table.loc[table["preset"] == p, "range_m"].iloc[0])
        for p in PRESETS
        if (table["preset"] == p).any()
    }
    why = (
        f" Why: the paper's printed equation gives a range of {ranges['paper']:.1f} m against "
        f"{ranges['reference']:.1f} m, so in its model the arena is almost always in range "
        "and the static control, the KPIs counted in range and the noise that matters all "
        "differ; the paper's figures can only come from the reference budget."
        if {"paper", "reference"} <= ranges.keys()
        else ""
    )
    lines += [
        "In the paper's printed equation (eq. 2 with Friis at 1 m) instead of the reference "
        "model: " + ("; ".join(model_flips) if model_flips else "no verdict changes") + "." + why,
        "",
    ]
    return lines


def _claims_md(
    claims: Sequence[Claim], claims_csv: str | None, seed_looks: Sequence[int]
) -> list[str]:
    ids = list(dict.fromkeys(c.id for c in claims))
    by = {(c.id, c.preset, c.baseline): c for c in claims}
    specs = {s.id: s for s in CLAIMS}
    first = next(iter(BASELINES))

    def any_of(cid: str) -> Claim:
        return next(c for c in claims if c.id == cid)

    lines = [
        "## Claims",
        "",
        "Claims about trilateration are judged twice: against the paper's eq.-1 "
        "trilateration (`static_lls`, *eq. 1*) and against the project's strongest "
        "(`moving_lsq`, *strongest*, the one the figures draw as *trilateration*).",
        "",
        "| claim | the paper says | figure | criterion | reference model | paper's equation "
        "| estimate, reference model |",
        "|---|---|---|---|---|---|---|",
    ]
    for cid in ids:
        c = any_of(cid)
        comparative = specs[cid].comparative if cid in specs else bool(c.baseline)
        reading = f" (reading: {c.reading})" if c.reading else ""
        est = by.get((cid, "reference", first if comparative else ""))
        est_text = f"{est.key} (N = {est.seeds})" if est is not None and est.key else "–"
        lines.append(
            f"| [{cid}](#claim-{cid}) | {c.paper}{reading} | [{c.figure}](#{c.figure}) | "
            f"{c.criterion} | {_model_cell(by, cid, 'reference', comparative)} | "
            f"{_model_cell(by, cid, 'paper', comparative)} | {est_text} |"
        )
    lines += [""] + _verdict_rules(seed_looks) + [""]
    if claims_csv:
        lines += [
            f"Every comparison of every claim, with its interval and verdict: "
            f"[{claims_csv}]({claims_csv}).",
            "",
        ]
    lines += ["### What was measured", ""]
    for cid in ids:
        c = any_of(cid)
        reading = f" (reading: {c.reading})" if c.reading else ""
        lines.append(
            f'- <a id="claim-{cid}"></a>**{cid}** ([{c.figure}](#{c.figure})): {c.paper}'
            f"{reading}. Criterion: {c.criterion}."
        )
        for preset in PRESETS:
            for o in (x for x in claims if x.id == cid and x.preset == preset):
                against = f", against {BASELINES[o.baseline]}" if o.baseline else ""
                lines.append(
                    f"  - {_PRESET_NAMES[preset]}{against}: {verdict_md(o)}. {o.measured}."
                )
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
    first = next(iter(BASELINES))
    by = {(c.id, c.preset): c for c in claims if c.baseline in ("", first)}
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
            vs = " (against eq.-1 trilateration)" if r is not None and r.baseline else ""
            lines.append(
                f"- [{cid}](#claim-{cid}){vs}: reference model {verdict_md(r)}"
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
    seed_looks: Sequence[int] | None = None,
    look_record: Sequence[Mapping] = (),
    summary_extra: Sequence[str] = (),
) -> str:
    """The whole report as Markdown (``summary_extra``: further paragraphs of the opening)."""
    seed_looks = list(seed_looks or [len(seeds)])
    lines = [f"# {TITLE}", ""]
    lines += summary_lines(claims, table)
    for para in summary_extra:
        lines += [para, ""]
    lines += _setup_lines(table, seeds, rows_computed, rows_reused, partial) + [""]
    lines += _looks_lines(seed_looks, look_record)
    if claims:
        lines += _claims_md(claims, claims_csv, seed_looks)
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
