"""`hotcold analyze`'s options come from the fields of the analyses' parameters
(hotcold.analysis.params): each option shows its field's description, unit, default and
range and states nothing of its own; a value out of its field, or an empty range, is refused
by the command line (exit status 2, one line, naming the option) and by the Python API (a
ConfigError naming the field), with the same checks."""

from __future__ import annotations

import inspect
import re

import pytest
import typer
from typer.testing import CliRunner

from field_helpers import values_beyond
from hotcold.analysis.params import (
    MAX_CASES,
    ConvergenceParams,
    ExhaustiveParams,
    GeometricParams,
    NumericalParams,
)
from hotcold.cli import app, run
from hotcold.errors import ConfigError
from hotcold.fields import field_table

#: each command of `hotcold analyze` and the model of its parameters
MODELS = {
    "geometric": GeometricParams,
    "numerical": NumericalParams,
    "exhaustive": ExhaustiveParams,
    "convergence": ConvergenceParams,
}
#: the options of every analyze command that set no parameter
NOT_FIELDS = {"out", "json"}

ANALYZE = typer.main.get_command(app).commands["analyze"]


def _options(command: str):
    for p in ANALYZE.commands[command].params:
        if p.param_type_name == "option":
            yield p.opts[0].removeprefix("--"), p


def _shown(value) -> str:
    """A default as the help shows it."""
    return ", ".join(map(str, value)) if isinstance(value, tuple) else str(value)


@pytest.mark.parametrize("command", MODELS)
def test_help_shows_each_fields_description_unit_default_and_range(command: str) -> None:
    res = CliRunner().invoke(app, ["analyze", command, "--help"], terminal_width=100)
    assert res.exit_code == 0, res.output
    text = " ".join(res.output.split())
    # one piece of the help per option, from its name to the next option's
    pieces = {m[1]: m[0] for m in re.finditer(r"--([a-z-]+) <.*?(?= --[a-z-]+ <|$)", text)}
    table = field_table(MODELS[command])
    assert set(pieces) >= set(table), (set(table) - set(pieces), text)
    for option, entry in table.items():
        piece = pieces[option]
        description = entry.description[:1].upper() + entry.description[1:]
        assert description in piece, (option, piece)
        if entry.unit:
            assert f"[{entry.unit}]" in piece, (option, piece)
        assert entry.range_text() and entry.range_text() in piece, (option, piece)
        assert f"[default: {_shown(entry.default)}" in piece, (option, piece)
        if entry.note:
            assert entry.note in piece, (option, piece)


@pytest.mark.parametrize("command", MODELS)
def test_no_option_restates_what_its_field_says(command: str) -> None:
    model = MODELS[command]
    table = field_table(model)
    options = dict(_options(command))
    # every field of the model is an option, and every option but --out/--json a field
    assert set(model.model_fields) == {e.path[-1] for e in table.values()}
    assert set(options) - NOT_FIELDS == set(table)
    for option, entry in table.items():
        param = options[option]
        assert param.name == entry.path[-1]  # the command passes each value by its name
        assert param.help == entry.help(), option
        default = tuple(param.default) if entry.is_list else param.default
        assert default == entry.default, option
        assert param.multiple == entry.is_list, option
        if entry.kind is int:
            assert (param.type.min, param.type.max) == entry.int_bounds(), option


def test_analyze_declares_no_option_by_hand_but_out_and_json() -> None:
    import ast

    import hotcold.cli.analyze as module

    tree = ast.parse(inspect.getsource(module))
    by_hand = {
        arg.value
        for node in ast.walk(tree)
        if isinstance(node, ast.Call) and ast.unparse(node.func) == "typer.Option"
        for arg in node.args
        if isinstance(arg, ast.Constant) and str(arg.value).startswith("--")
    }
    assert by_hand == {"--out", "--json"}
    assert "_int_range" not in vars(module) and "MAX_CASES" not in vars(module)


@pytest.mark.parametrize(
    ("function", "model"),
    [
        ("hotcold.analysis.geometric:run_geometric", GeometricParams),
        ("hotcold.analysis.geometric:construct", GeometricParams),
        ("hotcold.analysis.numerical:run_numerical", NumericalParams),
        ("hotcold.analysis.exhaustive:run_exhaustive", ExhaustiveParams),
        ("hotcold.analysis.exhaustive:exhaustive_at", ExhaustiveParams),
        ("hotcold.analysis.convergence:check_lemmas", ConvergenceParams),
    ],
)
def test_the_python_functions_defaults_are_the_fields(function: str, model) -> None:
    import importlib

    module, name = function.split(":")
    signature = inspect.signature(getattr(importlib.import_module(module), name))
    fields = model()
    shared = [p for p in signature.parameters if p in model.model_fields]
    assert shared, function
    for p in shared:
        assert signature.parameters[p].default == getattr(fields, p), (function, p)


#: (command, {field: value}) the parameters refuse: each value past its field's bounds, each
#: range given the wrong way round, and the cross-field rules
BAD = (
    [
        (command, {entry.path[-1]: (value,) if entry.is_list else value})
        for command, model in MODELS.items()
        for entry in field_table(model).values()
        for value in values_beyond(entry)
    ]
    + [
        (command, {lo: model.model_fields[hi].default, hi: model.model_fields[hi].default - 1})
        for command, model in MODELS.items()
        for lo, hi in model.ranges
    ]
    + [
        ("geometric", {"phis": (130.0, float("nan"))}),
        ("geometric", {"step": float("inf")}),
        ("numerical", {"phi_min": 1, "phi_max": 359, "eps_max": 359}),  # MAX_NUMERICAL_CELLS
        ("convergence", {"phi": 90.0}),
        ("convergence", {"phi": 270.0}),
        ("convergence", {"walks": 1_000_000, "walk_steps": 101}),  # MAX_WALK_STEPS
        ("convergence", {"target_step": float("inf")}),
    ]
)


def _id(command: str, values: dict) -> str:
    return f"{command}-{'-'.join(f'{k}={v}' for k, v in values.items())}"


IDS = [_id(c, kw) for c, kw in BAD]


def _args(command: str, values: dict) -> list[str]:
    flags = {e.path[-1]: e.flag for e in field_table(MODELS[command]).values()}
    args = ["analyze", command]
    for name, value in values.items():
        for v in value if isinstance(value, tuple) else (value,):
            args += [flags[name], str(int(v)) if isinstance(v, int) else repr(float(v))]
    return args


def _api(command: str, values: dict):
    from hotcold.analysis.convergence import check_lemmas
    from hotcold.analysis.exhaustive import run_exhaustive
    from hotcold.analysis.geometric import run_geometric
    from hotcold.analysis.numerical import run_numerical

    functions = {
        "geometric": run_geometric,
        "numerical": run_numerical,
        "exhaustive": run_exhaustive,
        "convergence": check_lemmas,
    }
    return functions[command](**values)


@pytest.mark.parametrize(("command", "values"), BAD, ids=IDS)
def test_the_command_line_refuses_a_bad_value_naming_the_option(
    command: str, values: dict, tmp_path, capsys
) -> None:
    out = tmp_path / "o"
    status = run([*_args(command, values), "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 2, err
    assert len(err.strip().splitlines()) == 1, err  # one line
    flags = {e.path[-1]: e.flag for e in field_table(MODELS[command]).values()}
    assert any(flags[name] in err for name in values), err
    assert "Traceback" not in err and not out.exists()


@pytest.mark.parametrize(("command", "values"), BAD, ids=IDS)
def test_the_python_api_refuses_the_same_values_naming_the_field(command, values) -> None:
    with pytest.raises(ConfigError) as info:
        _api(command, values)
    names = str(info.value).split(": ", 1)[0].split("/")
    assert set(names) & set(values), str(info.value)  # it names a field it was given


#: the refusals of a rule over several fields, or a validator's own (not a field's bounds)
RULES = [(c, kw) for c, kw in BAD if len(kw) > 1 or kw in ({"phi": 90.0}, {"phi": 270.0})]


@pytest.mark.parametrize(("command", "values"), RULES, ids=[_id(c, kw) for c, kw in RULES])
def test_a_rule_says_the_same_to_the_python_caller_and_on_the_command_line(
    command: str, values: dict, capsys
) -> None:
    with pytest.raises(ConfigError) as info:
        MODELS[command].checked(**values)
    names, words = str(info.value).split(": ", 1)
    assert run(_args(command, values)) == 2
    err = " ".join(capsys.readouterr().err.split())
    flags = {e.path[-1]: e.flag for e in field_table(MODELS[command]).values()}
    hint = "/".join(flags[n] for n in names.split("/"))
    assert f"Invalid value for '{hint}': {words}" in err, err


def test_a_range_of_one_value_and_the_bounds_themselves_are_accepted() -> None:
    assert NumericalParams(phi_min=1, phi_max=1, theta_min=359).cells == 31
    ExhaustiveParams(phi_min=359, phi_max=359, rho_min=100_000, rho_max=100_000, max_steps=10**8)
    ConvergenceParams(phi=359.5, cases=MAX_CASES, walks=1_000_000, walk_steps=100)
    GeometricParams(phis=(1e-9, 359.999), step=1e6)


def test_an_unknown_parameter_is_refused_with_the_known_ones() -> None:
    with pytest.raises(ConfigError, match="phi_mni: unknown parameter; known: phi_min"):
        NumericalParams.checked(phi_mni=3)
