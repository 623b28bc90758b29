"""The documentation's Python runs as written: every ```python block of the README and of
docs/, and every numbered script of examples/ (in a scratch folder, on loopback), and the
docstring examples (doctest). Each block and script has its own check of what it produced,
so a new one must say what it shows."""

from __future__ import annotations

import ast
import doctest
import importlib
import re
import runpy
import sys
from pathlib import Path

import matplotlib.image as mpimg
import pandas as pd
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


def _gym(ns: dict) -> None:
    info = ns["info"]
    assert ns["truncated"] and info["cycle"] == 200
    # the return is minus the distances the KPI averages, one cycle later: they differ by
    # (d_200 - d_0) / 200, and a distance changes by at most 1.5 m a cycle (robot 1 m + target
    # 0.5 m)
    assert ns["kpi"] > 0 and abs(-ns["total"] / 200 - ns["kpi"]) <= 1.5
    assert ns["batch"]["rssi_dbm"].shape == (64, 16) and ns["rewards"].shape == (64,)
    assert (ns["rewards"] < 0).all()


CHECKS = {
    ("README.md", 1): _readme,
    ("gym.md", 1): _gym,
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
    ns: dict = {"__name__": "__main__"}  # as a script runs it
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


def _numbers(text: str) -> list[float]:
    return [float(x) for x in re.findall(r"[-+]?\d+\.\d+", text)]


def _example_1(out: str) -> None:
    hc, tri = (_numbers(line)[0] for line in out.splitlines()[1:3])
    diff, lo, hi = _numbers(out.splitlines()[3])
    assert abs(diff - (hc - tri)) <= 0.011  # printed to 2 decimals
    assert lo < diff < hi


def _example_2(out: str) -> None:
    table = pd.read_parquet("sweep.parquet")
    assert len(table) == 3 * 4 * 20 and f"{len(table)} runs in sweep.parquet" in out
    image = mpimg.imread("sweep.png")
    assert image.shape[0] > 300 and image.shape[1] > 500  # 6 x 4 in at 120 dpi
    # the printed means are the table's
    mean = table.groupby(["sws", "sigma_db"])["avg_distance_m"].mean()
    assert f"{mean[(4, 2.0)]:.2f}" in out


def _example_3(out: str) -> None:
    assert "stopped after 120 s: duration" in out
    assert "readings 240, lost 0" in out  # one reading per 0.5 s broadcast
    commands = ast.literal_eval(re.search(r"drive commands: (\{.*?\})", out).group(1))
    assert commands["rotate"] >= 1 and commands["forward"] >= 1 and commands["stop"] >= 1


def _example_4(out: str) -> None:
    assert "sent 10 packets; the node stored 10" in out
    assert "position prone" in out  # the fall at 0.5 s
    assert "may not ingest: HTTP 403" in out


def _example_5(out: str) -> None:
    lines = out.splitlines()
    hc, mine = _numbers(lines[1])[0], _numbers(lines[2])[0]
    diff, half = _numbers(lines[3])
    assert abs(diff - (mine - hc)) <= 0.011  # printed to 2 decimals
    assert half > 0
    decisions = ast.literal_eval(lines[4].removeprefix("Controller: "))
    assert len(decisions) == 6 and decisions[-1][2] is True  # -30 dBm: halted


def _example_6(out: str) -> None:
    import json

    from hotcold.experiments.learn import HELD_OUT_CONDITIONS
    from hotcold.policies.optimised import OptimisedConfig

    record = json.loads(Path("optimised.json").read_text())
    OptimisedConfig(**record["options"])  # valid options of the follower
    assert "wrote optimised.json" in out
    assert record["training"]["fitness_m"] <= record["training"]["start_fitness_m"]
    assert [h["generation"] for h in record["training"]["history"]] == [1, 2]
    rows = record["held_out"]
    assert len(rows) == len(HELD_OUT_CONDITIONS)
    printed = [_numbers(line)[-2] for line in out.splitlines() if " diff " in line]
    assert printed == [round(r["minus_hotcold_m"], 2) for r in rows]


EXAMPLE_CHECKS = {
    "01_compare_followers.py": _example_1,
    "02_sweep_and_figure.py": _example_2,
    "03_your_robot.py": _example_3,
    "04_sensor_node.py": _example_4,
    "05_your_follower.py": _example_5,
    "06_learn_a_follower.py": _example_6,
}
#: the command-line arguments of an example run here (a short training: the check is of what
#: it writes, not of how good it is)
EXAMPLE_ARGS = {
    "06_learn_a_follower.py": [
        *("--generations", "2", "--popsize", "4", "--seeds", "2", "--cycles", "100"),
        *("--held-out-seeds", "3", "--out", "optimised.json"),
    ],
}
EXAMPLES = sorted((ROOT / "examples").glob("[0-9][0-9]_*.py"))


def test_every_numbered_example_has_a_check() -> None:
    assert {p.name for p in EXAMPLES} == set(EXAMPLE_CHECKS)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_the_numbered_examples_run(path, tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", [str(path), *EXAMPLE_ARGS.get(path.name, [])])
    try:
        runpy.run_path(str(path), run_name="__main__")
    except SystemExit as exc:  # an example whose main returns its exit status
        assert exc.code in (0, None), exc
    EXAMPLE_CHECKS[path.name](capsys.readouterr().out)
