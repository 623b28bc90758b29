"""The hardware adapters against their libraries' own classes, faked at the boundary
(``sys.modules``): digi-xbee, bleak and python-ev3dev2; a missing extra or device is a
clear ``HotColdError``. Also the replay source's checks of its file."""

from __future__ import annotations

import math
import sys
import time
import types
from pathlib import Path

import pytest

from hotcold.errors import HotColdError, ReadingError
from hotcold.policies import Controller, PolicyConfig
from hotcold.radio import RadioConfig
from hotcold.runtime.adapters.replay import ReplaySource
from hotcold.runtime.clock import SimClock
from hotcold.runtime.loop import Follower, LoopConfig
from hotcold.runtime.protocols import Drive, RangeSensors, Reading, RssiSource, SourceLost


def install(monkeypatch, **modules: types.ModuleType) -> None:
    """Put fake modules (dotted names with '__' for '.') and their parents in sys.modules."""
    for name, mod in modules.items():
        dotted = name.replace("__", ".")
        parts = dotted.split(".")
        for i in range(1, len(parts)):
            parent = ".".join(parts[:i])
            if parent not in sys.modules or isinstance(sys.modules[parent], types.ModuleType):
                monkeypatch.setitem(
                    sys.modules, parent, sys.modules.get(parent) or types.ModuleType(parent)
                )
        monkeypatch.setitem(sys.modules, dotted, mod)


# -- digi-xbee ---------------------------------------------------------------------------


class FakeXBeeAPIPacket:
    pass


class RX64Packet(FakeXBeeAPIPacket):
    def __init__(self, x64bit_addr, rssi, receive_options=0, rf_data=None):
        self.x64bit_source_addr = x64bit_addr
        self.rssi = rssi


class RX16Packet(FakeXBeeAPIPacket):
    def __init__(self, x16bit_addr, rssi, receive_options=0, rf_data=None):
        self.x16bit_source_addr = x16bit_addr
        self.rssi = rssi


class ATCommResponsePacket(FakeXBeeAPIPacket):
    pass


def fake_xbee(fail_open: bool = False):
    devices = types.ModuleType("digi.xbee.devices")
    raw = types.ModuleType("digi.xbee.packets.raw")
    raw.RX64Packet, raw.RX16Packet = RX64Packet, RX16Packet

    class XBeeDevice:
        instances: list = []

        def __init__(self, port, baud_rate):
            self.port, self.baud_rate = port, baud_rate
            self.callbacks = []
            self._open = False
            XBeeDevice.instances.append(self)

        def open(self):
            if fail_open:
                raise OSError(2, "could not open port /dev/ttyUSB9")
            self._open = True

        def is_open(self):
            return self._open

        def close(self):
            self._open = False

        def add_packet_received_callback(self, callback):
            self.callbacks.append(callback)

        def del_packet_received_callback(self, callback):
            self.callbacks.remove(callback)

    devices.XBeeDevice = XBeeDevice
    return devices, raw


def test_xbee_frames_become_readings(monkeypatch) -> None:
    from hotcold.runtime.adapters.xbee import XBeeSource

    devices, raw = fake_xbee()
    install(monkeypatch, digi__xbee__devices=devices, digi__xbee__packets__raw=raw)
    clock = SimClock()
    src = XBeeSource("/dev/ttyUSB0", clock=clock, baud_rate=115200)
    dev = devices.XBeeDevice.instances[-1]
    assert isinstance(src, RssiSource) and (dev.port, dev.baud_rate) == ("/dev/ttyUSB0", 115200)
    (cb,) = dev.callbacks
    clock.advance(0.2)
    cb(RX64Packet("0013A20040A1B2C3", 0x28))  # RSSI byte: -dBm
    clock.advance(0.1)
    cb(RX16Packet("1234", 77))
    cb(ATCommResponsePacket())  # no RSSI: not a reading
    out = src.poll(0.5)
    assert [(r.time_s, r.rssi_dbm) for r in out] == [(0.2, -40.0), (pytest.approx(0.3), -77.0)]
    assert src.poll(1.0) == [] and src.ignored == 1
    dev._open = False  # unplugged
    with pytest.raises(SourceLost, match="no longer open"):
        src.poll(1.5)
    src.close()
    assert dev.callbacks == []


def test_xbee_keeps_one_sender(monkeypatch) -> None:
    from hotcold.runtime.adapters.xbee import XBeeSource

    devices, raw = fake_xbee()
    install(monkeypatch, digi__xbee__devices=devices, digi__xbee__packets__raw=raw)
    src = XBeeSource("COM3", clock=SimClock(), sender="0013a20040a1b2c3")
    (cb,) = devices.XBeeDevice.instances[-1].callbacks
    cb(RX64Packet("0013A20040A1B2C3", 50))
    cb(RX64Packet("0013A20040FFFFFF", 40))
    assert [r.rssi_dbm for r in src.poll(1.0)] == [-50.0] and src.ignored == 1


def test_xbee_device_missing_is_a_clear_error(monkeypatch) -> None:
    from hotcold.runtime.adapters.xbee import XBeeSource

    devices, raw = fake_xbee(fail_open=True)
    install(monkeypatch, digi__xbee__devices=devices, digi__xbee__packets__raw=raw)
    with pytest.raises(HotColdError, match=r"cannot open the XBee on /dev/ttyUSB9.*API mode"):
        XBeeSource("/dev/ttyUSB9", clock=SimClock())


# -- bleak -------------------------------------------------------------------------------


def fake_bleak(fail_start: bool = False):
    bleak = types.ModuleType("bleak")

    class BleakScanner:
        instances: list = []

        def __init__(self, detection_callback=None, service_uuids=None, **kwargs):
            self.callback = detection_callback
            self.running = False
            BleakScanner.instances.append(self)

        async def start(self):
            if fail_start:
                raise RuntimeError("No Bluetooth adapters found.")
            self.running = True

        async def stop(self):
            self.running = False

    bleak.BleakScanner = BleakScanner
    return bleak


def wait_for(cond, timeout=5.0) -> None:
    t0 = time.monotonic()
    while not cond():
        if time.monotonic() - t0 > timeout:
            raise AssertionError("timed out")
        time.sleep(0.01)


def test_ble_advertisements_are_windowed_by_time(monkeypatch) -> None:
    from hotcold.runtime.adapters.ble import BleSource

    bleak = fake_bleak()
    install(monkeypatch, bleak=bleak)
    clock = SimClock()
    src = BleSource("aa:bb:cc:dd:ee:ff", clock=clock, period_s=0.5)
    scanner = bleak.BleakScanner.instances[-1]
    wait_for(lambda: scanner.running)
    assert src.poll(0.0) == []  # the first poll starts window 0
    me = types.SimpleNamespace(address="AA:BB:CC:DD:EE:FF")
    other = types.SimpleNamespace(address="11:22:33:44:55:66")
    for t, dev, rssi in [(0.1, me, -60), (0.3, me, -70), (0.4, other, -20), (1.2, me, -80)]:
        clock.sleep_until(t)
        scanner.callback(dev, types.SimpleNamespace(rssi=rssi))
    out = src.poll(1.5)  # windows 0, 1, 2 have ended
    assert [(r.time_s, r.rssi_dbm, r.seq) for r in out] == [
        (0.5, -65.0, 0),  # the mean of the window
        (1.0, None, 1),  # nothing heard (de-duplicated or missed): a lost reading
        (1.5, -80.0, 2),
    ]
    assert src.poll(1.7) == []
    src.close()
    assert not scanner.running


def test_ble_without_an_adapter_is_a_clear_error(monkeypatch) -> None:
    from hotcold.runtime.adapters.ble import BleSource

    install(monkeypatch, bleak=fake_bleak(fail_start=True))
    with pytest.raises(HotColdError, match="cannot start scanning.*No Bluetooth adapters"):
        BleSource("AA:BB:CC:DD:EE:FF", clock=SimClock())


# -- python-ev3dev2 ----------------------------------------------------------------------


def fake_ev3(missing_port: str | None = None, distances=(30.0, 255.0)):
    motor = types.ModuleType("ev3dev2.motor")
    wheel = types.ModuleType("ev3dev2.wheel")
    lego = types.ModuleType("ev3dev2.sensor.lego")

    class DeviceNotFound(Exception):
        pass

    class SpeedRPM:
        def __init__(self, rpm):
            self.rpm = rpm

        def __repr__(self):
            return f"SpeedRPM({self.rpm:g})"

    class Wheel:
        def __init__(self, diameter_mm, width_mm):
            self.diameter_mm, self.width_mm = diameter_mm, width_mm
            self.circumference_mm = diameter_mm * math.pi

    class LargeMotor:
        def __init__(self):
            self.is_running = False

    class MoveDifferential:
        instances: list = []

        def __init__(self, left_motor_port, right_motor_port, wheel_class, wheel_distance_mm):
            for port in (left_motor_port, right_motor_port):
                if port == missing_port:
                    raise DeviceNotFound(f"LargeMotor({port}) is not connected")
            self.wheel = wheel_class()
            self.wheel_distance_mm = wheel_distance_mm
            self.left_motor, self.right_motor = LargeMotor(), LargeMotor()
            self.calls: list = []
            self.x_pos_mm = self.y_pos_mm = self.theta = 0.0
            MoveDifferential.instances.append(self)

        def _run(self, running, *call):
            self.calls.append(call)
            self.left_motor.is_running = self.right_motor.is_running = running

        def on(self, left_speed, right_speed):
            self._run(True, "on", left_speed.rpm, right_speed.rpm)

        def off(self, brake=True):
            self._run(False, "off", brake)

        def turn_left(self, speed, degrees, brake=True, block=True):
            self._run(True, "turn_left", speed.rpm, degrees, block)

        def turn_right(self, speed, degrees, brake=True, block=True):
            self._run(True, "turn_right", speed.rpm, degrees, block)

        def on_for_distance(self, speed, distance_mm, brake=True, block=True):
            self._run(True, "on_for_distance", speed.rpm, distance_mm, block)

        def odometry_start(self, theta_degrees_start=90.0):
            self.calls.append(("odometry_start", theta_degrees_start))

        def odometry_stop(self):
            self.calls.append(("odometry_stop",))

    class UltrasonicSensor:
        def __init__(self, address=None):
            if address == missing_port:
                raise DeviceNotFound(f"UltrasonicSensor({address}) is not connected")
            self.address = address
            self.distance_centimeters = distances[0 if address == "in1" else 1]

    motor.SpeedRPM, motor.MoveDifferential, motor.LargeMotor = (
        SpeedRPM,
        MoveDifferential,
        LargeMotor,
    )
    motor.DeviceNotFound = DeviceNotFound
    wheel.Wheel = Wheel
    lego.UltrasonicSensor = UltrasonicSensor
    return motor, wheel, lego


def install_ev3(monkeypatch, **kw):
    motor, wheel, lego = fake_ev3(**kw)
    install(monkeypatch, ev3dev2__motor=motor, ev3dev2__wheel=wheel, ev3dev2__sensor__lego=lego)
    return motor


def test_ev3_drive_commands_the_motors(monkeypatch) -> None:
    from hotcold.runtime.adapters.ev3 import Ev3Drive

    motor = install_ev3(monkeypatch)
    drive = Ev3Drive("outB", "outC")
    m = motor.MoveDifferential.instances[-1]
    assert isinstance(drive, Drive)
    assert (m.wheel.diameter_mm, m.wheel_distance_mm) == (80.0, 175.0)  # the prototype's
    drive.forward(0.5)  # 0.5 m/s on 8 cm wheels: 119.4 rpm
    assert m.calls[-1][0] == "on" and m.calls[-1][1] == pytest.approx(0.5 / (0.08 * math.pi) * 60)
    assert not drive.busy()  # forward driving is no manoeuvre
    drive.rotate(math.radians(137.0))
    assert m.calls[-2:] == [("off", True), ("turn_left", 30.0, pytest.approx(137.0), False)]
    assert drive.busy()
    m.left_motor.is_running = m.right_motor.is_running = False  # the turn is done
    assert not drive.busy()
    drive.rotate(-math.radians(10.0))
    assert m.calls[-1][:2] == ("turn_right", 30.0) and m.calls[-1][2] == pytest.approx(10.0)
    drive.reverse(0.10)
    assert m.calls[-1] == ("on_for_distance", -30.0, pytest.approx(100.0), False)
    drive.forward(100.0)  # faster than the motor can: its top speed
    assert m.calls[-1][1] == 170.0
    m.x_pos_mm, m.y_pos_mm, m.theta = 1500.0, -250.0, -math.pi / 2
    p = drive.pose()
    assert (p.x, p.y, p.heading) == (1.5, -0.25, pytest.approx(1.5 * math.pi))
    drive.stop()
    assert m.calls[-1] == ("off", True)
    drive.close()
    assert m.calls[-1] == ("odometry_stop",)


def test_ev3_rangers_read_metres_and_no_echo_as_nan(monkeypatch) -> None:
    from hotcold.runtime.adapters.ev3 import Ev3Rangers

    install_ev3(monkeypatch, distances=(30.0, 255.0))
    rangers = Ev3Rangers("in1", "in2")
    assert isinstance(rangers, RangeSensors)
    left, right = rangers.ranges()
    assert left == pytest.approx(0.30) and math.isnan(right)


@pytest.mark.parametrize("port", ["outA", "in2"])
def test_ev3_device_missing_is_a_clear_error(monkeypatch, port: str) -> None:
    from hotcold.runtime.adapters.ev3 import Ev3Drive, Ev3Rangers

    install_ev3(monkeypatch, missing_port=port)
    with pytest.raises(HotColdError, match=f"ev3: .*{port}.*not found.*DeviceNotFound"):
        Ev3Drive("outA", "outB")
        Ev3Rangers("in1", "in2")


def test_the_loop_stops_an_ev3_on_a_lost_source(monkeypatch) -> None:
    from hotcold.runtime.adapters.ev3 import Ev3Drive, Ev3Rangers

    motor = install_ev3(monkeypatch, distances=(255.0, 255.0))
    drive = Ev3Drive()

    class Five:
        def __init__(self):
            self.n = 0

        def poll(self, now):
            self.n += 1
            if self.n > 5:
                raise SourceLost("the node went away")
            return [Reading(now, -60.0 - self.n)]

        def close(self):
            pass

    ctl = Controller(PolicyConfig(sws=1, halt_dbm=-40.0), RadioConfig().link_budget())
    from hotcold.safety import pack_safety

    s = Follower(
        ctl,
        Five(),
        drive,
        clock=SimClock(),
        safety=pack_safety("ultrasonic"),
        rangers=Ev3Rangers(),
        config=LoopConfig(speed_mps=0.3),
    ).run(60.0)
    calls = motor.MoveDifferential.instances[-1].calls
    assert s.stop_reason == "source lost: the node went away" and s.drive_stopped
    assert ("off", True) in calls[-3:] and any(c[0] == "turn_left" for c in calls)


# -- missing extras ----------------------------------------------------------------------


@pytest.mark.parametrize(
    "module, make, extra",
    [
        ("digi.xbee.devices", lambda: "xbee", "xbee"),
        ("bleak", lambda: "ble", "ble"),
        ("ev3dev2.motor", lambda: "ev3", "ev3"),
    ],
)
def test_a_missing_extra_says_what_to_install(monkeypatch, module, make, extra) -> None:
    from hotcold.runtime.adapters.ble import BleSource
    from hotcold.runtime.adapters.ev3 import Ev3Drive
    from hotcold.runtime.adapters.xbee import XBeeSource

    monkeypatch.setitem(sys.modules, module, None)  # an import of it fails
    build = {
        "xbee": lambda: XBeeSource("/dev/ttyUSB0", clock=SimClock()),
        "ble": lambda: BleSource("AA:BB:CC:DD:EE:FF", clock=SimClock()),
        "ev3": lambda: Ev3Drive(),
    }[make()]
    with pytest.raises(HotColdError, match=rf"pip install 'hotcold\[{extra}\]'"):
        build()


# -- the replay file ---------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, message",
    [
        ("time,rssi\n0,-60\n", "missing column"),
        ("time_s,rssi_dbm\n0,abc\n", "line 2: rssi_dbm 'abc' is not a number"),
        ("time_s,rssi_dbm\nsoon,-60\n", "line 2: time_s 'soon' is not a number"),
        ("time_s,rssi_dbm,seq\n0,-60,1.5\n", "seq '1.5' is not an integer"),
        ("time_s,rssi_dbm\n,-60\n", "no finite received_s or time_s"),
    ],
)
def test_a_bad_replay_file_names_the_line(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "r.csv"
    path.write_text(text)
    with pytest.raises(ReadingError, match=message):
        ReplaySource(path)


def test_a_replay_delivers_at_the_received_times_then_ends(tmp_path: Path) -> None:
    path = tmp_path / "r.csv"
    path.write_text("time_s,rssi_dbm\n0.0,-60\n0.4,\n0.7,-61.5\n0.9,nan\n")
    src = ReplaySource(path)
    assert src.poll(10.0) == [Reading(10.0, -60.0, None)]  # the origin: the first poll
    assert src.poll(10.5) == [Reading(10.4, None, None)]  # an empty value: lost
    out = src.poll(11.0)
    assert out[0] == Reading(10.7, -61.5, None) and math.isnan(out[1].rssi_dbm)
    with pytest.raises(SourceLost, match="ended after 4 readings"):
        src.poll(11.5)
    with pytest.raises(ReadingError, match="cannot read"):
        ReplaySource(tmp_path / "nope.csv")


def test_ev3_top_speed_and_the_warning_above_it() -> None:
    """170 rpm on 8 cm wheels: π · 0.08 m · 170 / 60 s = 0.712 m/s; above it a warning
    names the top speed, at or below it none."""
    from hotcold.runtime.adapters.ev3 import max_speed_mps, speed_warning

    top = 3.141592653589793 * 0.08 * 170.0 / 60.0
    assert max_speed_mps() == pytest.approx(top) and top == pytest.approx(0.712, abs=1e-3)
    assert max_speed_mps(wheel_mm=56.0) == pytest.approx(top * 56.0 / 80.0)
    assert speed_warning(top) is None and speed_warning(0.5) is None
    words = speed_warning(10.0 / 3.6)
    assert words is not None and "2.56 km/h" in words and "10 km/h" in words
