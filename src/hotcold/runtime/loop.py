"""The robot runtime's sense–decide–act loop.

Once per broadcast period (0.5 s) the loop

1. **senses**: polls the RSSI source and validates every reading it returns (a reading that
   is not finite, outside [-150, 20] dBm, or older than the one before is rejected, counted
   by reason and logged, never passed on);
2. **decides**: feeds the accepted readings to the single-robot ``Controller`` (the compiled
   decision core the simulator runs), oldest first; a period in which nothing acceptable
   arrived is fed as one lost reading (``None``), as the simulator feeds a lost packet;
3. **acts**: turns the decision into drive commands. A direction change is
   ``drive.rotate(turn)`` followed by ``drive.forward(speed)`` once the rotation is done; a
   decision not to move stops the drive.

Between broadcasts the loop wakes every ``control_period_s`` (0.05 s) to sequence the
motions and to consult the safety stage, the compiled state machine the simulator's drive
runs (``hotcold.safety``, through ``SafetyStage``): while the robot would drive forward the
stage reads the two ultrasonic ranges and yields the drive primitive, forward, stand, or a
manoeuvre's ``drive.reverse(d)`` and then ``drive.rotate(θ)``; the loop tells the stage when
the drive has ended each of the manoeuvre's primitives and starts the next one it yields.

Readings that arrive while a motion is in progress: every reading still goes to the
controller, in order, with the flag ``turning`` set while a rotation or a safety manoeuvre
is in progress (or planned). The paper's Algorithm 1 counts such readings in its windows
(as the simulator does while a turn takes its cycles); the ``prototype`` variant clears its
window on them (PROTOTYPE.md). A direction change asked for while the drive is busy is
queued after the motion in progress (after the whole manoeuvre, if one is in progress); a
decision to stand stops forward driving at once but lets a rotation or manoeuvre in
progress finish.

The loop always tells the drive to stop before it returns or raises: at the end of the run,
on Ctrl-C (``KeyboardInterrupt`` propagates after the stop), when the source is lost
(``SourceLost``) or fails, when a drive or range-sensor call raises, and when no valid
reading has arrived for ``stale_periods`` periods. Each ends the run with a reason in its
:class:`RunSummary`.
"""

from __future__ import annotations

import logging
import math
import time
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass, field

from hotcold.errors import ConfigError, HotColdError
from hotcold.runtime.log import ReadingLog, Row
from hotcold.runtime.protocols import (
    Clock,
    Drive,
    Odometry,
    RangeSensors,
    Reading,
    RssiSource,
    SourceLost,
)
from hotcold.safety import FORWARD, RESUME, REVERSE, STAND, SafetyStage

__all__ = ["MAX_DBM", "MIN_DBM", "Follower", "LoopConfig", "RunSummary", "TickStatus"]

log = logging.getLogger("hotcold.runtime")

#: readings outside this range are not RSSI values of a received packet [dBm]
MIN_DBM = -150.0
MAX_DBM = 20.0
#: how many tick latencies a loop keeps (about 14 h of broadcasts)
LATENCY_HISTORY = 100_000
_EPS = 1e-9  # [s] times this close count as equal (tick times are sums of periods)


@dataclass(frozen=True)
class LoopConfig:
    """The loop's timing and limits."""

    period_s: float = 0.5  # broadcast period: one decision step per period
    speed_mps: float = 2.0  # forward speed commanded [m/s]
    control_period_s: float = 0.05  # motion sequencing and range checks between broadcasts
    stale_periods: int = 10  # stop after this many periods without a valid reading
    min_dbm: float = MIN_DBM
    max_dbm: float = MAX_DBM

    def __post_init__(self) -> None:
        for name, lo in (("period_s", 1e-3), ("control_period_s", 1e-4)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= 3600):
                raise ConfigError(f"{name}: must be a time in [{lo}, 3600] s, got {v!r}")
        if self.control_period_s > self.period_s:
            raise ConfigError(
                f"control_period_s: must not exceed period_s ({self.period_s}), "
                f"got {self.control_period_s!r}"
            )
        v = self.speed_mps
        if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 < v <= 100):
            raise ConfigError(f"speed_mps: must be a speed in (0, 100] m/s, got {v!r}")
        s = self.stale_periods
        if isinstance(s, bool) or not isinstance(s, int) or not 1 <= s <= 1_000_000:
            raise ConfigError(f"stale_periods: must be an integer in [1, 1000000], got {s!r}")
        if not (math.isfinite(self.min_dbm) and math.isfinite(self.max_dbm)) or not (
            self.min_dbm < self.max_dbm
        ):
            raise ConfigError(
                f"min_dbm, max_dbm: must be finite with min < max, got "
                f"{self.min_dbm!r}, {self.max_dbm!r}"
            )


@dataclass
class RunSummary:
    """What a run did and why it ended."""

    stop_reason: str = ""  # "duration", "source lost: …", "stale: …", "drive failed: …", …
    ok: bool = True  # False when a fault (not the duration or the source's end) ended it
    duration_s: float = 0.0
    ticks: int = 0
    steps: int = 0  # controller steps (readings fed, lost ones included)
    accepted: int = 0  # valid RSSI readings fed
    lost: int = 0  # packets the source reported lost
    missing: int = 0  # periods in which nothing acceptable arrived
    rejected: Counter = field(default_factory=Counter)  # reason -> count
    turns: int = 0  # direction changes the controller asked for
    halts: int = 0  # steps in which the controller halted
    avoidances: int = 0  # manoeuvres the safety stage started
    bad_ranges: int = 0  # range readings that were neither a distance nor NaN
    drive_stopped: bool = False  # the final stop reached the drive
    source_lost: bool = False  # the source ended (a replay's end) or went away


@dataclass(frozen=True)
class TickStatus:
    """What the loop knows after a broadcast period (for a live status line)."""

    time_s: float  # since the start of the run
    rssi_dbm: float | None  # the newest valid reading of the period, if any
    window_dbm: float | None  # the newest window value
    compared_dbm: tuple[float, ...]  # the window values of the newest comparison
    indication: str | None  # its hot/cold indication
    action: str  # "forward", "stand", "rotate", "avoid", …
    halted: bool
    distance_m: float | None  # the true distance, where known (simulation)
    summary: RunSummary


class _StopRun(HotColdError):
    """Ends a run (internal: ``Follower.run`` turns it into the summary's stop reason)."""

    def __init__(self, reason: str, ok: bool = False) -> None:
        super().__init__(reason)
        self.reason = reason
        self.ok = ok


class Follower:
    """The sense–decide–act loop of one robot (module docstring).

    ``controller``: a ``hotcold.policies.Controller`` (reset by the caller); ``source``,
    ``drive``, ``rangers``, ``odometry``, ``clock``: adapters of
    ``hotcold.runtime.protocols``; ``safety``: the safety rule's ``SAFETY_DTYPE`` record
    (``hotcold.safety.pack_safety(name)``; None: no rule); ``log``: where every reading and
    decision is written (CSV, :class:`hotcold.runtime.log.ReadingLog`); ``truth``: the true
    robot–target distance at a time, where known (a simulated world), only logged and
    shown; ``on_tick``: called with a :class:`TickStatus` after every period.
    """

    def __init__(
        self,
        controller,
        source: RssiSource,
        drive: Drive,
        *,
        clock: Clock,
        safety=None,
        rangers: RangeSensors | None = None,
        odometry: Odometry | None = None,
        config: LoopConfig | None = None,
        log: ReadingLog | None = None,
        truth: Callable[[float], float] | None = None,
        on_tick: Callable[[TickStatus], None] | None = None,
    ) -> None:
        self.controller = controller
        self.source = source
        self.drive = drive
        self.clock = clock
        self.rangers = rangers
        self.odometry = odometry
        self.config = config or LoopConfig()
        self.log = log
        self.truth = truth
        self.on_tick = on_tick
        self._stage = SafetyStage(safety)
        self._needs_pose = bool(getattr(controller.policy, "needs_pose", False))
        self.summary = RunSummary()
        self.latencies_s: deque[float] = deque(maxlen=LATENCY_HISTORY)
        self._next: tuple[int, float] | None = None  # the stage's primitive to start next
        self._stage_busy = False  # the drive executes the stage's primitive
        self._turns: deque[float] = deque()  # the controller's rotations still to start
        self._busy_kind = ""  # what the drive is doing: "rotate", "reverse" or ""
        self._want_forward = False  # the controller's latest decision: drive on
        self._forward = False  # forward driving commanded and not since stopped
        self._last_time: float | None = None
        self._periods_without = 0
        self._windows: list[float] = []  # window values since the last comparison
        self._compared: tuple[float, ...] = ()
        self._newest_window: float | None = None
        self._indication: str | None = None
        self._halted = False
        self._t0 = 0.0

    # -- the run -------------------------------------------------------------------------

    def run(self, duration_s: float | None = None) -> RunSummary:
        """Run until ``duration_s`` seconds have passed (None: until the source ends or a
        fault stops it). Returns the summary; re-raises ``KeyboardInterrupt`` after
        stopping the drive (the summary is then in ``self.summary``)."""
        if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
            raise ConfigError(
                f"duration_s: must be a positive number of seconds or None, got {duration_s!r}"
            )
        cfg = self.config
        s = self.summary
        clock = self.clock
        self._t0 = t0 = clock.now()
        end = math.inf if duration_s is None else t0 + duration_s
        k = 0
        try:
            while True:
                now = clock.now()
                if now >= end - _EPS:
                    raise _StopRun("duration", ok=True)
                next_tick = t0 + k * cfg.period_s
                if now >= next_tick - _EPS:
                    s.ticks = k + 1  # periods begun, this one included
                    started = time.perf_counter()
                    self._tick(now)
                    self._control(now)
                    self.latencies_s.append(time.perf_counter() - started)
                    k += 1
                    next_tick = t0 + k * cfg.period_s
                else:
                    self._control(now)
                wake = now + cfg.control_period_s
                if wake > next_tick - _EPS:  # land on the tick itself, not just before it
                    wake = next_tick
                clock.sleep_until(min(wake, end))
        except _StopRun as stop:
            s.stop_reason = stop.reason
            s.ok = stop.ok
        except KeyboardInterrupt:
            s.stop_reason = "interrupted"
            s.ok = False
            raise
        except BaseException as exc:  # a bug or an unexpected error: stop, then re-raise
            s.stop_reason = f"error: {type(exc).__name__}: {exc}"
            s.ok = False
            raise
        finally:
            s.duration_s = clock.now() - t0
            self._shutdown()
        return s

    def _shutdown(self) -> None:
        s = self.summary
        try:
            self.drive.stop()
            s.drive_stopped = True
        except Exception as exc:  # noqa: BLE001 - the stop is tried whatever failed before
            log.error("the final drive stop failed: %s", exc)
        for name, part in (("source", self.source), ("drive", self.drive)):
            try:
                part.close()
            except Exception as exc:  # noqa: BLE001
                log.warning("closing the %s failed: %s", name, exc)
        if self.log is not None:
            self.log.write(
                Row(
                    received_s=self._rel(self.clock.now()),
                    event="stop",
                    reason=s.stop_reason,
                )
            )
            self.log.close()

    def _rel(self, t: float) -> float:
        return t - self._t0

    # -- sense and decide ----------------------------------------------------------------

    def _tick(self, now: float) -> None:
        s = self.summary
        try:
            readings = self.source.poll(now)
        except SourceLost as exc:
            s.source_lost = True
            raise _StopRun(f"source lost: {exc}") from None
        except Exception as exc:  # noqa: BLE001 - a failing source stops the robot
            raise _StopRun(f"source failed: {type(exc).__name__}: {exc}") from None
        if not isinstance(readings, (list, tuple)):
            readings = [readings]
        turning = self._turning()
        pose = self._pose() if self._needs_pose else None
        fed = 0
        newest = None
        for r in readings:
            reason = self._reject_reason(r)
            if reason is not None:
                s.rejected[reason] += 1
                log.warning("reading rejected (%s): %r", reason, r)
                self._log_reading(now, r, "rejected", None, turning, reason=reason)
                continue
            self._last_time = r.time_s
            if r.rssi_dbm is None:
                s.lost += 1
                event = "lost"
            else:
                s.accepted += 1
                event = "ok"
                newest = float(r.rssi_dbm)
            d = self._step(None if r.rssi_dbm is None else float(r.rssi_dbm), pose, turning)
            self._log_reading(now, r, event, d, turning)
            fed += 1
        if fed == 0:  # nothing acceptable this period: a lost broadcast
            s.missing += 1
            d = self._step(None, pose, turning)
            self._log_reading(now, None, "missing", d, turning)
        if newest is None:
            self._periods_without += 1
            if self._periods_without >= self.config.stale_periods:
                raise _StopRun(
                    f"stale: no valid reading for {self._periods_without} period"
                    f"{'' if self._periods_without == 1 else 's'} "
                    f"({self._periods_without * self.config.period_s:g} s)"
                )
        else:
            self._periods_without = 0
        if self.on_tick is not None:
            self.on_tick(
                TickStatus(
                    time_s=self._rel(now),
                    rssi_dbm=newest,
                    window_dbm=self._newest_window,
                    compared_dbm=self._compared,
                    indication=self._indication,
                    action=self._action(),
                    halted=self._halted,
                    distance_m=self._distance(now),
                    summary=s,
                )
            )

    def _reject_reason(self, r) -> str | None:
        cfg = self.config
        if not isinstance(r, Reading):
            return "not a reading"
        t = r.time_s
        if isinstance(t, bool) or not isinstance(t, (int, float)):
            return "time not a number"
        if not math.isfinite(t):
            return "time not finite"
        if self._last_time is not None and t < self._last_time:
            return "time went backwards"
        if r.seq is not None and (isinstance(r.seq, bool) or not isinstance(r.seq, int)):
            return "sequence number not an integer"
        z = r.rssi_dbm
        if z is None:
            return None
        if isinstance(z, bool) or not isinstance(z, (int, float)):
            return "rssi not a number"
        if math.isnan(z):
            return "rssi NaN"
        if math.isinf(z):
            return "rssi infinite"
        if z > cfg.max_dbm:
            return f"rssi above {cfg.max_dbm:g} dBm"
        if z < cfg.min_dbm:
            return f"rssi below {cfg.min_dbm:g} dBm"
        return None

    def _step(self, reading: float | None, pose, turning: bool):
        d = self.controller.step(reading, pose, turning=turning)
        s = self.summary
        s.steps += 1
        if d.window_dbm is not None:
            self._newest_window = d.window_dbm
            self._windows = [*self._windows[-99:], d.window_dbm]
        if d.indication is not None:
            self._indication = d.indication
            self._compared = tuple(self._windows)
            self._windows = []
        self._halted = d.halted
        if d.halted:
            s.halts += 1
        if not d.move:
            self._want_forward = False
            self._guard(self._stop_forward)
        else:
            self._want_forward = True
            if d.turn != 0.0:
                s.turns += 1
                self._turns.append(d.turn)
        return d

    # -- act -----------------------------------------------------------------------------

    def _guard(self, call, *args) -> None:
        try:
            call(*args)
        except _StopRun:
            raise
        except Exception as exc:  # noqa: BLE001 - a failing drive stops the robot
            raise _StopRun(f"drive failed: {type(exc).__name__}: {exc}") from None

    def _stop_forward(self) -> None:
        if self._forward:
            self.drive.stop()
            self._forward = False

    def _busy(self) -> bool:
        try:
            busy = bool(self.drive.busy())
        except Exception as exc:  # noqa: BLE001
            raise _StopRun(f"drive failed: {type(exc).__name__}: {exc}") from None
        if not busy:
            self._busy_kind = ""
            if self._stage_busy:  # the stage's primitive has ended: the stage says what next
                self._stage_busy = False
                self._plan_next(*self._stage.done())
        return busy

    def _plan_next(self, primitive: int, value: float) -> None:
        """Keep the stage's next primitive to start (a rotation by 0 is over at once)."""
        while primitive != RESUME and value == 0.0:
            primitive, value = self._stage.done()
        self._next = None if primitive == RESUME else (primitive, value)

    def _turning(self) -> bool:
        """A rotation or a safety manoeuvre is in progress, or still to start."""
        return self._busy() or self._next is not None or bool(self._turns)

    def _control(self, now: float) -> None:
        # a motion that ends at once (an instant turn) lets the next start in the same
        # step; a few at most, so that a robot hemmed in cannot spin here
        for _ in range(4):
            if self._busy():
                return
            if self._next is not None:  # the safety manoeuvre's next primitive
                primitive, value = self._next
                self._next = None
                kind = "reverse" if primitive == REVERSE else "rotate"
                self._start(kind, value)
                self._stage_busy = True
                continue
            if self._turns:
                self._start("rotate", self._turns.popleft())
                continue
            primitive, value = self._stage.step(self._want_forward, *self._ranges())
            if primitive == STAND:
                self._guard(self._stop_forward)
                return
            if primitive != FORWARD:
                self._avoid(now, primitive, value)
                continue
            if not self._forward:
                self._guard(self.drive.forward, self.config.speed_mps)
                self._forward = True
            return

    def _start(self, kind: str, value: float) -> None:
        self._forward = False
        self._guard(self.drive.rotate if kind == "rotate" else self.drive.reverse, value)
        self._busy_kind = kind

    def _ranges(self) -> tuple[float, float]:
        """The two ranges, where the robot would drive on and the rule reads them (else
        NaN: the stage sees nothing)."""
        if not self._want_forward or self.rangers is None or not self._stage.senses:
            return math.nan, math.nan
        try:
            left, right = self.rangers.ranges()
        except Exception as exc:  # noqa: BLE001 - blind sensors stop the robot
            raise _StopRun(f"range sensors failed: {type(exc).__name__}: {exc}") from None
        return self._range(left), self._range(right)

    def _avoid(self, now: float, primitive: int, value: float) -> None:
        """The stage has started a manoeuvre with ``(primitive, value)``: count and log it,
        stop forward driving, and keep the primitive to start."""
        self.summary.avoidances += 1
        st = self._stage.state[0]
        left, right = float(st["left_m"]), float(st["right_m"])
        back_m = value if primitive == REVERSE else 0.0
        turn_rad = self._stage.turn_rad
        log.info(
            "obstacle: left %.2f m, right %.2f m: back %.2f m, turn %.1f°",
            left,
            right,
            back_m,
            math.degrees(turn_rad),
        )
        self._plan_next(primitive, value)
        if self.log is not None:
            self.log.write(
                Row(
                    received_s=self._rel(now),
                    event="avoid",
                    turn_rad=turn_rad,
                    reason=f"left {left:.3f} m, right {right:.3f} m, back {back_m:.3f} m",
                )
            )
        self._guard(self._stop_forward)

    def _range(self, v) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.summary.bad_ranges += 1
            return math.nan
        if math.isnan(v):
            return math.nan
        if not math.isfinite(v) or v < 0:
            self.summary.bad_ranges += 1
            return math.nan
        return float(v)

    def _action(self) -> str:
        if self._busy_kind == "reverse" or (self._next is not None and self._next[0] == REVERSE):
            return "avoid"
        if self._busy_kind == "rotate" or self._next is not None or self._turns:
            return "rotate"
        if self._halted:
            return "halt"
        return "forward" if self._want_forward else "stand"

    def _pose(self):
        if self.odometry is None:
            return None
        try:
            return self.odometry.pose()
        except Exception as exc:  # noqa: BLE001
            raise _StopRun(f"odometry failed: {type(exc).__name__}: {exc}") from None

    def _distance(self, now: float) -> float | None:
        if self.truth is None:
            return None
        return float(self.truth(now))

    def _log_reading(self, now, r, event, d, turning, reason="") -> None:
        if self.log is None:
            return
        pose = None
        if self.odometry is not None:
            try:
                pose = self.odometry.pose()
            except Exception:  # noqa: BLE001 - the log is no reason to stop
                pose = None
        raw_time = getattr(r, "time_s", None)
        t = raw_time - self._t0 if isinstance(raw_time, (int, float)) else math.nan
        self.log.write(
            Row(
                received_s=self._rel(now),
                time_s=t,
                seq=getattr(r, "seq", None),
                rssi=getattr(r, "rssi_dbm", None),
                event=event,
                reason=reason,
                turning=turning,
                decision=d,
                pose=pose,
                distance_m=self._distance(now),
            )
        )
