"""The authors' robot program as the ``prototype`` Hot-Cold variant and preset: the compiled
variant against a plain transcription of PROTOTYPE.md written here, and the turning flag,
which only that variant reads."""

from __future__ import annotations

import math
import random
import statistics

import numpy as np
import pytest

from hotcold.policies import Controller, PolicyConfig
from hotcold.radio import RadioConfig
from hotcold.registry import HOTCOLD_VARIANTS, PRESETS
from hotcold.safety import avoidance, pack_safety
from hotcold.sim import SimConfig, simulate

LINK = RadioConfig().link_budget()


class PrototypeProgram:
    """PROTOTYPE.md, line by line: windows of SWS readings become their median; the window
    is emptied (or its oldest reading dropped, sliding); the last M values are analysed
    (hot >= cold: OK) and forgotten; a stop while the newest value is above the threshold;
    a reading while turning clears the window."""

    def __init__(self, sws, memory, sliding, halt_dbm, phi_rad):
        self.sws, self.memory, self.sliding = sws, memory, sliding
        self.halt_dbm, self.phi = halt_dbm, phi_rad
        self.window: list[float] = []
        self.values: list[float] = []
        self.stopped = False
        self.not_ok = False  # the analyser's "direction not OK" flag

    def step(self, z, turning):
        """(move, turn, halted, indication)"""
        if z is None:  # nothing arrives; the runtime's signal-loss rule (stop) stands it
            return False, 0.0, self.stopped, None
        if turning:
            self.window.clear()
            return not self.stopped, 0.0, self.stopped, None
        self.window.append(z)
        indication = None
        if len(self.window) == self.sws:
            value = statistics.median(self.window)
            if self.sliding:
                self.window.pop(0)
            else:
                self.window.clear()
            self.values.append(value)
            self.stopped = value > self.halt_dbm
            if len(self.values) == self.memory:
                pairs = list(zip(self.values, self.values[1:], strict=False))
                hot = sum(b > a for a, b in pairs)
                cold = sum(b < a for a, b in pairs)
                indication = "hot" if hot >= cold else "cold"
                if hot < cold:
                    self.not_ok = True
                self.values.clear()
        turn = 0.0
        if self.not_ok and not self.stopped:  # Rotate runs once Stop no longer holds
            turn = self.phi
            self.not_ok = False
        return not self.stopped, turn, self.stopped, indication


@pytest.mark.parametrize("sws", [1, 2, 4, 5])
@pytest.mark.parametrize("memory", [2, 3])
@pytest.mark.parametrize("sliding", [False, True])
def test_the_compiled_variant_is_the_program(sws: int, memory: int, sliding: bool) -> None:
    rng = random.Random(sws * 100 + memory * 10 + sliding)
    cfg = PolicyConfig(
        variant="prototype",
        estimator="median",
        sws=sws,
        memory=memory,
        sliding=sliding,
        halt_dbm=-52.0,
    )
    ctl = Controller(cfg, LINK)
    ctl.reset(0, 0.0)
    ref = PrototypeProgram(sws, memory, sliding, -52.0, math.radians(137.0))
    seen = {"cold": 0, "hot": 0, "halted": 0, "cleared": 0}
    for _ in range(3000):
        r = rng.random()
        z = None if r < 0.05 else float(rng.randint(-60, -48))  # integer dBm: ties happen
        turning = rng.random() < 0.05
        d = ctl.step(z, turning=turning)
        move, turn, halted, indication = ref.step(z, turning)
        assert (d.move, d.halted, d.indication) == (move, halted, indication)
        assert d.turn == pytest.approx(turn, abs=1e-12)
        seen["cold" if indication == "cold" else "hot"] += indication is not None
        seen["halted"] += halted
        seen["cleared"] += d.window == "cleared"
    assert all(v >= 5 for v in seen.values()), seen  # every branch was exercised


def test_a_window_pair_by_hand() -> None:
    """SWS 4, M 2: medians -60.5 then -62.5 (cold): rotate by φ; even SWS takes the mean of
    the two middle readings."""
    cfg = PolicyConfig(variant="prototype", estimator="median", sws=4, halt_dbm=-50.0)
    ctl = Controller(cfg, LINK)
    out = [ctl.step(z) for z in (-60.0, -61.0, -70.0, -50.0)]
    assert out[-1].window == "closed" and out[-1].window_dbm == -60.5
    assert [d.turn for d in out] == [0.0] * 4
    out = [ctl.step(z) for z in (-62.0, -63.0, -80.0, -40.0)]
    assert out[-1].window_dbm == -62.5 and out[-1].indication == "cold"
    assert math.degrees(out[-1].turn) == pytest.approx(137.0)
    # a reading while turning clears the window: the next window starts afresh
    assert ctl.step(-10.0, turning=True).window == "cleared"
    out = [ctl.step(z) for z in (-45.0, -45.0, -45.0, -45.0)]
    assert out[-1].window_dbm == -45.0 and out[-1].halted  # above -50 dBm: stop
    assert not out[-1].move


@pytest.mark.parametrize("variant", ["algorithm1", "reference"])
def test_the_turning_flag_leaves_the_other_variants_alone(variant: str) -> None:
    rng = np.random.default_rng(5)
    cfg = PolicyConfig(variant=variant, sws=3, halt_dbm=-55.0)
    a, b = Controller(cfg, LINK), Controller(cfg, LINK)
    for z, flag in zip(rng.normal(-60, 4, 2000), rng.random(2000) < 0.5, strict=True):
        assert a.step(float(z)) == b.step(float(z), turning=bool(flag))


def test_the_preset_and_registry() -> None:
    assert "prototype" in HOTCOLD_VARIANTS and "prototype" in PRESETS
    cfg = SimConfig.preset("prototype")
    p, r = cfg.policy, cfg.robot
    assert (p.variant, p.estimator, p.sws, p.phi_deg, p.memory, p.sliding, p.halt_dbm) == (
        "prototype",
        "median",
        4,
        137.0,
        2,
        False,
        -50.0,
    )
    assert r.speed_kmh == 10.0 and r.turn_cycles * cfg.cycle_s == 2.5  # section 5.2.2
    assert r.safety == "ultrasonic_prototype"
    assert SimConfig.preset("prototype", policy={"sliding": True}).policy.sliding


def test_the_program_s_obstacle_rule() -> None:
    """PROTOTYPE.md: no backing up; both sensors: 180°; one side: 10° away from it."""
    rec = pack_safety("ultrasonic_prototype")[()]
    assert avoidance(rec, 0.2, 0.2) == (True, 0.0, pytest.approx(math.pi))
    assert avoidance(rec, 0.3, 0.2) == (True, 0.0, pytest.approx(math.radians(10)))
    assert avoidance(rec, 0.2, math.nan) == (True, 0.0, pytest.approx(-math.radians(10)))
    assert avoidance(rec, 0.3, math.nan)[0] is False


def test_the_engine_runs_the_preset_and_clears_windows_while_turning() -> None:
    """The kernel passes ``turn_left > 0``: a turn stands the robot 5 cycles, and the 4
    readings taken during it never enter a window, so the next decision needs SWS·M = 8
    fresh readings, the first taken as the robot drives off: it drives at least 7 cycles
    between two turns. (Were they counted, it could turn again after 3.)"""
    cfg = SimConfig.preset(
        "prototype",
        cycles=600,
        radio={"sigma_db": 6.0, "drop_below_sensitivity": False},
        policy={"halt_dbm": 0.0},  # never halts: every stand is a turn
    )
    res = simulate(cfg, [1, 2, 3], trajectories=True)
    for key, tr in res.trajectories.items():
        stand = ~tr["moved"].to_numpy()
        edges = np.diff(np.r_[0, stand.astype(int), 0])
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        whole = ends < len(stand)  # leave out a turn cut short by the end of the run
        starts, ends = starts[whole], ends[whole]
        assert len(starts) >= 5, key  # σ = 6 dB: cold indications happen
        assert set((ends - starts).tolist()) == {5}, key
        assert (starts[1:] - ends[:-1]).min() == 7, key
