"""The optimised follower: its step against a plain reference of its documented rule, the
optimiser's encoding, a deterministic training whose reported score is its options' score,
and the shipped parameters as its defaults."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hotcold.experiments.learn import RANGES, Training, decode, encode, evaluate, train
from hotcold.policies import Controller, PolicyConfig
from hotcold.policies.optimised import OPTION_NAMES, PARAMETERS_FILE, OptimisedConfig
from hotcold.radio import RadioConfig

LINK = RadioConfig().link_budget()


def _reference(readings, o: dict, halt_dbm: float, heading: float = 0.0):
    """The module docstring's rule, written plainly: (move, heading) per reading."""
    total, n, previous, paired, halted = 0.0, 0, None, False, False
    out = []
    for z in readings:
        if z is not None:
            halted = z >= halt_dbm + o["halt_margin_db"]
            total += z
            n += 1
        if halted:
            out.append((False, heading))
            continue
        if n >= o["window"]:
            mean = total / n
            total, n = 0.0, 0
            if paired:
                cold = 1 / (1 + math.exp((mean - previous - o["threshold_db"]) / o["softness_db"]))
                heading += math.radians(cold * o["turn_cold_deg"] + (1 - cold) * o["turn_hot_deg"])
                paired = cold <= 0.5
            else:
                paired = True
            previous = mean
        out.append((True, heading))
    return out


@pytest.mark.parametrize(
    "options",
    [
        {"window": 3, "turn_cold_deg": 120.0, "turn_hot_deg": -8.0, "threshold_db": 0.5,
         "softness_db": 0.7, "halt_margin_db": 2.0},
        {"window": 1, "turn_cold_deg": -60.0, "turn_hot_deg": 15.0, "threshold_db": -1.0,
         "softness_db": 3.0, "halt_margin_db": -1.0},
    ],
)  # fmt: skip
def test_the_step_follows_its_documented_rule(options: dict) -> None:
    policy = PolicyConfig.parse({"name": "optimised", "on_signal_loss": "continue", **options})
    halt = policy.halt_threshold_dbm(LINK)
    rng = np.random.default_rng(4)
    readings = []
    for k in range(300):  # a walk of the mean in and out of the halt threshold, some lost
        z = halt - 8.0 + 12.0 * math.sin(k / 25.0) + rng.normal(0.0, 2.0)
        readings.append(None if rng.uniform() < 0.1 else float(z))
    ctl = Controller(policy, LINK)
    ctl.reset(seed=1, heading=0.0)
    got = [ctl.step(z) for z in readings]
    want = _reference(readings, options, halt)
    assert sum(not m for m, _ in want) > 10 and sum(m for m, _ in want) > 10  # both met
    for k, (d, (move, heading)) in enumerate(zip(got, want, strict=True)):
        assert d.move == move and d.halted == (not move), k
        gap = (d.heading - heading + math.pi) % (2 * math.pi) - math.pi
        assert abs(gap) < 1e-9, k


def test_decode_spans_the_options_bounds_and_encode_inverts_it() -> None:
    for corner in (np.zeros(6), np.ones(6), np.full(6, 0.37)):
        options = decode(corner)
        OptimisedConfig(**options)  # within the options' own bounds
        assert decode(encode(options)) == options
    assert decode(np.zeros(6))["window"] == RANGES["window"][0]
    assert decode(np.full(6, 2.0)) == decode(np.ones(6))  # clipped into the cube


def test_training_is_deterministic_and_reports_its_options_score() -> None:
    training = Training(seeds=[1, 2, 3], cycles=150, conditions=Training().conditions[:2])
    a = train(training, generations=2, popsize=4, seed=3)
    b = train(training, generations=2, popsize=4, seed=3)
    assert a.options == b.options and a.fitness == b.fitness
    assert evaluate(training, [encode(a.options)])[0] == pytest.approx(a.fitness, rel=1e-12)
    assert evaluate(training, [training.x0()])[0] == pytest.approx(a.start_fitness, rel=1e-12)
    assert [h["generation"] for h in a.history] == [1, 2]


def test_the_shipped_parameters_are_the_followers_defaults() -> None:
    data = json.loads(PARAMETERS_FILE.read_text(encoding="utf-8"))
    defaults = OptimisedConfig()
    for name in OPTION_NAMES:
        assert getattr(defaults, name) == data["options"][name], name
    assert data["made_by"].startswith("python examples/06_learn_a_follower.py")
    assert data["training"]["fitness_m"] < data["training"]["start_fitness_m"]
