"""Example 3: the robot runtime with your own drive adapter.

The runtime (``hotcold.runtime.loop.Follower``) talks to hardware through small interfaces
(``hotcold.runtime.protocols``: RssiSource, Drive, RangeSensors, Odometry, Clock). Here the
radio, the range sensors and the motors are the simulator's own adapters, in the paper's hall,
and the drive is wrapped by an adapter of our own that counts the commands it is given: put
your motor code in its methods and the same loop drives your robot.

Run: .venv/bin/python examples/03_your_robot.py
"""

from collections import Counter

from hotcold.policies import Controller
from hotcold.runtime.adapters.sim import SimRadio, SimWorld
from hotcold.runtime.clock import SimClock
from hotcold.runtime.loop import Follower, LoopConfig
from hotcold.safety import pack_safety
from hotcold.sim import SimConfig


class CountingDrive:
    """A Drive adapter: forwards every command to ``inner`` and counts it."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.commands: Counter = Counter()

    def forward(self, speed_mps: float) -> None:
        self.commands["forward"] += 1
        self.inner.forward(speed_mps)

    def rotate(self, angle_rad: float) -> None:
        self.commands["rotate"] += 1
        self.inner.rotate(angle_rad)

    def reverse(self, distance_m: float) -> None:
        self.commands["reverse"] += 1
        self.inner.reverse(distance_m)

    def stop(self) -> None:
        self.commands["stop"] += 1
        self.inner.stop()

    def busy(self) -> bool:
        return self.inner.busy()

    def pose(self):
        return self.inner.pose()

    def close(self) -> None:
        self.inner.close()


def main() -> None:
    cfg = SimConfig.preset("prototype")  # the paper's robot: 10 km/h, ultrasonic avoidance
    clock = SimClock()  # simulated time: the 120 s below take well under a second
    world = SimWorld(cfg, seed=1, clock=clock)
    drive = CountingDrive(world.drive)
    controller = Controller(cfg.policy, cfg.radio.link_budget())
    controller.reset(seed=1, heading=world.drive.pose().heading)
    follower = Follower(
        controller,
        SimRadio(world),
        drive,
        clock=clock,
        safety=pack_safety(cfg.robot.safety),
        rangers=world.rangers(),
        odometry=drive,
        config=LoopConfig(period_s=cfg.cycle_s, speed_mps=cfg.robot.speed_kmh / 3.6),
        truth=world.distance,
    )
    summary = follower.run(duration_s=120.0)

    print(f"stopped after {summary.duration_s:.0f} s: {summary.stop_reason}")
    print(
        f"readings {summary.accepted}, lost {summary.lost}, turns {summary.turns}, "
        f"avoidance manoeuvres {summary.avoidances}"
    )
    print(
        f"drive commands: {dict(drive.commands)}; robot-person distance now "
        f"{world.distance():.1f} m"
    )


if __name__ == "__main__":
    main()
