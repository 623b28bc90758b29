"""A batch of tracker controllers with a small ``reset()`` / ``step()`` contract.

This is the Python face of the compiled decision core: the robot runtime uses it with a
batch of one; the simulator calls the same compiled ``policy_step`` from its kernel.

>>> from hotcold.policies import Controller, PolicyConfig
>>> from hotcold.radio import RadioConfig
>>> ctl = Controller(PolicyConfig(sws=1, halt_dbm=-50.0), RadioConfig().link_budget())
>>> ctl.step([-60.0]).move.tolist()     # end of the pair's first window: no move
[False]
>>> d = ctl.step([-61.0])               # weaker: cold, so turn by φ = 137° and move
>>> round(float(d.heading[0]) * 180 / 3.141592653589793)
137
>>> ctl.step([-40.0]).halted.tolist()   # above the halt threshold: halt
[True]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hotcold import layout as L
from hotcold.errors import ReadingError
from hotcold.policies.config import PolicyConfig, pack_policy
from hotcold.policies.core import policy_step_batch
from hotcold.radio import LinkBudget

__all__ = ["Controller", "Decision"]


@dataclass(frozen=True)
class Decision:
    """What each robot of the batch should do this cycle (arrays over the batch)."""

    move: np.ndarray  # bool: drive one step along ``heading``
    heading: np.ndarray  # float: commanded heading [rad], odometry frame
    halted: np.ndarray  # bool: too close to the target, stay


class Controller:
    """A batch of ``n`` independent robots driven by one policy configuration."""

    def __init__(self, policy: PolicyConfig, link: LinkBudget, n: int = 1) -> None:
        if n < 1:
            raise ReadingError(f"n: batch size must be >= 1, got {n}")
        self.policy = policy
        self.link = link
        self.n = n
        pf, pi = pack_policy(policy, link)
        self._pf = np.tile(pf, (n, 1))
        self._pi = np.tile(pi, (n, 1))
        self._buf_size = policy.buffer_size()
        self.reset()

    def reset(self, headings: float | Sequence[float] | np.ndarray = 0.0) -> None:
        """Forget all readings; set the robots' headings [rad]."""
        self._sf = np.zeros((self.n, L.SF_SIZE))
        self._si = np.zeros((self.n, L.SI_SIZE), dtype=np.int64)
        self._buf = np.zeros((self.n, self._buf_size))
        self.heading = np.broadcast_to(np.asarray(headings, dtype=float), (self.n,)).copy()
        self.x = np.zeros(self.n)
        self.y = np.zeros(self.n)

    def step(
        self,
        readings: float | Sequence[float] | np.ndarray,
        *,
        x: Sequence[float] | np.ndarray | None = None,
        y: Sequence[float] | np.ndarray | None = None,
        heading: Sequence[float] | np.ndarray | None = None,
    ) -> Decision:
        """Feed one reading per robot [dBm]; NaN or None marks a missing reading.

        ``x``, ``y`` (odometry position [m]) and ``heading`` [rad] update the pose the
        controller knows; without them it assumes the last commanded heading was executed.
        Infinite readings and wrong shapes raise :class:`ReadingError`; nothing of the
        controller's state changes then.
        """
        z = self._vector("readings", readings, allow_nan=True)
        if x is not None:
            self.x = self._vector("x", x).copy()
        if y is not None:
            self.y = self._vector("y", y).copy()
        if heading is not None:
            self.heading = self._vector("heading", heading).copy()
        move = np.zeros(self.n, dtype=np.bool_)
        new_heading = np.zeros(self.n)
        halted = np.zeros(self.n, dtype=np.bool_)
        policy_step_batch(
            self._pf,
            self._pi,
            self._sf,
            self._si,
            self._buf,
            z,
            self.x,
            self.y,
            self.heading,
            move,
            new_heading,
            halted,
        )
        self.heading = np.mod(new_heading, 2.0 * math.pi)
        return Decision(move=move, heading=self.heading.copy(), halted=halted)

    def _vector(self, name: str, values, *, allow_nan: bool = False) -> np.ndarray:
        if values is None:
            values = [math.nan]
        try:
            arr = np.asarray(
                [
                    math.nan if v is None else v
                    for v in np.atleast_1d(np.asarray(values, dtype=object))
                ],
                dtype=float,
            )
        except (TypeError, ValueError) as exc:
            raise ReadingError(f"{name}: expected numbers, got {values!r}") from exc
        if arr.shape != (self.n,):
            raise ReadingError(f"{name}: expected {self.n} value(s), got shape {arr.shape}")
        bad = np.isinf(arr) if allow_nan else ~np.isfinite(arr)
        if bad.any():
            raise ReadingError(f"{name}: values must be finite, got {arr[bad][0]!r}")
        return arr
