"""The optimised follower: Hot-Cold's window comparison with a learned, graded response.

A small parametric follower whose parameters are not designed but optimised on the engine
(``hotcold.experiments.learn``: CMA-ES over common random numbers, docs/gym.md). It needs
only what Hot-Cold needs: its readings (no pose).

Readings are averaged in windows of ``window`` valid readings. When a window closes, its mean
``m`` is compared with the previous window's, ``Δ = m - m_prev`` [dB], and the heading is
turned by a blend of two angles::

    c     = 1 / (1 + exp((Δ - threshold_db) / softness_db))     (1: clearly "cold")
    turn  = c · turn_cold_deg + (1 - c) · turn_hot_deg

Hot-Cold is the special case ``turn_cold = φ``, ``turn_hot = 0``, ``threshold = 0`` and a
hard step (``softness → 0``), except for the pairing: after a cold decision (``c > ½``) the
next comparison waits for two fresh windows (the readings before a turn describe another
direction, as in Hot-Cold's non-overlapping pairs), while after a hot one each new window is
compared with the last (a sliding pair: a robot on a good heading checks it every window,
not every second one). A reading at or above the halt threshold plus ``halt_margin_db``
halts the robot (Hot-Cold's rule with a learned margin). A missing reading enters no window;
the robot keeps its heading until the signal-loss rule (``hotcold.policies.core``) acts.

The defaults are the shipped trained parameters, ``data/optimised.json``, written by
``examples/06_learn_a_follower.py`` (with the training's settings and scores); without that
file the defaults are Hot-Cold's paper values in this form.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Literal

import numpy as np
from numba import njit
from pydantic import Field

from hotcold.policies.decision import NO_INDICATION, WINDOW_UNUSED
from hotcold.policies.follower import Follower, PolicyConfig, register_follower

__all__ = [
    "FOLLOWER",
    "OPTION_NAMES",
    "PARAMETERS_FILE",
    "OptimisedConfig",
    "shipped_parameters",
    "step",
]

#: a follower's module: compiled into the entry points generated for it
__hotcold_plugin__ = True

#: the shipped trained parameters (examples/06_learn_a_follower.py writes it)
PARAMETERS_FILE = Path(__file__).resolve().parent / "data" / "optimised.json"
#: the learned options, in the order of the optimiser's vector
OPTION_NAMES = (
    "window",
    "turn_cold_deg",
    "turn_hot_deg",
    "threshold_db",
    "softness_db",
    "halt_margin_db",
)
#: Hot-Cold's paper values (SWS 4, φ 137°, a near-hard step, no margin) in this form
HOTCOLD_LIKE = {
    "window": 4,
    "turn_cold_deg": 137.0,
    "turn_hot_deg": 0.0,
    "threshold_db": 0.0,
    "softness_db": 0.05,
    "halt_margin_db": 0.0,
}


def shipped_parameters(path: Path = PARAMETERS_FILE) -> dict[str, float]:
    """The trained options of ``path`` (``HOTCOLD_LIKE`` when there is no such file)."""
    if not path.is_file():
        return dict(HOTCOLD_LIKE)
    data = json.loads(path.read_text(encoding="utf-8"))
    options = data["options"]
    missing = [k for k in OPTION_NAMES if k not in options]
    if missing:
        raise ValueError(f"{path}: the trained options lack {', '.join(missing)}")
    return {k: options[k] for k in OPTION_NAMES}


_TRAINED = shipped_parameters()


class OptimisedConfig(PolicyConfig):
    """The optimised follower's options (defaults: the shipped trained parameters)."""

    name: Literal["optimised"] = "optimised"
    window: int = Field(
        int(_TRAINED["window"]), ge=1, le=64, description="valid readings per window"
    )
    turn_cold_deg: float = Field(
        float(_TRAINED["turn_cold_deg"]),
        ge=-180,
        le=180,
        allow_inf_nan=False,
        description="turn when the window mean clearly fell (signed: + is counter-clockwise) [°]",
    )
    turn_hot_deg: float = Field(
        float(_TRAINED["turn_hot_deg"]),
        ge=-180,
        le=180,
        allow_inf_nan=False,
        description="turn when the window mean clearly rose [°]",
    )
    threshold_db: float = Field(
        float(_TRAINED["threshold_db"]),
        ge=-30,
        le=30,
        allow_inf_nan=False,
        description="change of the window mean at which the response is half cold [dB]",
    )
    softness_db: float = Field(
        float(_TRAINED["softness_db"]),
        gt=0,
        le=30,
        allow_inf_nan=False,
        description="width of the cold/hot blend (small: a hard step) [dB]",
    )
    halt_margin_db: float = Field(
        float(_TRAINED["halt_margin_db"]),
        ge=-30,
        le=30,
        allow_inf_nan=False,
        description="halt at a reading >= the halt threshold plus this [dB]",
    )


PARAM_FIELDS = [
    ("window", np.int64),
    ("turn_cold", np.float64),  # [rad]
    ("turn_hot", np.float64),  # [rad]
    ("threshold", np.float64),  # [dB]
    ("softness", np.float64),  # [dB]
    ("halt_at", np.float64),  # [dBm] the halt threshold plus the margin
]
STATE_FIELDS = [
    ("sum", np.float64),  # the current window's valid readings: sum and count
    ("count", np.int64),
    ("previous", np.float64),  # the previous window's mean [dBm]
    ("has_previous", np.int64),
]


def pack(cfg: OptimisedConfig, link, p: np.ndarray) -> None:
    """Fill the optimised follower's fields of a parameter record."""
    p["window"] = cfg.window
    p["turn_cold"] = math.radians(cfg.turn_cold_deg)
    p["turn_hot"] = math.radians(cfg.turn_hot_deg)
    p["threshold"] = cfg.threshold_db
    p["softness"] = cfg.softness_db
    p["halt_at"] = p["halt_dbm"] + cfg.halt_margin_db


@njit(nogil=True, error_model="numpy", inline="always")
def step(p, s, buf, reading, valid, x, y, heading, aux, turning):
    """One decision (the module docstring): ``(move, heading, halted, window, indication)``."""
    s.started = 1
    if valid:
        s.halted = 1 if reading >= p.halt_at else 0
        s.sum += reading
        s.count += 1
    if s.halted == 1:
        return False, heading, True, WINDOW_UNUSED, NO_INDICATION
    new_heading = heading
    if s.count >= p.window:
        mean = s.sum / s.count
        s.sum = 0.0
        s.count = 0
        if s.has_previous == 1:
            cold = 1.0 / (1.0 + math.exp((mean - s.previous - p.threshold) / p.softness))
            new_heading = heading + cold * p.turn_cold + (1.0 - cold) * p.turn_hot
            s.has_previous = 0 if cold > 0.5 else 1  # after a cold turn: a fresh pair
        else:
            s.has_previous = 1
        s.previous = mean
    return True, new_heading, False, WINDOW_UNUSED, NO_INDICATION


FOLLOWER = register_follower(
    Follower(
        name="optimised",
        options=OptimisedConfig,
        step=step,
        param_fields=PARAM_FIELDS,
        state_fields=STATE_FIELDS,
        pack=pack,
        needs_pose=False,
        summary="Hot-Cold's window comparison with a graded response learned by CMA-ES on "
        "the engine (examples/06_learn_a_follower.py)",
    )
)
