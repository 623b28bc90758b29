"""`hotcold policies`: the followers that can be used, and each one's options (read from
their pydantic fields: description, default, bounds), and the options every command uses to
name a follower, load a user's follower and set its options."""

from __future__ import annotations

import json
import math
from typing import Annotated, Any

import typer

__all__ = [
    "PolicyModuleOption",
    "PolicyOptionOption",
    "app",
    "describe_field",
    "load_modules",
    "parse_policy_options",
]

app = typer.Typer(
    no_args_is_help=True, help="The followers (policies) and their options, from the registry."
)

#: ``--policy-module``: a user's follower, by file or module (repeatable)
PolicyModuleOption = Annotated[
    list[str] | None,
    typer.Option(
        "--policy-module",
        help="A Python file (or module) that registers followers "
        "(hotcold.policies.register_follower); repeatable. Child processes load it too.",
    ),
]
#: ``--policy-option KEY=VALUE``: one of the follower's own options (repeatable)
PolicyOptionOption = Annotated[
    list[str] | None,
    typer.Option(
        "--policy-option",
        "-O",
        help="KEY=VALUE: set one of the follower's options (hotcold policies show NAME "
        "lists them); the value is read as JSON, else as text; repeatable.",
    ),
]


def load_modules(modules: list[str] | None) -> None:
    """Load the ``--policy-module`` files; a bad one is a usage error naming it."""
    from hotcold.errors import ConfigError
    from hotcold.policies.follower import load_policy_module

    for item in modules or []:
        try:
            load_policy_module(item)
        except ConfigError as exc:
            raise typer.BadParameter(str(exc), param_hint="--policy-module") from None


def parse_policy_options(items: list[str] | None) -> dict[str, Any]:
    """``KEY=VALUE`` pairs as a mapping (values as JSON where they parse, else text)."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key.isidentifier():
            raise typer.BadParameter(
                f"{item!r}: expected KEY=VALUE with KEY an option name", param_hint="-O"
            )
        if key in out:
            raise typer.BadParameter(f"{key!r} is given twice", param_hint="-O")
        try:
            value = json.loads(text)
        except ValueError:
            value = text
        if isinstance(value, float) and not math.isfinite(value):
            raise typer.BadParameter(f"{key}: {text!r} is not a finite number", param_hint="-O")
        out[key] = value
    return out


def describe_field(info) -> tuple[str, str, str]:
    """``(type, default, bounds)`` of a pydantic field, as a user reads them."""
    import annotated_types as at

    ann = info.annotation
    kind = getattr(ann, "__name__", None) or str(ann).replace("typing.", "")
    args = getattr(ann, "__args__", None)
    if args and all(isinstance(a, str) for a in args):  # a Literal
        kind = "|".join(args)
    bounds = []
    for m in info.metadata:
        for cls, attr, sym in ((at.Ge, "ge", ">="), (at.Gt, "gt", ">"), (at.Le, "le", "<="),
                               (at.Lt, "lt", "<")):  # fmt: skip
            if isinstance(m, cls):
                bounds.append(f"{sym} {getattr(m, attr)}")
    default = info.default
    return kind, "—" if default is None else repr(default), ", ".join(bounds)


@app.command("list")
def list_followers(modules: PolicyModuleOption = None) -> None:
    """List every follower that can be used (built-in, installed or loaded)."""
    from rich.console import Console
    from rich.table import Table

    from hotcold.policies.follower import registered_followers

    load_modules(modules)
    table = Table(title="followers (hotcold policies show NAME lists a follower's options)")
    table.add_column("name")
    table.add_column("from")
    table.add_column("what it does")
    for name, spec in registered_followers().items():
        table.add_row(name, getattr(spec.step, "py_func", spec.step).__module__, spec.summary)
    Console().print(table)


@app.command("show")
def show(
    name: Annotated[
        str, typer.Argument(metavar="NAME", help="The follower (hotcold policies list).")
    ],
    modules: PolicyModuleOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Show a follower's options: name, type, default, bounds and meaning."""
    from rich.console import Console
    from rich.table import Table

    from hotcold.errors import ConfigError
    from hotcold.fields import unit_of
    from hotcold.policies.follower import PolicyConfig, get_follower

    load_modules(modules)
    try:
        spec = get_follower(name)
    except ConfigError as exc:
        raise typer.BadParameter(str(exc), param_hint="NAME") from None
    shared = set(PolicyConfig.model_fields)
    rows = []
    for key, info in spec.options.model_fields.items():
        if key == "name":
            continue
        kind, default, bounds = describe_field(info)
        rows.append(
            {
                "option": key,
                "type": kind,
                "default": default,
                "bounds": bounds,
                "unit": unit_of(info) or "",
                "shared": key in shared,
                "description": info.description or "",
            }
        )
    if as_json:
        typer.echo(json.dumps({"name": spec.name, "summary": spec.summary, "options": rows}))
        return
    table = Table(title=f"{spec.name}: {spec.summary}", caption="* shared by every follower")
    for col in ("option", "type", "default", "bounds", "unit", "description"):
        table.add_column(col)
    for r in rows:
        table.add_row(
            r["option"] + (" *" if r["shared"] else ""),
            r["type"],
            r["default"],
            r["bounds"],
            r["unit"],
            r["description"],
        )
    Console().print(table)
    Console().print(
        f"set with: hotcold simulate --policy {spec.name} -O KEY=VALUE, or in a config "
        f"file's [policy] table (name = {json.dumps(spec.name)})"
    )
