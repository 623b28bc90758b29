"""The whole system on loopback, in real time: ``hotcold demo``.

What runs, and how the data flows::

    simulated person (scenario's timed waypoints, hotcold.mobility via the runtime's SimWorld)
      carrying a sensor platform (hotcold.iot.platform: vitals, one signed UDP packet / 0.5 s)
        -> sensor node on the robot (hotcold.iot.node: RSSI of each packet from the radio model
           at the robot-person distance, positions attached, SQLite store, REST + SSE)
             -> the robot's RSSI source (hotcold.iot.rssi_source: the node's live stream)
                -> robot runtime (hotcold.runtime.loop.Follower: the compiled Hot-Cold
                   controller, the simulated drive of the testbed robot)
             -> Biospace (hotcold.iot.biospace): a Biobot for the node (found by DNS-SD on
                loopback, or named by URL), its service in the registry, the web dashboard

The robot's motion changes the distance, the distance changes the RSSI the node measures, the
RSSI drives the controller: the loop is closed over real sockets. Scenarios are the paper's
three testbed scenarios (section 5.2.2) in the 35 m x 40 m hall.
"""

from __future__ import annotations

import contextlib
import math
import secrets
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

from hotcold.errors import ConfigError
from hotcold.testbed.scenarios import SCENARIOS, scenario_config
from hotcold.testbed.scenarios import scenario as scenario_of

__all__ = ["Demo", "demo_config"]


def demo_config(number: int):
    """The ``SimConfig`` of testbed scenario ``number`` under normal noise: the simulator's
    testbed configuration (``hotcold.testbed.scenarios``: the hall and its walls kept off by
    the ultrasonic avoidance, robot 10 km/h with 2.5 s direction changes, SWS 4, φ 137°)."""
    if number not in SCENARIOS:
        raise ConfigError(f"--scenario: must be 1, 2 or 3, got {number!r}")
    return scenario_config(number, "normal")


class _LockedDrive:
    """The simulated drive behind one lock: the robot loop commands it while the node's
    receive path reads its pose."""

    def __init__(self, drive, lock: threading.Lock) -> None:
        self._drive, self._lock = drive, lock

    def __getattr__(self, name: str):
        attr = getattr(self._drive, name)
        if not callable(attr):
            return attr

        def locked(*args, **kwargs):
            with self._lock:
                return attr(*args, **kwargs)

        return locked


class _LockedRangers:
    """The range sensors read the drive's pose: under the same lock."""

    def __init__(self, rangers, lock: threading.Lock) -> None:
        self._rangers, self._lock = rangers, lock

    def ranges(self) -> tuple[float, float]:
        with self._lock:
            return self._rangers.ranges()


class Demo:
    """The running system (see the module docstring); :meth:`start`, :meth:`run`, :meth:`stop`."""

    def __init__(
        self,
        scenario: int = 3,
        *,
        seed: int = 1,
        http: tuple[str, int] = ("127.0.0.1", 8710),
        events: str | None = "desaturation@20",
        workdir: Path | None = None,
        discovery: bool = True,
        say: Callable[[str], None] = print,
    ) -> None:
        self.config = demo_config(scenario)
        self.scenario = scenario_of(scenario)
        self.seed = seed
        self.http = http
        self.events = events
        self.discovery = discovery
        self.say = say
        self._tmp = (
            None if workdir is not None else tempfile.TemporaryDirectory(prefix="hotcold-demo-")
        )
        self.workdir = Path(workdir) if workdir is not None else Path(self._tmp.name)
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._parts: list[Callable[[], None]] = []  # closers, run in reverse order
        self.node = self.biospace = self.server = self.world = self.follower = None
        self.token: str | None = None
        self.url: str | None = None
        self.last_tick = None

    # --- life ----------------------------------------------------------------------------
    def start(self) -> Demo:
        try:
            self._start()
        except BaseException:
            self.stop()
            raise
        return self

    def _start(self) -> None:
        from hotcold.iot.auth import TokenStore
        from hotcold.iot.biospace import BiospaceConfig, serve
        from hotcold.iot.keys import add_platform, load_keys
        from hotcold.iot.node import NodeConfig, start_node
        from hotcold.iot.platform import SensorPlatform, run_platform
        from hotcold.iot.rssi import FunctionPositions, RadioModelRssi
        from hotcold.iot.rssi_source import NodeRssiSource
        from hotcold.iot.vitals import parse_events
        from hotcold.policies import Controller
        from hotcold.runtime.adapters.sim import SimWorld
        from hotcold.runtime.clock import MonotonicClock
        from hotcold.runtime.loop import Follower, LoopConfig
        from hotcold.safety import pack_safety

        cfg = self.config
        events = parse_events(self.events)
        keys = self.workdir / "keys.json"
        key = load_keys(keys)["P1"] if keys.exists() else add_platform(keys, "P1")
        db = self.workdir / "node.db"
        realm = "demo-" + secrets.token_hex(4)
        clock = MonotonicClock()
        self.clock = clock

        def positions(thing: str, t: float):
            world = self.world  # made last, so that the walk starts with the robot's loop
            if world is None:
                return None, None
            with self._lock:
                pose = world.drive.pose()
                target = world.target(clock.now())
            return (round(pose.x, 3), round(pose.y, 3)), (round(target[0], 3), round(target[1], 3))

        rssi = RadioModelRssi(FunctionPositions(positions), radio=cfg.radio, seed=self.seed)
        deployment = secrets.token_bytes(32)  # this run's: the Biospace trusts only its node
        self.node = start_node(
            NodeConfig(db=db, keys=keys, node_id="robot-node", rssi=rssi, announce=self.discovery,
                       realm=realm, synchronous="NORMAL", deployment_key=deployment)
        )  # fmt: skip
        self._parts.append(self.node.stop)
        store = TokenStore(db)
        try:
            self.token = store.create("demo-" + secrets.token_hex(3), ("read",))
        finally:
            store.close()

        space, server = serve(
            BiospaceConfig(
                name="biospace",
                tokens=db,
                token=self.token,
                nodes=() if self.discovery else (self.node.url,),
                discovery=self.discovery,
                announce=self.discovery,
                realm=realm,
                health_s=0.5,
                deployment_key=deployment,
            ),
            *self.http,
        )
        self.biospace, self.server = space, server
        self._parts.append(server.stop)
        self.url = server.url + "/"
        if self.discovery:  # the static list is the fallback where multicast does not work
            threading.Timer(3.0, self._fallback_to_static).start()

        # the world: the person's walk and the robot's drive, on the real clock
        world = SimWorld(cfg, self.seed, clock)
        drive = _LockedDrive(world.drive, self._lock)
        self.world = world

        # the person's sensor platform broadcasting to the node
        platform = SensorPlatform("P1", key, seed=self.seed, events=events)
        sender = threading.Thread(
            target=run_platform,
            args=(platform, self.node.udp_address),
            kwargs={"stop": self._stop},
            name="sensor-platform",
            daemon=True,
        )
        sender.start()
        self._parts.append(lambda: sender.join(2.0))
        self._parts.append(self._stop.set)

        # the robot: the runtime's loop, RSSI from the node it carries
        source = NodeRssiSource(self.node.url, self.token, thing="P1", clock=clock.now,
                                lost_after_s=10.0)  # fmt: skip
        self._parts.append(source.close)
        ctl = Controller(cfg.policy, cfg.radio.link_budget())
        ctl.reset(self.seed, world.drive.heading)

        def truth(t: float) -> float:
            with self._lock:
                return world.distance(t)

        self.follower = Follower(
            ctl,
            source,
            drive,
            clock=clock,
            safety=pack_safety(cfg.robot.safety),
            rangers=_LockedRangers(world.rangers(), self._lock),
            odometry=drive,
            config=LoopConfig(
                period_s=cfg.cycle_s, speed_mps=cfg.robot.speed_kmh / 3.6, stale_periods=40
            ),
            truth=truth,
            on_tick=self._on_tick,
        )

    def _fallback_to_static(self) -> None:
        space, node = self.biospace, self.node
        if space is None or node is None or self._stop.is_set() or space.bots:
            return
        loop = space._loop
        if loop is not None and not loop.is_closed():
            loop.call_soon_threadsafe(space.add_node, node.url)

    def _on_tick(self, status) -> None:
        self.last_tick = status

    def run(self, duration_s: float | None = None, *, report_s: float = 5.0) -> None:
        """Follow until ``duration_s`` (None: until Ctrl-C), with a status line every
        ``report_s`` seconds; the rest of the system keeps running if the robot stops."""
        t0 = time.monotonic()
        end = math.inf if duration_s is None else t0 + duration_s
        reporter = threading.Thread(target=self._report, args=(report_s,), daemon=True)
        reporter.start()
        summary = self.follower.run(duration_s)
        if summary.stop_reason != "duration":
            self.say(f"robot stopped: {summary.stop_reason}")
            while time.monotonic() < end and not self._stop.wait(0.2):
                pass

    def _report(self, every_s: float) -> None:
        while not self._stop.wait(every_s):
            st = self.last_tick
            if st is None:
                continue
            with self._lock:
                p = self.world.drive.pose()
                tx, ty = self.world.target(self.clock.now())
            rssi = "-" if st.rssi_dbm is None else f"{st.rssi_dbm:6.1f} dBm"
            self.say(
                f"t {st.time_s:5.1f} s  person ({tx:4.1f}, {ty:4.1f})  robot ({p.x:4.1f}, "
                f"{p.y:4.1f})  distance {math.hypot(p.x - tx, p.y - ty):5.1f} m  RSSI {rssi}  "
                f"{st.action}{' (halted)' if st.halted else ''}"
            )

    def stop(self) -> None:
        """Stop everything, newest first; safe to call twice. A second Ctrl-C or SIGTERM
        (``KeyboardInterrupt``, ``cli.signals``) while it runs does not cut it short: every
        part is still stopped and the temporary folder (keys, database) removed, and the
        interruption is raised after."""
        self._stop.set()
        interrupted: BaseException | None = None
        while self._parts:
            closer = self._parts.pop()
            try:
                closer()
            except KeyboardInterrupt as exc:
                interrupted = exc
            except Exception:  # noqa: BLE001, S110 - one part's failure stops no other
                pass
        if self._tmp is not None:
            with contextlib.suppress(OSError):
                self._tmp.cleanup()
            self._tmp = None
        if interrupted is not None:
            raise interrupted

    def __enter__(self) -> Demo:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
