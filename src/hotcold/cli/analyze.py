"""`hotcold analyze ...`: the rotation-angle analyses of section 4 of the paper."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from hotcold.cli.field_options import field_option
from hotcold.cli.options import nonempty_path
from hotcold.fields import field_at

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

#: the largest jobs the command line starts (estimated from the grid before any work)
MAX_NUMERICAL_CELLS = 20_000_000  # phi x epsilon x theta trials: about 40 s here
MAX_CASES = 5_000_000  # convergence: random geometries (about 0.5 GB)
MAX_WALK_STEPS = 100_000_000  # convergence: walks x steps per walk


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


JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")]


def _int_range(lo_opt: str, hi_opt: str, lo: int, hi: int, minimum: int, maximum: int) -> None:
    for opt, v in ((lo_opt, lo), (hi_opt, hi)):
        if not minimum <= v <= maximum:
            raise typer.BadParameter(
                f"must be in [{minimum}, {maximum}], got {v}", param_hint=f"'{opt}'"
            )
    if lo > hi:
        raise typer.BadParameter(
            f"{lo_opt} ({lo}) must be <= {hi_opt} ({hi})", param_hint=f"'{lo_opt}'"
        )


def _angle(opt: str, v: float) -> float:
    """An angle φ, within Hot-Cold's field's range (``policy.phi_deg``: (0, 360) degrees)."""
    entry = field_at("phi")
    if not entry.within(v):
        raise typer.BadParameter(
            f"must be a finite angle {entry.range_text()} degrees, got {v}", param_hint=f"'{opt}'"
        )
    return v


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
    phi: Annotated[
        list[float] | None, typer.Option("--phi", help="Angles to draw (deg, repeatable).")
    ] = None,
    step: Annotated[
        float, typer.Option("--step", help="Step length (distance units), in (0, 1e6].")
    ] = 10.0,
    out: OutOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Section 4.1: the three-step construction and the interval of phi."""
    from hotcold.analysis.geometric import geometric_json, run_geometric, write_geometric_outputs

    phis = tuple(_angle("--phi", p) for p in (phi or [120.0, 144.0]))
    if not math.isfinite(step) or not 0 < step <= 1e6:
        raise typer.BadParameter(f"must be a number in (0, 1e6], got {step}", param_hint="'--step'")
    where = _prepare(out, as_json, "geometric")
    res = run_geometric(phis, step)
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
    phi_min: Annotated[int, typer.Option("--phi-min", help="Lowest phi (deg, 1-359).")] = 121,
    phi_max: Annotated[int, typer.Option("--phi-max", help="Highest phi (deg, 1-359).")] = 143,
    eps_min: Annotated[int, typer.Option("--eps-min", help="Lowest deviation (deg, 0-359).")] = 0,
    eps_max: Annotated[int, typer.Option("--eps-max", help="Highest deviation (deg, 0-359).")] = 30,
    theta_min: Annotated[
        int, typer.Option("--theta-min", help="Lowest target angle (deg, 0-359).")
    ] = 0,
    theta_max: Annotated[
        int, typer.Option("--theta-max", help="Highest target angle (deg, 0-359).")
    ] = 359,
    out: OutOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Section 4.2: rotations required to reach every target angle within +/- epsilon."""
    from hotcold.analysis.numerical import numerical_json, run_numerical, write_numerical_outputs

    _int_range("--phi-min", "--phi-max", phi_min, phi_max, 1, 359)
    _int_range("--eps-min", "--eps-max", eps_min, eps_max, 0, 359)
    _int_range("--theta-min", "--theta-max", theta_min, theta_max, 0, 359)
    cells = (phi_max - phi_min + 1) * (eps_max - eps_min + 1) * (theta_max - theta_min + 1)
    if cells > MAX_NUMERICAL_CELLS:
        raise typer.BadParameter(
            f"{cells:,} phi x epsilon x theta trials is more than the {MAX_NUMERICAL_CELLS:,} "
            "this command runs (about 40 s); narrow the phi or epsilon range",
            param_hint="'--phi-min/--phi-max/--eps-min/--eps-max'",
        )
    where = _prepare(out, as_json, "numerical")
    t0 = time.perf_counter()
    res = run_numerical(
        phi_min,
        phi_max,
        eps_min,
        eps_max,
        theta_min,
        theta_max,
        progress=_progress("numerical", phi_max - phi_min + 1),
    )
    elapsed = time.perf_counter() - t0
    files = write_numerical_outputs(res, where) if where is not None else []
    obj = numerical_json(res) | {"elapsed_s": round(elapsed, 3)}
    seconds = elapsed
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
    _emit(obj, as_json, table, files, seconds)


@app.command("exhaustive", short_help="4.3: exhaustive fading-free walks, mean steps per φ.")
def exhaustive(
    phi_min: Annotated[int, typer.Option("--phi-min", help="Lowest phi (deg, 1-359).")] = 121,
    phi_max: Annotated[int, typer.Option("--phi-max", help="Highest phi (deg, 1-359).")] = 143,
    beta_min: Annotated[int, typer.Option("--beta-min", help="Lowest direction (deg, 0-359).")] = 0,
    beta_max: Annotated[
        int, typer.Option("--beta-max", help="Highest direction (deg, 0-359).")
    ] = 359,
    rho_min: Annotated[
        int, typer.Option("--rho-min", help="Lowest distance (steps, 1-100000).")
    ] = 10,
    rho_max: Annotated[
        int, typer.Option("--rho-max", help="Highest distance (steps, 1-100000).")
    ] = 100,
    tau_min: Annotated[
        int, typer.Option("--tau-min", help="Lowest halt distance (steps, 1-100000).")
    ] = 1,
    tau_max: Annotated[
        int, typer.Option("--tau-max", help="Highest halt distance (steps, 1-100000).")
    ] = 10,
    max_steps: Annotated[
        int,
        typer.Option(
            "--max-steps",
            help=(
                "Step cap (steps, 1-100000000); walks proven never to halt stop early, "
                "the others at the cap."
            ),
        ),
    ] = 10_000,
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

    _int_range("--phi-min", "--phi-max", phi_min, phi_max, 1, 359)
    _int_range("--beta-min", "--beta-max", beta_min, beta_max, 0, 359)
    _int_range("--rho-min", "--rho-max", rho_min, rho_max, 1, 100_000)
    _int_range("--tau-min", "--tau-max", tau_min, tau_max, 1, 100_000)
    _int_range("--max-steps", "--max-steps", max_steps, max_steps, 1, 10**8)
    where = _prepare(out, as_json, "exhaustive")
    t0 = time.perf_counter()
    res = run_exhaustive(
        phi_min,
        phi_max,
        beta_min,
        beta_max,
        rho_min,
        rho_max,
        tau_min,
        tau_max,
        max_steps=max_steps,
        progress=_progress("exhaustive", phi_max - phi_min + 1),
    )
    elapsed = time.perf_counter() - t0
    files = write_exhaustive_outputs(res, where) if where is not None else []
    obj = exhaustive_json(res) | {"elapsed_s": round(elapsed, 3)}
    seconds = elapsed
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
    _emit(obj, as_json, table, files, seconds)


@app.command(
    "convergence", short_help="4.4: Lemma 2's thresholds (SymPy), Lemmas 1-2 by simulation."
)
def convergence(
    phi: float = field_option("phi", extra="Lemma 2 is undefined at 90, 180 and 270."),
    cases: Annotated[
        int, typer.Option("--cases", help="Random geometries to check (0-5000000).")
    ] = 100_000,
    walks: Annotated[
        int, typer.Option("--walks", help="Hot-Cold walks to check (0-1000000).")
    ] = 200,
    walk_steps: Annotated[
        int,
        typer.Option(
            "--walk-steps", help="Steps per walk (1-1000000; walks x steps at most 100000000)."
        ),
    ] = 400,
    target_step: Annotated[
        float, typer.Option("--target-step", help="Target random-walk step (robot steps, >= 0).")
    ] = 0.3,
    seed: Annotated[int, typer.Option("--seed", help="Random seed (>= 0).")] = 0,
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

    if any(math.isclose(phi, deg, abs_tol=1e-9) for deg in (90.0, 180.0, 270.0)):
        raise typer.BadParameter(
            f"Lemma 2 is undefined at phi = {phi:g}: its thresholds divide by sin(phi) and "
            "sin(2 phi), which vanish at 90, 180 and 270 deg",
            param_hint="'--phi'",
        )
    _int_range("--cases", "--cases", cases, cases, 0, MAX_CASES)
    _int_range("--walks", "--walks", walks, walks, 0, 10**6)
    _int_range("--walk-steps", "--walk-steps", walk_steps, walk_steps, 1, 10**6)
    if walks * walk_steps > MAX_WALK_STEPS:
        raise typer.BadParameter(
            f"{walks:,} walks x {walk_steps:,} steps is more than the {MAX_WALK_STEPS:,} "
            "steps this command runs",
            param_hint="'--walks/--walk-steps'",
        )
    if not math.isfinite(target_step) or target_step < 0:
        raise typer.BadParameter(
            f"must be a finite number >= 0, got {target_step}", param_hint="'--target-step'"
        )
    if seed < 0:
        raise typer.BadParameter(f"must be >= 0, got {seed}", param_hint="'--seed'")
    where = _prepare(out, as_json, "convergence")
    thr = thresholds_at(phi)
    chk = check_lemmas(phi, cases, walks, walk_steps, target_step, seed)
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
