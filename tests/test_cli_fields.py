"""The command line's options come from the configuration's fields (hotcold.fields): every
option of simulate, sweep and tune either sets a field, and then shows that field's unit,
range and default and refuses what the field refuses, naming the option, or is one of the
options that are not configuration (runs, seeds, outputs, ...). Radio models are registered
entries usable by name."""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
import pytest
import typer
from pydantic import TypeAdapter, ValidationError
from typer.testing import CliRunner

from field_helpers import values_beyond
from hotcold.cli import app
from hotcold.fields import field_table, format_number

ROOT = typer.main.get_command(app)

#: the options of each command that set no configuration field
NOT_FIELDS = {
    "simulate": {"policy-module", "policy-option", "runs", "seed", "radio", "config", "json"},
    "sweep": {
        "out", "grid", "preset", "policy", "policy-module", "policy-option", "seeds", "first-seed",
        "scheduler", "workers", "seed-block", "progress", "crash-after",
    },
    "tune": {
        "out", "preset", "config", "seeds", "first-seed", "metric", "halving", "scheduler",
        "workers", "progress",
    },
}  # fmt: skip


def _options(command: str):
    for p in ROOT.commands[command].params:
        if p.param_type_name == "option":
            yield p.opts[0].removeprefix("--"), p


def _bounds_text(info) -> str:
    """The range a field's constraints allow, written out here from its metadata."""
    lo = hi = None
    left, right = "[", "]"
    for m in info.metadata:
        if getattr(m, "ge", None) is not None:
            lo = m.ge
        if getattr(m, "gt", None) is not None:
            lo, left = m.gt, "("
        if getattr(m, "le", None) is not None:
            hi = m.le
        if getattr(m, "lt", None) is not None:
            hi, right = m.lt, ")"
    return lo, hi, left, right


@pytest.mark.parametrize("command", ["simulate", "sweep", "tune"])
def test_every_option_is_a_field_or_named_as_none(command: str) -> None:
    table = field_table()
    for name, param in _options(command):
        if name in NOT_FIELDS[command]:
            continue
        assert name in table, f"{command} --{name} sets no field and is not listed as such"
        entry = table[name]
        text = " ".join((param.help or "").split())
        assert entry.description[:20].lower() in text.lower(), (name, text)
        if entry.unit:
            assert f"[{entry.unit}]" in text, (name, text)
        lo, hi, left, right = _bounds_text(entry.info)
        if lo is not None and hi is not None:
            written = f"{left}{format_number(lo)}, {format_number(hi)}{right}"
            assert written in text, (name, text)
        elif lo is not None or hi is not None:
            assert entry.range_text() in text, (name, text)
        if entry.fixed_choices() and command == "simulate":
            assert set(param.type.choices) <= set(entry.choices()), name


def test_the_field_table_says_where_each_option_goes() -> None:
    t = field_table()
    expect = {
        "sigma": "radio.sigma_db",
        "radio-model": "radio.model",
        "robot-speed": "robot.speed_kmh",
        "target-speed": "mobility.speed_kmh",
        "turn-cycles": "robot.turn_cycles",
        "mobility": "mobility.model",
        "cycles": "cycles",
        "policy": "policy.name",
        "sws": "policy.sws",
        "phi": "policy.phi_deg",
        "estimator": "policy.estimator",
        "kalman-r": "policy.kalman_r",
        "variant": "policy.variant",
        "halt-distance": "policy.halt_distance_m",
        "on-signal-loss": "policy.on_signal_loss",
    }
    assert {k: v.key for k, v in t.items()} == expect
    # known values of the fields, as the help shows them
    assert t["sigma"].help() == "Shadowing σ [dB], in [0, 50]."
    assert t["phi"].range_text() == "in (0, 360)"
    assert t["sws"].range_text() == "in [1, 1000]"
    assert t["kalman-r"].range_text() == "in (0, 1e6]"
    assert t["sws"].int_bounds() == (1, 1000)


SIMULATE_NUMERIC = [
    (name, value)
    for name, entry in field_table().items()
    if entry.kind in (int, float)
    for value in values_beyond(entry)
]


@pytest.mark.parametrize(("name", "value"), SIMULATE_NUMERIC)
def test_simulate_refuses_what_the_field_refuses_naming_the_option(name, value) -> None:
    entry = field_table()[name]
    # the field refuses it too (one source of the bounds)
    with pytest.raises(ValidationError):
        _validate(entry, value)
    text = str(int(value)) if entry.kind is int else repr(float(value))
    res = CliRunner().invoke(app, ["simulate", f"--{name}", text], terminal_width=200)
    assert res.exit_code == 2, res.output
    assert f"--{name}" in res.output


def _validate(entry, value) -> None:
    TypeAdapter(Annotated[entry.kind, *entry.info.metadata]).validate_python(value)


@pytest.mark.parametrize("command", ["sweep", "tune"])
def test_an_axis_value_out_of_its_field_is_refused_naming_the_option(command, tmp_path) -> None:
    out = tmp_path / ("o.csv")
    res = CliRunner().invoke(app, [command, "--out", str(out), "--sigma", "0,51"])
    assert res.exit_code == 2, res.output
    assert "--sigma" in res.output and not out.exists()


def test_a_followers_option_error_names_it_as_given() -> None:
    from hotcold.cli.field_options import hint_for

    assert hint_for(["policy.window"], own={"window": 0}) == "-O window"
    assert hint_for(["radio.sigma_db", "policy.sws"]) == "--sigma/--sws"
    assert hint_for(["arena.width_m"], default="--config") == "--config"


# --- radio models ------------------------------------------------------------------------


def test_the_built_in_radio_models_are_the_reference_formulas() -> None:
    from hotcold.radio import RadioConfig

    c = 299_792_458.0
    for n, f, tx, g, rx in [(2.8, 2.4e9, 0.0, 0.0, 2.0), (3.3, 868e6, 10.0, 1.5, -1.0)]:
        base = dict(path_loss_exponent=n, frequency_hz=f, tx_power_dbm=tx, tx_gain_dbi=g)
        paper = RadioConfig(model="paper", rx_gain_dbi=rx, **base).link_budget()
        ref = RadioConfig(model="reference", rx_gain_dbi=rx, **base).link_budget()
        gains = tx + g + rx
        # eq. 2 at 1 m, and the published simulator's budget, as written in their sources
        assert paper.intercept_dbm == gains - (
            20 * math.log10(f) + 20 * math.log10(4 * math.pi / c)
        )
        assert ref.intercept_dbm == gains - (n / 2) * 20 * math.log10(f) + (n / 2) * 147.55
        assert paper.slope_db == ref.slope_db == 10 * n


@pytest.fixture
def shifted_model():
    """A registered model: the paper's link budget of a transmitter 3 dB stronger."""
    from hotcold import radio_models as rm

    def link(cfg, tx_power_dbm, tx_gain_dbi, frequency_hz):
        return rm.RADIO_MODELS["paper"].link(cfg, tx_power_dbm + 3.0, tx_gain_dbi, frequency_hz)

    model = rm.register_radio_model(rm.RadioModel("paper_plus_3db", "a test model", link))
    yield model
    rm.unregister_radio_model(model.name)
    assert "paper_plus_3db" not in rm.RADIO_MODELS


def test_a_registered_radio_model_is_usable_by_name(shifted_model) -> None:
    from hotcold.experiments.grid import Grid
    from hotcold.fields import field_at
    from hotcold.radio import RadioConfig, pack_radio
    from hotcold.sim import SimConfig

    assert "paper_plus_3db" in field_at("radio-model").choices()
    cfg = SimConfig.paper(radio={"model": "paper_plus_3db"})
    same = SimConfig.paper(radio={"tx_power_dbm": 3.0})
    a, b = pack_radio(cfg.radio), pack_radio(same.radio)
    assert a["intercept_dbm"] == b["intercept_dbm"] and a["slope_db"] == b["slope_db"]
    # interferers' link budgets go through the model too
    on = {"interference": {"enabled": True}, "frequency_hz": 2.437e9}  # in Wi-Fi's band
    ia = pack_radio(RadioConfig(model="paper_plus_3db", **on))["int_intercept_dbm"]
    ib = pack_radio(RadioConfig(model="paper", **on))["int_intercept_dbm"]
    assert np.all(np.isfinite(ib[:2])) and np.allclose(ia[:2] - ib[:2], 3.0, atol=1e-12)
    points = Grid(radio_model=["paper_plus_3db"], preset=["paper"], seeds=[1]).points()
    assert points[0].config.radio.model == "paper_plus_3db"


def test_a_registered_radio_model_runs_in_the_engine(shifted_model) -> None:
    from hotcold.sim import SimConfig, simulate

    by_name = simulate(SimConfig.paper(cycles=120, radio={"model": "paper_plus_3db"}), [1, 2])
    by_power = simulate(SimConfig.paper(cycles=120, radio={"tx_power_dbm": 3.0}), [1, 2])
    for col in ("avg_distance_m", "cycles_in_range", "cycles_in_halt"):
        assert np.array_equal(by_name.columns[col], by_power.columns[col]), col


def test_an_unknown_radio_model_is_refused_with_the_known_ones(tmp_path) -> None:
    from pydantic import ValidationError

    from hotcold.radio import RadioConfig

    with pytest.raises(ValidationError, match="did you mean 'reference'"):
        RadioConfig(model="refrence")
    res = CliRunner().invoke(
        app, ["tune", "--out", str(tmp_path / "t.csv"), "--radio-model", "nope"]
    )
    assert res.exit_code == 2 and "--radio-model" in res.output and "paper" in res.output
    res = CliRunner().invoke(
        app, ["sweep", "--out", str(tmp_path / "s.csv"), "--radio-model", "nope"]
    )
    assert res.exit_code == 2 and "--radio-model" in res.output


def test_radio_model_names_are_checked_when_registered() -> None:
    from hotcold.errors import ConfigError
    from hotcold.radio_models import RADIO_MODELS, RadioModel, register_radio_model

    with pytest.raises(ConfigError, match="lower-case"):
        register_radio_model(RadioModel("Bad Name", "", RADIO_MODELS["paper"].link))
    with pytest.raises(ConfigError, match="already registered"):
        register_radio_model(RadioModel("paper", "", RADIO_MODELS["reference"].link))


@pytest.mark.parametrize(
    ("option", "message"),
    [("windoww=3", "did you mean 'window'?"), ("window=0", "greater than or equal to 3")],
)
def test_sweep_sets_a_followers_own_options_and_names_a_bad_one(tmp_path, option, message):
    out = tmp_path / "s.csv"
    args = ["sweep", "--out", str(out), "--policy", "gradient", "-O", option]
    res = CliRunner().invoke(app, args, terminal_width=300)
    assert res.exit_code == 2, res.output
    assert f"-O {option.split('=')[0]}" in res.output and message in res.output
    assert not out.exists()
