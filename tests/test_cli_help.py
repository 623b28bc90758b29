"""Every command's help, walked over the whole command tree: units and ranges on every
numeric option, usage lines that name arguments as placeholders, and plurals right."""

from __future__ import annotations

import re

import pytest
import typer
from typer.testing import CliRunner

from hotcold.cli import app

ROOT = typer.main.get_command(app)

#: a unit, a range or a bound, as the help texts write them
UNIT_OR_RANGE = re.compile(
    r"\b(deg|dB|dBm|m|s|ms|km/h|Hz|%|cycles?|steps?|seeds?|runs?|robot steps|bytes|MB|"
    r"periods?|packets?|items?|readings?|particles?|workers?|threads?|settings?|conditions?)\b"
    r"|\d\s*(-|–)\s*\d|>=|<=|\bat (least|most)\b|\bin \(|\bin \["
)


def commands(cmd=ROOT, path=("hotcold",)):
    yield path, cmd
    for name, sub in sorted((getattr(cmd, "commands", None) or {}).items()):
        yield from commands(sub, (*path, name))


ALL = list(commands())


def numeric(param) -> bool:
    return type(param.type).__name__ in {"IntParamType", "FloatParamType", "IntRange", "FloatRange"}


@pytest.mark.parametrize(("path", "cmd"), ALL, ids=[" ".join(p) for p, _ in ALL])
def test_every_numeric_option_states_its_unit_or_range(path, cmd) -> None:
    missing = [
        p.opts[0]
        for p in cmd.params
        if numeric(p)
        and "Range" not in type(p.type).__name__  # click prints the range itself
        and not UNIT_OR_RANGE.search(getattr(p, "help", None) or "")
    ]
    assert missing == [], f"{' '.join(path)}: no unit or range in the help of {missing}"


@pytest.mark.parametrize(("path", "cmd"), ALL, ids=[" ".join(p) for p, _ in ALL])
def test_help_names_arguments_as_placeholders_and_says_plurals_right(path, cmd) -> None:
    res = CliRunner().invoke(app, [*path[1:], "--help"], terminal_width=100)
    assert res.exit_code == 0, res.output
    usage = res.output.splitlines()[0]
    assert usage.startswith("Usage: " + " ".join(path)), usage
    # arguments as placeholders (KEY_FILE), never a parameter's internal name (key_file)
    assert not re.search(r"\{[a-z_]+\}", usage), usage
    # "1 periods", "1 conditions": a count of one with a plural noun
    assert not re.search(r"(?<![\d.,])1 (?!of\b)[a-z]+s\b(?! per)", res.output), res.output
