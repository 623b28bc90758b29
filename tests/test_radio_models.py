"""Radio models with a compiled mean RSS and inverse (issue 17, item 3): the built-in
``dual_slope`` and a measured-table model defined here, registered as a user's would be, are
checked against plain formulas written here, in the engine's readings, in the range and halt
threshold, through ``simulate`` and the command line; bad models are refused by name."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numba import njit

from hotcold import radio_models as rm
from hotcold.errors import ConfigError
from hotcold.radio import RadioConfig, pack_radio
from hotcold.radio_models import MAX_MODEL_PARAMS, RadioModel
from hotcold.sim import SimConfig, simulate

C = 299_792_458.0
GRID = np.geomspace(1e-3, 2000.0, 500)


# --- the reference formulas, written out plainly -------------------------------------------


def friis_1m(tx=0.0, g_tx=0.0, g_rx=2.0, f=2.4e9) -> float:
    """RSS at 1 m of free space [dBm]: P + G_tx + G_rx - 20·log10(4π·f/c)."""
    return tx + g_tx + g_rx - 20.0 * math.log10(4.0 * math.pi * f / C)


def dual_slope_reference(d, a, n1, d_b, n):
    """TGn's dual-slope form: exponent n1 to the breakpoint d_b, n beyond it."""
    d = np.maximum(np.asarray(d, dtype=float), 1e-3)
    near = a - 10 * n1 * np.log10(d)
    far = a - 10 * n1 * math.log10(d_b) - 10 * n * np.log10(d / d_b)
    return np.where(d <= d_b, near, far)


# --- the test-only model: a measured RSS-distance table, linear in log-distance -----------

KNOTS_M = (1.0, 5.0, 20.0, 80.0)
KNOTS_DBM = (-40.0, -52.0, -74.0, -88.0)


@njit(nogil=True, error_model="numpy")
def table_rss(params, d):
    """RSS interpolated linearly in log10(d) between 4 knots (params: 4 log10(d), 4 dBm),
    the end segments extended."""
    x = math.log10(d)
    i = 0
    while i < 2 and x > params[i + 1]:
        i += 1
    t = (x - params[i]) / (params[i + 1] - params[i])
    return params[4 + i] + t * (params[5 + i] - params[4 + i])


@njit(nogil=True, error_model="numpy")
def table_distance(params, rss):
    i = 0
    while i < 2 and rss < params[5 + i]:
        i += 1
    t = (rss - params[4 + i]) / (params[5 + i] - params[4 + i])
    return 10.0 ** (params[i] + t * (params[i + 1] - params[i]))


def table_pack(cfg, tx_power_dbm, tx_gain_dbi, frequency_hz):
    # the table was measured at 0 dBm: a stronger transmitter shifts it
    shift = tx_power_dbm + tx_gain_dbi
    return [math.log10(d) for d in KNOTS_M] + [r + shift for r in KNOTS_DBM]


def table_link(cfg, tx_power_dbm, tx_gain_dbi, frequency_hz):
    # the log-distance approximation: the line through the first and last knots
    slope = (KNOTS_DBM[0] - KNOTS_DBM[-1]) / math.log10(KNOTS_M[-1])
    return KNOTS_DBM[0] + tx_power_dbm + tx_gain_dbi, slope


def table_reference(d, shift=0.0):
    return np.interp(np.log10(np.maximum(d, 1e-3)), np.log10(KNOTS_M), KNOTS_DBM) + shift


TABLE = RadioModel(
    "measured_table_test",
    "a measured table (test)",
    table_link,
    mean_rss=table_rss,
    distance=table_distance,
    pack=table_pack,
    n_params=8,
)


@pytest.fixture
def table_model():
    model = rm.register_radio_model(TABLE)
    yield model
    rm.unregister_radio_model(model.name)


def _params(cfg: RadioConfig) -> np.ndarray:
    return pack_radio(cfg)["model_params"]


# --- the compiled functions against the formulas ------------------------------------------


@pytest.mark.parametrize("n", [2.8, 3.5])
def test_dual_slope_compiled_mean_and_inverse_are_the_formula(n) -> None:
    cfg = RadioConfig(model="dual_slope", path_loss_exponent=n)
    mean, inverse = rm.RADIO_MODELS["dual_slope"].kernels()
    p = _params(cfg)
    a = friis_1m()
    assert p[:4].tolist() == pytest.approx([a, 20.0, 5.0, 10 * n], rel=1e-13)
    assert not p[4:].any()
    got = np.array([mean(p, d) for d in GRID])
    np.testing.assert_allclose(got, dual_slope_reference(GRID, a, 2.0, 5.0, n), rtol=0, atol=1e-10)
    back = np.array([inverse(p, r) for r in got])
    np.testing.assert_allclose(back, GRID, rtol=1e-12)
    # continuous at the breakpoint, and its log-distance approximation is the far segment
    assert mean(p, 5.0) == pytest.approx(a - 20 * math.log10(5.0), abs=1e-12)
    lb = cfg.link_budget()
    far = GRID[GRID > 5.0]
    np.testing.assert_allclose(
        lb.intercept_dbm - lb.slope_db * np.log10(far),
        dual_slope_reference(far, a, 2.0, 5.0, n),
        atol=1e-10,
    )


def test_the_table_models_compiled_mean_and_inverse_are_the_formula(table_model) -> None:
    for tx in (0.0, 6.0):
        p = _params(RadioConfig(model=table_model.name, tx_power_dbm=tx))
        got = np.array([table_rss(p, d) for d in GRID[GRID >= 1e-3]])
        np.testing.assert_allclose(got[(GRID >= 1) & (GRID <= 80)],
                                   table_reference(GRID[(GRID >= 1) & (GRID <= 80)], tx),
                                   atol=1e-10)  # fmt: skip
        back = np.array([table_distance(p, r) for r in got])
        np.testing.assert_allclose(back, GRID, rtol=1e-10)


def test_the_range_and_halt_threshold_read_the_model(table_model) -> None:
    a = friis_1m()
    lb = RadioConfig(model="dual_slope").link_budget()
    # RSS(R) = sensitivity beyond the breakpoint: R = d_b·10^((RSS(d_b) + 94) / 28)
    at_b = a - 20 * math.log10(5.0)
    assert lb.range_m == pytest.approx(5.0 * 10 ** ((at_b + 94.0) / 28.0), rel=1e-12)
    assert lb.halt_threshold_dbm(3.0) == pytest.approx(a - 20 * math.log10(3.0), abs=1e-12)
    assert lb.rss_dbm(np.array([1.0, 50.0])) == pytest.approx(
        dual_slope_reference([1.0, 50.0], a, 2.0, 5.0, 2.8), abs=1e-12
    )
    # the log-distance line would say otherwise (the approximation followers invert)
    line = 10 ** ((lb.intercept_dbm + 94.0) / lb.slope_db)
    assert line == pytest.approx(lb.range_m)  # exact beyond the breakpoint ...
    assert lb.intercept_dbm - lb.slope_db * math.log10(3.0) != pytest.approx(
        lb.halt_threshold_dbm(3.0)
    )  # ... but not inside it
    # the table: range where the table crosses -94 dBm (the last segment extended)
    tl = RadioConfig(model=table_model.name).link_budget()
    slope = (KNOTS_DBM[3] - KNOTS_DBM[2]) / math.log10(KNOTS_M[3] / KNOTS_M[2])
    expect = 80.0 * 10 ** ((-94.0 - KNOTS_DBM[3]) / slope)
    assert tl.range_m == pytest.approx(expect, rel=1e-12)
    assert tl.halt_threshold_dbm(3.0) == pytest.approx(table_reference(3.0), abs=1e-12)
    # where the engine and the followers read them: the metrics' range, the halt threshold
    from hotcold.sim.engine import PackedWorld

    for name, link in (("dual_slope", lb), (table_model.name, tl)):
        cfg = SimConfig.paper(radio={"model": name}, policy={"halt_distance_m": 3.0})
        w = PackedWorld([cfg], [0])
        assert w.metrics["range_m"][0] == link.range_m
        assert w.policy["halt_dbm"][0] == link.halt_threshold_dbm(3.0)
        assert w.radio_model == name


def test_a_compiled_models_readings_are_its_mean_rss_at_the_true_distance(table_model) -> None:
    cfgs = [
        SimConfig.paper(cycles=600, radio={"model": "dual_slope"}),
        SimConfig.paper(cycles=600, radio={"model": table_model.name, "tx_power_dbm": 3.0}),
    ]
    refs = [
        lambda d: dual_slope_reference(d, friis_1m(), 2.0, 5.0, 2.8),
        lambda d: table_reference(d, 3.0),
    ]
    for cfg, ref in zip(cfgs, refs, strict=True):
        res = simulate([cfg], [1, 2], trajectories=[(0, 1), (0, 2)], trajectory_tables=False)
        for seed in (1, 2):
            tr = res.trajectories[(0, seed)]
            d = tr["distance_m"]
            rss = tr["rssi_dbm"]
            mean = ref(d)
            lost = mean < cfg.radio.sensitivity_dbm
            assert np.array_equal(np.isnan(rss), lost)
            keep = ~lost & (d <= 80)  # the table's reference is np.interp inside its knots
            np.testing.assert_allclose(rss[keep], mean[keep], rtol=0, atol=1e-9)
            # and exactly what LinkBudget says (the same compiled function)
            assert np.array_equal(rss[~lost], cfg.radio.link_budget().rss_dbm(d[~lost]))


def test_compiled_models_run_end_to_end_beside_log_distance_ones(table_model) -> None:
    from hotcold.sim.engine import _block_key

    paper = SimConfig.paper(cycles=300, policy={"estimator": "median", "sws": 4})
    ref = paper.with_(radio={"model": "reference"})
    dual = paper.with_(radio={"model": "dual_slope", "sigma_db": 2.0})
    table = paper.with_(radio={"model": table_model.name, "sigma_db": 2.0})
    # log-distance models share a block (and a kernel); compiled ones have their own
    assert _block_key(paper) == _block_key(ref)
    assert len({_block_key(c) for c in (paper, dual, table)}) == 3
    together = simulate([paper, dual, table, ref], range(1, 5))
    for i, cfg in enumerate((paper, dual, table, ref)):
        alone = simulate([cfg], range(1, 5))
        rows = together.columns["config"] == i
        for col in ("avg_distance_m", "cycles_in_range", "cycles_in_halt", "decisions"):
            assert np.array_equal(together.columns[col][rows], alone.columns[col]), (i, col)
    # the model changes the runs
    assert not np.array_equal(
        together.columns["avg_distance_m"][together.columns["config"] == 1],
        together.columns["avg_distance_m"][together.columns["config"] == 2],
    )


def test_a_follower_that_assumes_a_link_budget_gets_the_log_distance_approximation() -> None:
    from hotcold.policies.follower import pack_policy

    cfg = SimConfig.paper(radio={"model": "dual_slope"}, policy={"name": "trilateration"})
    link = cfg.radio.link_budget()
    p = pack_policy(cfg.policy, link)
    assert p["intercept_dbm"] == link.intercept_dbm and p["slope_db"] == link.slope_db
    intercept, slope = rm.RADIO_MODELS["dual_slope"].link(
        cfg.radio, cfg.radio.tx_power_dbm, cfg.radio.tx_gain_dbi, cfg.radio.frequency_hz
    )
    assert (link.intercept_dbm, link.slope_db) == (intercept, slope)


def test_log_distance_blocks_keep_their_generated_kernel() -> None:
    from hotcold.policies import codegen
    from hotcold.policies.follower import get_follower

    spec = get_follower("hotcold")
    plain = codegen.loop_module(spec, False)
    assert "radio_sample" not in Path(plain.__file__).read_text()
    assert codegen.kernel_module(spec, {True}) is codegen.kernel_module(spec, {True}, None)
    dual = codegen.loop_module(spec, False, "dual_slope")
    assert dual is not plain
    assert "radio_sample('dual_slope')" in Path(dual.__file__).read_text()
    # each model's bound copy of the stage has a name of its own (codegen.bind's owner)
    assert codegen.radio_sample("dual_slope").py_func.__qualname__ == "sample__radio_dual_slope"
    assert codegen.radio_sample("dual_slope") is codegen.radio_sample("dual_slope")


def test_the_follow_worlds_readings_use_the_model() -> None:
    from hotcold.runtime.adapters.sim import SimWorld

    class Clock:
        def now(self) -> float:
            return 0.0

    cfg = SimConfig.paper(radio={"model": "dual_slope"})
    world = SimWorld(cfg, 4, Clock())
    value, ok = world.reading(0)
    d = world.distance(0.0)
    assert ok and value == pytest.approx(
        float(dual_slope_reference(d, friis_1m(), 2.0, 5.0, 2.8)), abs=1e-9
    )


def test_the_gym_environment_refuses_a_compiled_model() -> None:
    pytest.importorskip("gymnasium")
    from hotcold.gym.world import EnvWorld

    cfg = SimConfig.paper(radio={"model": "dual_slope"})
    with pytest.raises(ConfigError, match="log-distance radio models only"):
        EnvWorld(cfg, 1, window=4, halt_bonus=0.0)


# --- registration: names, choices, bad models ---------------------------------------------


def test_models_are_chosen_by_name_and_listed(table_model) -> None:
    from pydantic import ValidationError

    from hotcold.fields import field_at

    assert {"paper", "reference", "dual_slope", table_model.name} <= set(
        field_at("radio-model").choices()
    )
    with pytest.raises(ValidationError, match="did you mean 'dual_slope'"):
        RadioConfig(model="dual_slop")
    link = RadioConfig(model=table_model.name).link_budget()
    assert link.model is table_model
    import pickle

    back = pickle.loads(pickle.dumps(link))
    assert back.range_m == link.range_m and back.params == link.params


def test_unregistering_forgets_the_model() -> None:
    from pydantic import ValidationError

    rm.register_radio_model(TABLE)
    rm.unregister_radio_model(TABLE.name)
    assert TABLE.name not in rm.RADIO_MODELS
    with pytest.raises(ValidationError, match="unknown radio model"):
        RadioConfig(model=TABLE.name)
    with pytest.raises(ConfigError, match="built in"):
        rm.unregister_radio_model("dual_slope")


def _bad(**change) -> RadioModel:
    fields = dict(
        name="bad_model",
        description="",
        link=table_link,
        mean_rss=table_rss,
        distance=table_distance,
        pack=table_pack,
        n_params=8,
    )
    fields.update(change)
    return RadioModel(**fields)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"mean_rss": table_rss.py_func}, "mean_rss must be a numba @njit function"),
        ({"distance": lambda p, r: 1.0}, "distance must be a numba @njit function"),
        ({"pack": None}, r"needs mean_rss, distance and pack \(missing: pack\)"),
        ({"distance": None, "pack": None}, r"missing: distance, pack"),
        ({"n_params": 0}, r"n_params must be an integer in \[1, 8\], got 0"),
        ({"n_params": MAX_MODEL_PARAMS + 1}, r"n_params must be an integer in \[1, 8\]"),
        ({"mean_rss": "no_colon"}, "expected 'module:attribute'"),
        ({"mean_rss": None, "distance": None, "pack": None, "n_params": 2}, "n_params without"),
        ({"link": None}, "link must be a function"),
    ],
)
def test_a_bad_model_is_refused_when_registered(change, message) -> None:
    with pytest.raises(ConfigError, match=message):
        rm.register_radio_model(_bad(**change))
    assert "bad_model" not in rm.RADIO_MODELS


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"pack": lambda *a: [1.0, 2.0, 3.0]}, "pack returned 3 parameters, n_params says 8"),
        ({"pack": lambda *a: [0.0] * 7 + [float("nan")]}, r"non-finite parameters at \[7\]"),
        ({"pack": lambda *a: [0.0] * 7 + [math.inf]}, "non-finite"),
        ({"pack": lambda *a: None}, "pack must return a sequence of floats"),
        ({"mean_rss": "hotcold.radio_kernels:nothing_here"}, "mean_rss .* not found"),
    ],
)
def test_a_bad_model_is_refused_when_used(change, message) -> None:
    model = rm.register_radio_model(_bad(**change))
    try:
        with pytest.raises(ConfigError, match=message):
            RadioConfig(model="bad_model").link_budget().range_m  # noqa: B018
        with pytest.raises(ConfigError, match=message):
            simulate(SimConfig.paper(cycles=10, radio={"model": "bad_model"}), [1])
    finally:
        rm.unregister_radio_model(model.name)


def test_radio_models_stays_free_of_numba_and_numpy() -> None:
    code = (
        "import sys, hotcold.radio_models as m, hotcold.radio_config; "
        "assert 'dual_slope' in m.RADIO_MODELS; "
        "print(sorted(k for k in ('numba', 'numpy') if k in sys.modules))"
    )
    env = dict(os.environ)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    # radio_config imports numpy (LinkBudget); radio_models alone imports neither
    code2 = code.replace(", hotcold.radio_config", "")
    out = subprocess.run([sys.executable, "-c", code2], capture_output=True, text=True, env=env)
    assert out.returncode == 0 and out.stdout.strip() == "[]", out.stdout + out.stderr


# --- the command line -----------------------------------------------------------------------


def test_the_command_line_runs_a_registered_model(table_model) -> None:
    from typer.testing import CliRunner

    from hotcold.cli import app

    res = CliRunner().invoke(
        app,
        ["simulate", "--radio-model", table_model.name, "--cycles", "200", "--runs", "2",
         "--json"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    link = RadioConfig(model=table_model.name).link_budget()
    assert doc["params"]["radio"]["model"] == table_model.name
    assert doc["params"]["range_m"] == link.range_m
    assert doc["params"]["halt_threshold_dbm"] == link.halt_threshold_dbm(3.0)
    res = CliRunner().invoke(app, ["simulate", "--radio-model", "dual_slop", "--runs", "1"])
    assert res.exit_code == 2 and "--radio-model" in res.output
    assert "did you mean 'dual_slope'" in res.output


@pytest.mark.subprocess
def test_a_model_registered_by_a_policy_module_runs_from_the_command_line(tmp_path) -> None:
    module = tmp_path / "my_radio.py"
    module.write_text(
        "from hotcold.radio_models import dual_slope_model, register_radio_model\n"
        "register_radio_model(dual_slope_model('dual_slope_10m', 'breakpoint at 10 m',"
        " breakpoint_m=10.0))\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "HOTCOLD_POLICY_MODULES"}
    args = [
        *(sys.executable, "-m", "hotcold", "simulate", "--policy-module", str(module)),
        *("--radio-model", "dual_slope_10m", "--cycles", "200", "--runs", "2", "--json"),
    ]
    out = subprocess.run(args, capture_output=True, text=True, env=env, timeout=900)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    a = friis_1m()
    at_b = a - 20.0
    got = doc["params"]
    assert got["radio"]["model"] == "dual_slope_10m"
    assert got["range_m"] == pytest.approx(10.0 * 10 ** ((at_b + 94.0) / 28.0), rel=1e-12)
    assert got["halt_threshold_dbm"] == pytest.approx(a - 20 * math.log10(3.0), abs=1e-12)
    helped = subprocess.run(
        [sys.executable, "-m", "hotcold", "simulate", "--help"],
        capture_output=True, text=True, env=env, timeout=300,
    )  # fmt: skip
    assert "dual_slope" in " ".join(helped.stdout.split())
