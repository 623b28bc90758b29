"""Configuration presets, overrides and validation."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from hotcold.errors import ConfigError
from hotcold.sim import SimConfig, load_config


def test_paper_defaults_are_the_paper_table() -> None:
    c = SimConfig.paper()
    assert c.cycles * c.cycle_s == 1000.0
    assert (c.arena.width_m, c.arena.height_m) == (100.0, 100.0)
    assert c.robot_step_m == pytest.approx(1.0) and c.target_step_m == pytest.approx(0.5)
    assert c.policy.halt_distance_m == 3.0
    r = c.radio
    assert (r.tx_power_dbm, r.sensitivity_dbm, r.tx_gain_dbi, r.rx_gain_dbi) == (0, -94, 0, 2)
    assert (r.path_loss_exponent, r.frequency_hz) == (2.8, 2.4e9)
    assert c.robot.turn_cycles == 2  # "direction change ... in two simulation cycles"


def test_reference_preset() -> None:
    c = SimConfig.reference()
    assert c.radio.model == "reference" and not c.radio.drop_below_sensitivity
    assert c.policy.variant == "reference" and c.robot.turn_cycles == 0
    assert SimConfig.reference(policy={"sws": 6}).policy.variant == "reference"


def test_with_validates() -> None:
    with pytest.raises(ValidationError, match="sws"):
        SimConfig.paper().with_(policy={"sws": 0})
    with pytest.raises(ValidationError, match="speed_kmh"):
        SimConfig.paper().with_(robot={"speed_kmh": float("nan")})


def test_load_config_names_bad_keys_and_values(tmp_path) -> None:
    p = tmp_path / "c.toml"
    p.write_text("[robot]\nspeed_kmh = -2\n")
    with pytest.raises(ConfigError, match="robot.speed_kmh"):
        load_config(p)
    p.write_text("[radioo]\nsigma_db = 1\n")
    with pytest.raises(ConfigError, match="did you mean 'radio'"):
        load_config(p)
    p.write_text("not toml [")
    with pytest.raises(ConfigError, match="c.toml"):
        load_config(p)


def test_a_config_error_says_the_value_given_once(tmp_path) -> None:
    p = tmp_path / "c.json"
    p.write_text('{"radio": {"model": "dual_slop"}, "policy": {"sws": 0}}')
    with pytest.raises(ConfigError) as info:
        load_config(p)
    text = str(info.value)
    # the radio model's message quotes the value: not repeated; the bound's does not: added
    assert text.count("'dual_slop'") == 1 and "did you mean 'dual_slope'" in text
    assert "policy.sws: Input should be greater than or equal to 1 (got 0)" in text
    p.write_text('{"robot": {"start": [1, 2, 3]}}')  # a list: not repeated
    with pytest.raises(ConfigError) as info:
        load_config(p)
    assert "robot.start" in str(info.value) and "got" not in str(info.value)


def test_with_given_adds_the_value_unless_quoted_or_a_container() -> None:
    from hotcold.errors import with_given

    assert with_given("too small", {"input": 0}) == "too small (got 0)"
    assert with_given("unknown 'x'", {"input": "x"}) == "unknown 'x'"
    assert with_given("bad", {}) == "bad"
    assert with_given("bad", {"input": [1, 2]}) == "bad"
    assert with_given("bad", {"input": (1, 2)}) == "bad (got (1, 2))"
    assert with_given("bad", {"input": (1, 2)}, containers=(list, tuple)) == "bad"
