"""A LEGO EV3 robot's drive and ultrasonic sensors through ``python-ev3dev2``
(``pip install 'hotcold[ev3]'``; run on the EV3 brick under ev3dev).

Drive: ``ev3dev2.motor.MoveDifferential`` on two large motors, with the testbed robot's
geometry (PROTOTYPE.md: wheels of 8 cm diameter, 17.5 cm track width). ``forward`` runs
both motors at the speed given; ``rotate`` and ``reverse`` start a turn in place
(``turn_left`` / ``turn_right``) or a straight reversal (``on_for_distance`` backwards)
without blocking, and ``busy`` is true until the motors stop. Its odometry is
MoveDifferential's (``odometry_start``: x, y in mm and the heading θ).

Range sensors: two ``ev3dev2.sensor.lego.UltrasonicSensor`` (left and right front
corners); a reading of 255 cm (the sensor's "no echo") is NaN.
"""

from __future__ import annotations

import math

from hotcold.errors import HotColdError
from hotcold.policies.controller import Pose
from hotcold.runtime.adapters import require

__all__ = [
    "Ev3Drive",
    "Ev3Rangers",
    "MAX_RPM",
    "PROTOTYPE_TRACK_MM",
    "PROTOTYPE_WHEEL_MM",
    "max_speed_mps",
    "speed_warning",
]

PROTOTYPE_WHEEL_MM = 80.0  # wheel diameter
PROTOTYPE_TRACK_MM = 175.0  # track width
NO_ECHO_CM = 255.0
MAX_RPM = 170.0  # the EV3 large motor's top speed (1050 °/s)


def max_speed_mps(wheel_mm: float = PROTOTYPE_WHEEL_MM) -> float:
    """The fastest the drive goes straight: the large motor's top speed on these wheels
    (170 rpm × π × 8 cm = 0.712 m/s, 2.56 km/h, on the prototype's wheels)."""
    return MAX_RPM / 60.0 * math.pi * wheel_mm / 1000.0


def speed_warning(speed_mps: float, wheel_mm: float = PROTOTYPE_WHEEL_MM) -> str | None:
    """A warning when ``speed_mps`` is more than the drive can do (it is then driven at its
    top speed, and the follower's steps are shorter than its configuration says), else None."""
    top = max_speed_mps(wheel_mm)
    if speed_mps <= top * (1 + 1e-9):
        return None
    return (
        f"the EV3 drive goes at most {top:.2f} m/s ({top * 3.6:.2f} km/h: the large motor's "
        f"{MAX_RPM:g} rpm on {wheel_mm:g} mm wheels); the configured {speed_mps * 3.6:g} km/h "
        f"is driven at {top * 3.6:.2f} km/h (give --speed {top * 3.6:.2f} or less to match)"
    )


def _device_error(what: str, exc: BaseException) -> HotColdError:
    return HotColdError(
        f"ev3: {what} not found ({type(exc).__name__}: {exc}); is it plugged into that port "
        "and is this an EV3 running ev3dev?"
    )


class Ev3Drive:
    """``Drive`` and ``Odometry`` of an EV3 differential robot."""

    def __init__(
        self,
        left_port: str = "outA",
        right_port: str = "outB",
        *,
        wheel_mm: float = PROTOTYPE_WHEEL_MM,
        track_mm: float = PROTOTYPE_TRACK_MM,
        rotate_rpm: float = 30.0,
        reverse_rpm: float = 30.0,
    ) -> None:
        motor = require("ev3dev2.motor", "ev3", "--drive ev3")
        wheel_mod = require("ev3dev2.wheel", "ev3", "--drive ev3")
        for name, v in (
            ("wheel_mm", wheel_mm),
            ("track_mm", track_mm),
            ("rotate_rpm", rotate_rpm),
            ("reverse_rpm", reverse_rpm),
        ):
            if not (math.isfinite(v) and v > 0):
                raise HotColdError(f"ev3: {name} must be positive, got {v!r}")
        diameter = float(wheel_mm)

        class PrototypeWheel(wheel_mod.Wheel):
            def __init__(self) -> None:
                super().__init__(diameter, 20.0)

        self._motor = motor
        self.wheel_mm = diameter
        self.rotate_rpm = rotate_rpm
        self.reverse_rpm = reverse_rpm
        try:
            self.mdiff = motor.MoveDifferential(left_port, right_port, PrototypeWheel, track_mm)
        except Exception as exc:  # noqa: BLE001 - DeviceNotFound and friends
            raise _device_error(f"the motors on {left_port} and {right_port}", exc) from None
        self._turning = False
        self.closed = False
        try:
            self.mdiff.odometry_start(theta_degrees_start=0.0)
            self._odometry = True
        except Exception:  # noqa: BLE001 - an older library without odometry
            self._odometry = False

    def _rpm_of(self, speed_mps: float) -> float:
        """Wheel revolutions per minute for ``speed_mps``, at most ``MAX_RPM`` (the large
        motor's top speed: faster commands are driven at it)."""
        return min(speed_mps / (math.pi * self.wheel_mm / 1000.0) * 60.0, MAX_RPM)

    def forward(self, speed_mps: float) -> None:
        rpm = self._motor.SpeedRPM(self._rpm_of(speed_mps))
        self._turning = False
        self.mdiff.on(rpm, rpm)

    def rotate(self, angle_rad: float) -> None:
        degrees = abs(math.degrees(angle_rad))
        speed = self._motor.SpeedRPM(self.rotate_rpm)
        self.mdiff.off(brake=True)
        self._turning = True
        if angle_rad >= 0:  # counter-clockwise positive: a left turn
            self.mdiff.turn_left(speed, degrees, brake=True, block=False)
        else:
            self.mdiff.turn_right(speed, degrees, brake=True, block=False)

    def reverse(self, distance_m: float) -> None:
        self.mdiff.off(brake=True)
        self._turning = True
        self.mdiff.on_for_distance(
            self._motor.SpeedRPM(-self.reverse_rpm), distance_m * 1000.0, brake=True, block=False
        )

    def stop(self) -> None:
        self._turning = False
        self.mdiff.off(brake=True)

    def busy(self) -> bool:
        if not self._turning:
            return False
        running = bool(self.mdiff.left_motor.is_running or self.mdiff.right_motor.is_running)
        if not running:
            self._turning = False
        return running

    def pose(self) -> Pose | None:
        if not self._odometry:
            return None
        m = self.mdiff
        return Pose(m.x_pos_mm / 1000.0, m.y_pos_mm / 1000.0, float(m.theta) % (2 * math.pi))

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        self.mdiff.off(brake=True)
        if self._odometry:
            self.mdiff.odometry_stop()


class Ev3Rangers:
    """``RangeSensors``: the two EV3 ultrasonic sensors [m], NaN for no echo."""

    def __init__(self, left_port: str = "in1", right_port: str = "in2") -> None:
        lego = require("ev3dev2.sensor.lego", "ev3", "--drive ev3")
        self.sensors = []
        for port in (left_port, right_port):
            try:
                self.sensors.append(lego.UltrasonicSensor(port))
            except Exception as exc:  # noqa: BLE001
                raise _device_error(f"the ultrasonic sensor on {port}", exc) from None

    def ranges(self) -> tuple[float, float]:
        out = []
        for s in self.sensors:
            cm = float(s.distance_centimeters)
            out.append(math.nan if cm >= NO_ECHO_CM or cm < 0 else cm / 100.0)
        return out[0], out[1]
