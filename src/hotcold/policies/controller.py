"""The controller's contract for a robot runtime: ``reset`` and ``step``, one robot or a batch.

This is the Python face of the compiled decision core (``hotcold.policies.core``); the
simulator's kernel calls the same compiled ``policy_step``. A policy sees only what a robot
sees: its readings and, for policies that need it (``PolicyConfig.needs_pose``), its own
pose from odometry.

>>> from hotcold.policies import Controller, PolicyConfig
>>> from hotcold.radio import RadioConfig
>>> ctl = Controller(PolicyConfig(sws=1, halt_dbm=-50.0), RadioConfig().link_budget())
>>> ctl.step(-60.0).move              # end of the pair's first window: no move
False
>>> d = ctl.step(-61.0)               # weaker: cold, so turn by φ = 137° and move
>>> d.indication, round(math.degrees(d.turn))
('cold', 137)
>>> ctl.step(-40.0).halted            # above the halt threshold: halt
True
>>> ctl.step(None).move               # a lost reading: the signal-loss rule (stop)
False
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hotcold.errors import ReadingError
from hotcold.policies.codegen import batch_module
from hotcold.policies.decision import (
    COLD,
    HOT,
    WINDOW_CLEARED,
    WINDOW_CLOSED_FIRST,
    WINDOW_CLOSED_SECOND,
    WINDOW_OPEN,
)
from hotcold.policies.follower import PolicyConfig, pack_policy, state_dtype
from hotcold.radio import LinkBudget
from hotcold.rng import STREAM_POLICY, stream_keys

__all__ = ["BatchDecision", "Controller", "ControllerBatch", "Decision", "Pose"]

_INDICATION = {HOT: "hot", COLD: "cold"}
_WINDOW = {
    WINDOW_OPEN: "open",
    WINDOW_CLOSED_FIRST: "closed",
    WINDOW_CLOSED_SECOND: "closed",
    WINDOW_CLEARED: "cleared",
}
_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class Pose:
    """A robot's pose as its odometry knows it: position [m] and heading [rad]."""

    x: float
    y: float
    heading: float


@dataclass(frozen=True)
class Decision:
    """What one robot should do this cycle."""

    move: bool  # drive one step along ``heading``
    heading: float  # commanded heading [rad] in [0, 2π), in the pose's frame
    turn: float  # rotation this asks for [rad] in [-π, π): + is counter-clockwise
    halted: bool  # too close to the target: stay
    indication: str | None  # "hot" or "cold" when a window pair was compared this cycle
    #: what the reading did to the samples window: "open" (entered it), "closed" (completed
    #: it), "cleared" (emptied it: a reading while turning, prototype variant) or None
    window: str | None = None
    window_dbm: float | None = None  # the value of the window this reading completed


@dataclass(frozen=True)
class BatchDecision:
    """What each robot of a batch should do this cycle (arrays over the batch)."""

    move: np.ndarray  # bool
    heading: np.ndarray  # float [rad]
    turn: np.ndarray  # float [rad]
    halted: np.ndarray  # bool
    indication: np.ndarray  # int: +1 hot, -1 cold, 0 no comparison
    window: np.ndarray | None = None  # int: what each reading did to its window (WINDOW_*)
    window_dbm: np.ndarray | None = None  # float: the value of a window completed, else NaN


class ControllerBatch:
    """``n`` independent robots driven by one policy configuration."""

    def __init__(self, policy: PolicyConfig, link: LinkBudget, n: int = 1) -> None:
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ReadingError(f"n: batch size must be an integer >= 1, got {n!r}")
        if not isinstance(policy, PolicyConfig):
            raise ReadingError(f"policy: expected a PolicyConfig, got {policy!r}")
        self.policy = policy
        self.link = link
        self.n = n
        self._spec = policy.spec()
        self._params = np.repeat(pack_policy(policy, link)[None], n)
        self._buf_size = policy.buffer_size()
        self._step_batch = batch_module(self._spec).step_batch
        self.reset()

    def reset(
        self, seed: int | None = None, headings: float | Sequence[float] | np.ndarray = 0.0
    ) -> None:
        """Forget all readings; set the robots' headings [rad].

        ``seed`` keys the policy's own random stream (``hotcold.rng.STREAM_POLICY``): robot
        ``i`` of the batch draws as the simulator's run of seed ``seed + i`` does (``None``:
        seed 0). Only the particle filter draws random numbers; the other policies' decisions
        do not depend on it.
        """
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise ReadingError(f"seed: expected a non-negative integer or None, got {seed!r}")
        h = self._vector("headings", headings, broadcast=True)
        self.seed = seed
        self._state = np.zeros(self.n, dtype=state_dtype(self._spec))
        base = 0 if seed is None else seed
        stream_keys(
            np.arange(base, base + self.n, dtype=np.int64), STREAM_POLICY, self._state["rng_key"]
        )
        self._buf = np.zeros((self.n, self._buf_size))
        self.heading = np.mod(h, _TWO_PI)
        self.x = np.full(self.n, np.nan)
        self.y = np.full(self.n, np.nan)

    def step(
        self,
        readings: float | Sequence[float | None] | np.ndarray,
        *,
        x: Sequence[float] | np.ndarray | None = None,
        y: Sequence[float] | np.ndarray | None = None,
        heading: Sequence[float] | np.ndarray | None = None,
        antennas: Sequence[Sequence[float]] | np.ndarray | None = None,
        turning: bool | Sequence[bool] | np.ndarray | None = None,
    ) -> BatchDecision:
        """Feed one reading per robot [dBm]; NaN or None marks a missing reading.

        ``x``, ``y`` (odometry position [m]) and ``heading`` [rad] give the robots' poses;
        without a heading the controller assumes that its last commanded heading was
        executed. A policy that needs the position raises :class:`ReadingError` without
        ``x`` and ``y``. ``antennas``: for a three-antenna robot (trilateration
        ``three_probe``), one row ``[x1, y1, z1, x2, y2, z2]`` per robot with the extra
        antennas' positions and readings (NaN: missing); without it they count as missing.
        ``turning``: whether each robot is turning (a rotation or an avoidance manoeuvre in
        progress) as its reading arrives (default: none is); Hot-Cold's ``prototype``
        variant clears its window on such a reading.
        Infinite readings and wrong shapes raise :class:`ReadingError`; nothing of the
        controller's state changes then.
        """
        z = self._vector("readings", readings, allow_nan=True)
        if (x is None) != (y is None):
            raise ReadingError("pose: give both x and y, or neither")
        px = self.x if x is None else self._vector("x", x)
        py = self.y if y is None else self._vector("y", y)
        ph = self.heading if heading is None else np.mod(self._vector("heading", heading), _TWO_PI)
        if self.policy.needs_pose and np.isnan(px).any():
            raise ReadingError(
                f"pose: policy {self.policy.name!r} needs the robot's position (x, y) "
                "from odometry at every step"
            )
        aux = np.full((self.n, 6), np.nan)
        if antennas is not None:
            try:
                arr = np.asarray(antennas, dtype=float)
            except (TypeError, ValueError) as exc:
                raise ReadingError(f"antennas: expected numbers, got {antennas!r}") from exc
            if arr.shape != (self.n, 6) or np.isinf(arr).any():
                raise ReadingError(
                    f"antennas: expected finite values of shape ({self.n}, 6), "
                    f"got shape {arr.shape}"
                )
            aux[:] = arr
        turn_flags = np.zeros(self.n, dtype=np.bool_)
        if turning is not None:
            flags = np.atleast_1d(np.asarray(turning))
            if flags.dtype != np.bool_ or flags.shape not in ((1,), (self.n,)):
                raise ReadingError(f"turning: expected {self.n} boolean value(s), got {turning!r}")
            turn_flags[:] = flags
        window = np.zeros(self.n, dtype=np.int64)
        move = np.zeros(self.n, dtype=np.bool_)
        new_heading = np.zeros(self.n)
        halted = np.zeros(self.n, dtype=np.bool_)
        indication = np.zeros(self.n, dtype=np.int64)
        self._step_batch(
            self._params,
            self._state,
            self._buf,
            z,
            px,
            py,
            ph,
            move,
            new_heading,
            halted,
            indication,
            aux,
            turn_flags,
            window,
        )
        self.x, self.y = px.copy(), py.copy()
        turn = np.mod(new_heading - ph + math.pi, _TWO_PI) - math.pi
        self.heading = np.mod(new_heading, _TWO_PI)
        return BatchDecision(
            move, self.heading.copy(), turn, halted, indication, window, self._window_dbm(window)
        )

    def _window_dbm(self, window: np.ndarray) -> np.ndarray:
        """The value of the window each robot's reading completed (NaN where none)."""
        out = np.full(self.n, np.nan)
        for r in np.flatnonzero(window >= WINDOW_CLOSED_FIRST):
            out[r] = self._spec.window_value(self.policy, self._state[r], self._buf[r], window[r])
        return out

    def _vector(self, name: str, values, *, allow_nan: bool = False, broadcast: bool = False):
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
        if broadcast and arr.shape == (1,):
            arr = np.repeat(arr, self.n)
        if arr.shape != (self.n,):
            raise ReadingError(f"{name}: expected {self.n} value(s), got shape {arr.shape}")
        bad = np.isinf(arr) if allow_nan else ~np.isfinite(arr)
        if bad.any():
            raise ReadingError(f"{name}: values must be finite, got {arr[bad][0]!r}")
        return arr


class Controller:
    """One robot: ``reset(seed=…)``, then ``step(reading or None, pose or None)`` per broadcast.

    A reading is in dBm; ``None`` (or NaN) marks a lost packet. ``pose`` is the robot's
    odometry; without one the controller assumes its last command was executed (enough for
    Hot-Cold, which commands relative rotations). Policies that need the position
    (``PolicyConfig.needs_pose``) raise :class:`ReadingError` without a pose.
    """

    def __init__(self, policy: PolicyConfig, link: LinkBudget) -> None:
        self._batch = ControllerBatch(policy, link, 1)
        self.policy = policy
        self.link = link

    def reset(self, seed: int | None = None, heading: float = 0.0) -> None:
        """Forget all readings; set the robot's heading [rad]."""
        self._batch.reset(seed=seed, headings=heading)

    @property
    def heading(self) -> float:
        """The heading the controller believes the robot has [rad]."""
        return float(self._batch.heading[0])

    def step(
        self,
        reading: float | None,
        pose: Pose | None = None,
        antennas: Sequence[float] | None = None,
        *,
        turning: bool = False,
    ) -> Decision:
        """Feed one broadcast's reading; return the decision. ``antennas``: a three-antenna
        robot's extra antennas, ``[x1, y1, z1, x2, y2, z2]`` (see :class:`ControllerBatch`);
        ``turning``: the robot is turning as the reading arrives (see ``ControllerBatch``)."""
        if not isinstance(turning, (bool, np.bool_)):
            raise ReadingError(f"turning: expected True or False, got {turning!r}")
        if reading is not None and (
            isinstance(reading, bool) or not isinstance(reading, (int, float, np.floating))
        ):
            raise ReadingError(f"reading: expected a number in dBm or None, got {reading!r}")
        if pose is not None and not isinstance(pose, Pose):
            raise ReadingError(f"pose: expected a Pose or None, got {pose!r}")
        extra = None if antennas is None else [antennas]
        flag = [bool(turning)]
        if pose is None:
            d = self._batch.step([reading], antennas=extra, turning=flag)
        else:
            d = self._batch.step(
                [reading],
                x=[pose.x],
                y=[pose.y],
                heading=[pose.heading],
                antennas=extra,
                turning=flag,
            )
        value = float(d.window_dbm[0])
        return Decision(
            move=bool(d.move[0]),
            heading=float(d.heading[0]),
            turn=float(d.turn[0]),
            halted=bool(d.halted[0]),
            indication=_INDICATION.get(int(d.indication[0])),
            window=_WINDOW.get(int(d.window[0])),
            window_dbm=None if math.isnan(value) else value,
        )
