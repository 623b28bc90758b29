"""The signal-loss rule applied on top of every policy (hotcold.policies.core)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hotcold.policies import Controller, PolicyConfig, Pose
from hotcold.radio import RadioConfig

LINK = RadioConfig().link_budget()


def plain_loss_rule(mode: str, limit: int, run: int, heading: float, policy_move: bool):
    """``(move, heading)`` on the ``run``-th missing reading in a row of a robot not halted;
    ``policy_move`` is what the policy itself does with a missing reading."""
    if mode == "continue" or run < limit:
        return policy_move, heading
    if mode == "stop":
        return False, heading
    if run % limit == 0:
        return policy_move, (heading + math.pi) % (2 * math.pi)
    return policy_move, heading


@pytest.mark.parametrize("policy", ["hotcold", "static"])
@pytest.mark.parametrize("mode", ["continue", "stop", "reverse"])
@pytest.mark.parametrize("limit", [1, 3])
def test_loss_rule_matches_a_plain_transcription(policy: str, mode: str, limit: int) -> None:
    own = {"sws": 2} if policy == "hotcold" else {}  # the control has no window
    cfg = PolicyConfig(name=policy, on_signal_loss=mode, signal_loss_cycles=limit, **own)
    ctl = Controller(cfg, LINK)
    rng = np.random.default_rng(limit)
    # fading readings, a 10-cycle loss, readings again, a second loss
    readings = [*(-80 + rng.normal(0, 2, 12)), *[None] * 10, -79.0, -79.5, *[None] * 4]
    run = 0
    for z in readings:
        before = ctl.heading
        d = ctl.step(z)
        if z is not None:
            run = 0
            continue
        run += 1
        # with a missing reading Hot-Cold drives on along its heading; the control stands
        move, heading = plain_loss_rule(mode, limit, run, before, policy == "hotcold")
        assert d.move == move
        assert math.isclose(d.heading, heading, abs_tol=1e-12)


def test_trilateration_reverses_or_stops_on_a_lost_signal() -> None:
    for mode in ("stop", "reverse"):
        cfg = PolicyConfig(name="trilateration", on_signal_loss=mode, signal_loss_cycles=2)
        ctl = Controller(cfg, LINK)
        for i, z in enumerate([-70.0, -70.5, -71.0, -71.2]):
            ctl.step(z, Pose(float(i), 0.0, ctl.heading))
        ctl.step(None, Pose(4.0, 0.0, ctl.heading))
        before = ctl.heading
        d = ctl.step(None, Pose(5.0, 0.0, before))
        if mode == "stop":
            assert d.move is False
        else:
            assert d.move is True
            assert math.isclose(d.heading, (before + math.pi) % (2 * math.pi))


def test_a_reading_ends_the_loss() -> None:
    ctl = Controller(PolicyConfig(sws=1, on_signal_loss="stop", signal_loss_cycles=2), LINK)
    ctl.step(-80.0)
    assert ctl.step(None).move is True  # one missing reading: keep going
    assert ctl.step(None).move is False  # two: the signal is lost, stand
    assert ctl.step(-80.5).move is True  # a reading: the policy decides again
    assert ctl.step(None).move is True  # the count started afresh


def test_a_halted_robot_stays_halted_when_the_signal_goes() -> None:
    ctl = Controller(PolicyConfig(sws=1, halt_dbm=-50.0, on_signal_loss="reverse"), LINK)
    ctl.step(-40.0)
    for _ in range(5):
        d = ctl.step(None)
        assert d.halted is True and d.move is False
        assert d.heading == 0.0


def test_signal_loss_options_are_validated() -> None:
    with pytest.raises(ValueError, match="signal_loss_cycles"):
        PolicyConfig(signal_loss_cycles=0)
    with pytest.raises(ValueError, match="on_signal_loss"):
        PolicyConfig(on_signal_loss="panic")
