"""`hotcold analyze ...`: the rotation-angle analyses of section 4 of the paper.

Each command's options are the fields of its analysis's parameters
(``hotcold.analysis.params``): their help, default and bounds are the field's, and the
parameters are checked by the model before any work, a wrong one named by its option."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

import typer

from hotcold.analysis.params import (
    AnalysisParams,
    ConvergenceParams,
    ExhaustiveParams,
    GeometricParams,
    NumericalParams,
)
from hotcold.cli.field_options import bad_parameter, field_option
from hotcold.cli.options import nonempty_path

if TYPE_CHECKING:
    from rich.table import Table

__all__ = ["app"]

app = typer.Typer(
    help="Rotation-angle analyses (geometric, numerical, exhaustive, convergence).",
    no_args_is_help=True,
)

OutOpt = Annotated[
    Path | None,
    typer.Option(
        "--out",
        parser=nonempty_path,
        metavar="<path>",
        help="Output folder for PNG and CSV files (default: out/analysis/NAME; with --json "
        "and no --out no files are written).",
    ),
]

P = TypeVar("P", bound=AnalysisParams)


def _checked(model: type[P], values: Mapping[str, Any]) -> P:
    """The command's parameters, the fields of ``model`` taken from ``values`` (the command's
    ``locals()``: its options are named as the fields), or its usage error naming the
    options that are wrong."""
    from pydantic import ValidationError

    try:
        return model(**{name: values[name] for name in model.model_fields})
    except ValidationError as exc:
        raise bad_parameter(exc, model) from None


def _prepare(out: Path | None, as_json: bool, name: str) -> Path | None:
    """Before any work: say so if the compiled code must be built first, and return where
    the files go (checked now, created only when written), or None for none."""
    from hotcold.cli.options import announce_compile, output_dir

    announce_compile()
    if out is None:
        return None if as_json else Path("out/analysis") / name
    return output_dir(out, "--out")


def _progress(label: str, total: int):
    """A progress bar on stderr when it is a terminal (for jobs of more than a moment)."""
    from tqdm import tqdm

    bar = tqdm(total=total, desc=label, unit="phi", disable=None, leave=False)

    def update(done: int, _total: int) -> None:
        bar.n = done
        bar.refresh()
        if done >= total:
            bar.close()

    return update


def _timed(run, params: AnalysisParams, label: str) -> tuple[Any, float]:
    """``run`` (a static analysis over a φ range) on ``params``, with a progress bar per φ:
    its result and the seconds it took."""
    t0 = time.perf_counter()
    res = run(**params.model_dump(), progress=_progress(label, params.phi_max - params.phi_min + 1))
    return res, time.perf_counter() - t0


JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")]


def _table(title: str) -> Table:
    from rich.table import Table

    return Table(title=title)


def _emit(
    obj: dict[str, Any],
    as_json: bool,
    table: Table,
    files: list[Path],
    seconds: float | None = None,
) -> None:
    """Print the result; record its provenance in the JSON and beside the files."""
    from rich.console import Console

    from hotcold.provenance import provenance

    obj = {**obj, "provenance": provenance(seconds=seconds)}
    if files:
        record = files[0].parent / "provenance.json"
        record.write_text(json.dumps(obj["provenance"], indent=2) + "\n")
        files = [*files, record]
    if as_json:
        obj = {**obj, "files": [str(f) for f in files]}
        typer.echo(json.dumps(obj))
        return
    console = Console()
    if not console.is_terminal:
        console = Console(width=160)
    console.print(table)
    for f in files:
        console.print(f"wrote {f}")


def _fmt(x: float | None, nd: int = 4) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.{nd}f}"


@app.command("geometric", short_help="4.1: the three-step construction and its interval of φ.")
def geometric(
    phis: list[float] = field_option("phi", model=GeometricParams),
    step: float = field_option("step", model=GeometricParams),
    out: OutOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Section 4.1: the three-step construction and the interval of phi."""
    from hotcold.analysis.geometric import geometric_json, run_geometric, write_geometric_outputs

    params = _checked(GeometricParams, locals())
    where = _prepare(out, as_json, "geometric")
    res = run_geometric(params.phis, params.step)
    files = write_geometric_outputs(res, where) if where is not None else []
    obj = geometric_json(res)
    table = _table("Geometric analysis (section 4.1)")
    for col in ("phi", "C", "D", "D strictly inside target area"):
        table.add_column(col)
    for c in obj["constructions"]:
        table.add_row(
            f"{c['phi']:g}",
            f"({c['C'][0]:.3f}, {c['C'][1]:.3f})",
            f"({c['D'][0]:.3f}, {c['D'][1]:.3f})",
            str(c["D_in_target_area"]),
        )
    lo, hi = obj["interval_deg"]
    table.caption = (
        f"target area reached in three steps for {lo:.6f} < phi < {hi:.6f} (paper: 120-144)"
    )
    _emit(obj, as_json, table, files)


@app.command("numerical", short_help="4.2: rotations needed to reach every target angle.")
def numerical(
    phi_min: int = field_option("phi-min", model=NumericalParams),
    phi_max: int = field_option("phi-max", model=NumericalParams),
    eps_min: int = field_option("eps-min", model=NumericalParams),
    eps_max: int = field_option("eps-max", model=NumericalParams),
    theta_min: int = field_option("theta-min", model=NumericalParams),
    theta_max: int = field_option("theta-max", model=NumericalParams),
    out: OutOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Section 4.2: rotations required to reach every target angle within +/- epsilon."""
    from hotcold.analysis.numerical import numerical_json, run_numerical, write_numerical_outputs

    params = _checked(NumericalParams, locals())
    where = _prepare(out, as_json, "numerical")
    res, elapsed = _timed(run_numerical, params, "numerical")
    files = write_numerical_outputs(res, where) if where is not None else []
    obj = numerical_json(res) | {"elapsed_s": round(elapsed, 3)}
    table = _table("Numerical analysis (section 4.2): mean rotations over valid epsilon")
    for col in ("phi", "mean rotations", "valid trials %", "valid epsilon %"):
        table.add_column(col, justify="right")
    for row in obj["per_phi"]:
        mark = " *" if row["phi"] == res.best_phi else ""
        table.add_row(
            f"{row['phi']}{mark}",
            _fmt(row["mean_rotations"]),
            f"{100 * row['valid_fraction']:.2f}",
            f"{100 * row['valid_eps_fraction']:.2f}",
        )
    table.caption = (
        f"* best phi with no invalid trial: {res.best_phi} ({_fmt(res.best_mean)}); "
        "paper: 139 (16.78)"
    )
    _emit(obj, as_json, table, files, elapsed)


@app.command("exhaustive", short_help="4.3: exhaustive fading-free walks, mean steps per φ.")
def exhaustive(
    phi_min: int = field_option("phi-min", model=ExhaustiveParams),
    phi_max: int = field_option("phi-max", model=ExhaustiveParams),
    beta_min: int = field_option("beta-min", model=ExhaustiveParams),
    beta_max: int = field_option("beta-max", model=ExhaustiveParams),
    rho_min: int = field_option("rho-min", model=ExhaustiveParams),
    rho_max: int = field_option("rho-max", model=ExhaustiveParams),
    tau_min: int = field_option("tau-min", model=ExhaustiveParams),
    tau_max: int = field_option("tau-max", model=ExhaustiveParams),
    max_steps: int = field_option("max-steps", model=ExhaustiveParams),
    out: OutOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Section 4.3: exhaustive fading-free Hot-Cold walks; mean steps per phi and tau."""
    from hotcold.analysis.exhaustive import run_exhaustive
    from hotcold.analysis.exhaustive_outputs import (
        angle_ranges,
        exhaustive_json,
        write_exhaustive_outputs,
    )

    params = _checked(ExhaustiveParams, locals())
    where = _prepare(out, as_json, "exhaustive")
    res, elapsed = _timed(run_exhaustive, params, "exhaustive")
    files = write_exhaustive_outputs(res, where) if where is not None else []
    obj = exhaustive_json(res) | {"elapsed_s": round(elapsed, 3)}
    table = _table(f"Exhaustive analysis (section 4.3): {res.runs:,} walks")
    table.add_column("phi", justify="right")
    for t in res.taus:
        table.add_column(f"τ{int(t)}", justify="right")
    table.add_column("mean", justify="right")
    table.add_column("never halt", justify="right")
    table.add_column("capped", justify="right")
    for i, p in enumerate(res.phis):
        mark = " *" if int(p) == res.best_phi else ""
        table.add_row(
            f"{int(p)}{mark}",
            *(_fmt(float(v), 2) for v in res.mean[i]),
            _fmt(float(res.per_phi_mean[i]), 5),
            str(int(res.non_converging[i])),
            str(int(res.capped[i])),
        )
    never, capped = int(res.non_converging.sum()), int(res.capped.sum())
    table.caption = (
        f"* best phi whose walks all halt: {res.best_phi or 'none'} ({_fmt(res.best_mean, 5)} mean "
        "steps); "
        f"paper: 135 (75.87639). Means are over halted walks. Proven never to halt: {never:,} "
        f"walks, at phi {angle_ranges(res.phis[res.non_converging > 0])}; stopped at the cap of "
        f"{res.max_steps:,} steps: {capped:,}, at phi {angle_ranges(res.phis[res.capped > 0])}. "
        f"Elapsed: {elapsed:.2f} s"
    )
    _emit(obj, as_json, table, files, elapsed)


@app.command(
    "convergence", short_help="4.4: Lemma 2's thresholds (SymPy), Lemmas 1-2 by simulation."
)
def convergence(
    phi: float = field_option("phi", model=ConvergenceParams),
    cases: int = field_option("cases", model=ConvergenceParams),
    walks: int = field_option("walks", model=ConvergenceParams),
    walk_steps: int = field_option("walk-steps", model=ConvergenceParams),
    target_step: float = field_option("target-step", model=ConvergenceParams),
    seed: int = field_option("seed", model=ConvergenceParams),
    out: OutOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Section 4.4: Lemma 2 thresholds derived with SymPy, Lemmas 1-2 checked by simulation."""
    from hotcold.analysis.convergence import (
        check_lemmas,
        convergence_json,
        thresholds_at,
        write_convergence_outputs,
    )

    params = _checked(ConvergenceParams, locals())
    phi = params.phi
    where = _prepare(out, as_json, "convergence")
    thr = thresholds_at(phi)
    chk = check_lemmas(**params.model_dump())
    files = write_convergence_outputs(thr, chk, where) if where is not None else []
    obj = convergence_json(thr, chk)
    table = _table(f"Convergence analysis (section 4.4) at phi = {phi:g} deg")
    for col in ("threshold", "computed", "paper (printed for 137)", "formula"):
        table.add_column(col)
    for name in ("r1", "r2", "r3"):
        pr = obj["paper_printed_137"][name]
        table.add_row(
            name,
            obj[name]["relation"],
            f"{pr['s']:.4f}s {pr['t']:+.4f}t",
            obj[name]["formula"],
        )
    fit = obj["printed_values_phi_mean"]
    table.caption = (
        f"r1 < r2 for t > s/2: {thr.r1_below_r2}; r1 < r3 for t > s/2: {thr.r1_below_r3}; "
        f"Lemma 2 conclusion holds: {thr.lemma2_holds}. Simulated: {chk.checked_cases} cases, "
        f"{chk.violations} violations."
    )
    if abs(phi - 137.0) < 0.5:  # the paper prints its coefficients for 137 deg
        table.caption += (
            f" The paper's printed coefficients correspond to phi = {fit:.2f} deg, not 137."
        )
    _emit(obj, as_json, table, files)
