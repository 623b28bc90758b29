"""The documentation's Python runs as written: every ```python block of the README and of
docs/ (in a scratch folder, on loopback), and the docstring examples (doctest). Each block
has its own check of what it produced, so a new block must say what it shows."""

from __future__ import annotations

import doctest
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def _readme(ns: dict) -> None:
    runs = ns["runs"]
    assert len(runs) == 2 * 50 and set(runs["config"]) == {0, 1}
    assert (runs["avg_distance_m"] > 0).all()
    d = ns["decision"]
    assert isinstance(d.move, bool) and d.indication in ("hot", "cold", None)


def _iot(ns: dict) -> None:
    assert ns["node"].url.startswith("http://127.0.0.1:")
    assert ns["node"].udp_address[0] == "127.0.0.1"
    assert ns["node"].admin_token  # a fresh database: the admin token is made on first start


def _reproduce(ns: dict) -> None:
    table = ns["table"]
    assert len(table) == 3 * 2 * 10  # SWS × σ × seeds
    assert Path("t.parquet").exists()


def _controller(ns: dict) -> None:
    d = ns["d"]
    assert isinstance(d.move, bool) and isinstance(d.heading, float)
    assert d.indication in ("hot", "cold", None)


def _world(ns: dict) -> None:
    tr = ns["trajectory"]
    assert len(tr) == 120
    # the robot never enters the wall x = 20 between y = 0 and 8 (radius 0.2 m)
    near = tr[(tr.robot_y < 8.0) & (tr.robot_x - 20.0).abs().lt(0.2)]
    assert near.empty


CHECKS = {
    ("README.md", 1): _readme,
    ("iot.md", 1): _iot,
    ("reproduce.md", 1): _reproduce,
    ("simulator.md", 1): _controller,
    ("world.md", 1): _world,
}


def _blocks() -> list:
    out = []
    for md in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for i, m in enumerate(BLOCK.finditer(md.read_text(encoding="utf-8")), start=1):
            out.append(pytest.param(md.name, i, m.group(1), id=f"{md.name}#{i}"))
    return out


def test_every_example_has_a_check() -> None:
    found = {(p.values[0], p.values[1]) for p in _blocks()}
    assert found == set(CHECKS)


@pytest.mark.parametrize(("doc", "index", "code"), _blocks())
def test_the_docs_python_examples_run(doc, index, code, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    if "keys.json" in code:  # the example reads the platforms' keys file an integrator has
        from hotcold.iot.keys import add_platform

        add_platform(tmp_path / "keys.json", "P1")
    ns: dict = {}
    try:
        exec(compile(code, f"{doc} example {index}", "exec"), ns)  # noqa: S102 - our own docs
        CHECKS[(doc, index)](ns)
    finally:
        node = ns.get("node")
        if node is not None and hasattr(node, "stop"):
            node.stop()  # stopping twice is harmless; a failed check must not leak the node


def _modules_with_examples() -> list[str]:
    src = ROOT / "src"
    return sorted(
        ".".join(p.relative_to(src).with_suffix("").parts)
        for p in (src / "hotcold").rglob("*.py")
        if ">>> " in p.read_text(encoding="utf-8")
    )


def test_docstring_examples_run() -> None:
    modules = _modules_with_examples()
    assert "hotcold.policies.controller" in modules
    attempted = 0
    for name in modules:
        result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
        assert result.failed == 0, name
        attempted += result.attempted
    assert attempted >= 5  # the controller's walk through Algorithm 1
