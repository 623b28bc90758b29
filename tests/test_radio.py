"""Radio-model values computed by hand."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from hotcold.radio import RadioConfig

C = 299_792_458.0


def test_paper_model_by_hand() -> None:
    lb = RadioConfig(model="paper").link_budget()
    # PL(d) = 10·2.8·log10(d) + 20·log10(2.4e9) + 20·log10(4π/c); RSS = 0 + 0 + 2 - PL
    pl1 = 20 * math.log10(2.4e9) + 20 * math.log10(4 * math.pi / C)
    assert lb.rss_dbm(1.0) == pytest.approx(2 - pl1, abs=1e-9)
    assert lb.rss_dbm(1.0) == pytest.approx(-38.052, abs=1e-3)
    assert lb.rss_dbm(10.0) == pytest.approx(2 - pl1 - 28.0, abs=1e-9)
    # range: -94 = RSS(1) - 28·log10(R)
    assert lb.range_m == pytest.approx(10 ** ((2 - pl1 + 94) / 28), rel=1e-12)
    assert lb.range_m == pytest.approx(99.57, abs=0.01)
    assert lb.halt_threshold_dbm(3.0) == pytest.approx(2 - pl1 - 28 * math.log10(3), abs=1e-9)


def test_reference_model_by_hand() -> None:
    lb = RadioConfig(model="reference").link_budget()
    a = -(1.4 * 20 * math.log10(2.4e9)) + 1.4 * 147.55 + 2
    assert lb.rss_dbm(1.0) == pytest.approx(a, abs=1e-9)
    assert lb.rss_dbm(1.0) == pytest.approx(-54.076, abs=1e-3)
    assert lb.rss_dbm(10.0) == pytest.approx(a - 28.0, abs=1e-9)
    assert lb.range_m == pytest.approx(10 ** ((a + 94) / 28), rel=1e-12)
    assert lb.range_m == pytest.approx(26.66, abs=0.01)
    assert lb.halt_threshold_dbm(3.0) == pytest.approx(-67.435, abs=1e-3)


@pytest.mark.parametrize("model", ["paper", "reference"])
def test_inverse_round_trip(model: str) -> None:
    lb = RadioConfig(model=model).link_budget()
    for d in (0.5, 1.0, 3.0, 17.3, 250.0):
        assert lb.distance_m(lb.rss_dbm(d)) == pytest.approx(d, rel=1e-12)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("sigma_db", -1.0),
        ("sigma_db", float("nan")),
        ("frequency_hz", 0.0),
        ("path_loss_exponent", float("inf")),
        ("model", "friis"),
    ],
)
def test_bad_radio_values_name_the_field(field: str, value: object) -> None:
    with pytest.raises(ValidationError, match=field):
        RadioConfig(**{field: value})
