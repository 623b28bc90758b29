"""Geometric analysis (section 4.1): construction and the interval 120 < phi < 144."""

from __future__ import annotations

import math

import pytest

from hotcold.analysis.geometric import construct, in_target_area, run_geometric, target_interval
from hotcold.errors import ConfigError


def plain_inside(phi_deg: float, s: float = 10.0) -> bool:
    """D strictly left of the y-axis and strictly closer to B than to C, by plain arithmetic."""
    p = math.radians(phi_deg)
    bx, by = s / 2, 0.0
    cx, cy = bx + s * math.cos(p), by + s * math.sin(p)
    dx, dy = cx + s * math.cos(2 * p), cy + s * math.sin(2 * p)
    closer_to_b = (dx - bx) ** 2 + (dy - by) ** 2 < (dx - cx) ** 2 + (dy - cy) ** 2 - 1e-9
    return dx < -1e-9 and closer_to_b


def test_interval_is_120_to_144() -> None:
    lo, hi = target_interval()
    assert lo == pytest.approx(120.0, abs=1e-7)
    assert hi == pytest.approx(144.0, abs=1e-7)
    res = run_geometric()
    assert res["closed_form"] == pytest.approx([120.0, 144.0])


def test_integer_scan_matches_plain_geometry() -> None:
    inside = [p for p in range(1, 180) if plain_inside(p)]
    assert inside == list(range(121, 144))
    for p in range(1, 180):
        con = construct(p)
        assert in_target_area(con, con.d) == plain_inside(p)


def test_paper_panels() -> None:
    c120 = construct(120.0)
    assert c120.d == pytest.approx(c120.a, abs=1e-9)  # D overlaps A
    c144 = construct(144.0)
    assert c144.d[0] == pytest.approx(0.0, abs=1e-9)  # D on the y-axis
    assert not in_target_area(c120, c120.d) and not in_target_area(c144, c144.d)
    mid = construct(132.0)
    assert in_target_area(mid, mid.d)


@pytest.mark.parametrize("phi", [0.0, 360.0, float("nan"), float("inf"), -5.0])
def test_bad_phi(phi: float) -> None:
    with pytest.raises(ConfigError):
        construct(phi)
