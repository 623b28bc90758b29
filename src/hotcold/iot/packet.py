"""The sensor platform's packet: a versioned, compact, authenticated datagram.

Layout of version 1 (all multi-byte integers little-endian)::

    offset  size  field
    0       1     version (= 1)
    1       1     L, the length of the platform id (1..32)
    2       L     platform id (ASCII, ``keys.PLATFORM_ID_RE``)
    2+L     N     body: a CBOR array of 11 items (RFC 8949, definite lengths, no tags)
                    [seq, time_ms, hr_x10, spo2_x10, temp_x100, breath_x10, airflow_x1000,
                     conductance_x100, resistance_x10, position, ecg]
                  integers are the readings in fixed-point (the resolutions of ``VITALS``);
                  ``ecg`` is a byte string of int16 samples in microvolts at ``ECG_RATE_HZ``
    2+L+N   32    HMAC-SHA256(key of the platform, bytes 0 .. 2+L+N-1)

A datagram is at most ``MAX_PACKET_BYTES``. :func:`decode` checks, in this order: the size
(``oversized``), the header (``malformed``), the platform's key and the tag in constant time
(``unauthenticated``: unknown platform or forged/corrupted bytes), and only then parses the CBOR
body and checks every type and range (``malformed``). An attacker without the key therefore
never reaches the CBOR parser. Replays and reordering are the receiver's business (the node
keeps the highest sequence number per platform).

``seq`` is an unsigned 63-bit counter that increases by one per packet; a platform starts it at
the current Unix time in milliseconds, so it keeps increasing across restarts of the platform
(at 2 packets/s the counter advances 500 times slower than the clock).
"""

from __future__ import annotations

import hashlib
import hmac
import math
from array import array
from dataclasses import dataclass
from typing import NamedTuple

import cbor2

from hotcold.iot.errors import PacketError
from hotcold.iot.keys import PLATFORM_ID_RE

__all__ = [
    "BODY_POSITIONS",
    "ECG_RATE_HZ",
    "MAX_ECG_SAMPLES",
    "MAX_PACKET_BYTES",
    "VERSION",
    "VITALS",
    "Packet",
    "Readings",
    "Vital",
    "decode",
    "encode",
]

VERSION = 1
MAX_PACKET_BYTES = 512
TAG_BYTES = 32
MAX_SEQ = 2**63 - 1
ECG_RATE_HZ = 100.0  # ECG sample rate of protocol version 1 [Hz]
MAX_ECG_SAMPLES = 100  # at most 1 s of ECG per packet
ECG_LIMIT_MV = 10.0  # |ECG| range [mV]
#: the e-health kit's body-position classes (index = the code on the wire)
BODY_POSITIONS = ("undefined", "supine", "left_lateral", "right_lateral", "prone", "upright")


class Vital(NamedTuple):
    """One scalar vital: its field name, unit, description, valid range and wire resolution."""

    name: str
    unit: str
    description: str
    lo: float
    hi: float
    scale: int  # on the wire as round(value * scale)


#: the scalar readings of one packet, in wire order
VITALS: tuple[Vital, ...] = (
    Vital("heart_rate_bpm", "bpm", "heart rate (pulse oximeter)", 20.0, 250.0, 10),
    Vital("spo2_pct", "%", "peripheral oxygen saturation (pulse oximeter)", 50.0, 100.0, 10),
    Vital("body_temp_c", "degC", "body temperature", 25.0, 45.0, 100),
    Vital("breathing_rate_bpm", "breaths/min", "breathing rate (airflow sensor)", 0.0, 80.0, 10),
    Vital("airflow", "1", "airflow waveform sample, normalised to [-1, 1]", -1.0, 1.0, 1000),
    Vital("skin_conductance_us", "uS", "galvanic skin response: conductance", 0.01, 100.0, 100),
    Vital("skin_resistance_kohm", "kOhm", "galvanic skin response: resistance", 10.0, 100000.0, 10),
)
_N_FIELDS = 4 + len(VITALS)  # seq, time, the vitals, position, ecg


@dataclass(frozen=True, slots=True)
class Readings:
    """The e-health readings of one packet (units in the field names)."""

    heart_rate_bpm: float
    spo2_pct: float
    body_temp_c: float
    breathing_rate_bpm: float
    airflow: float
    skin_conductance_us: float
    skin_resistance_kohm: float
    ecg_mv: tuple[float, ...]  # samples at ECG_RATE_HZ, the last one at the packet's time
    body_position: str

    def as_dict(self) -> dict:
        d = {v.name: getattr(self, v.name) for v in VITALS}
        d["ecg_mv"] = list(self.ecg_mv)
        d["body_position"] = self.body_position
        return d


@dataclass(frozen=True, slots=True)
class Packet:
    platform_id: str
    seq: int
    time: float  # the platform's clock, Unix epoch [s] (millisecond resolution on the wire)
    readings: Readings


def _check_range(name: str, value: float, lo: float, hi: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and lo <= value <= hi):
        raise PacketError("malformed", f"{name} = {value!r} is outside [{lo}, {hi}]")


def encode(packet: Packet, key: bytes) -> bytes:
    """The datagram of ``packet`` signed with ``key``. Raises ``PacketError`` for readings out
    of range (a platform never sends what a node would reject)."""
    pid = packet.platform_id
    if not isinstance(pid, str) or not PLATFORM_ID_RE.fullmatch(pid):
        raise PacketError("malformed", f"platform id {pid!r} is invalid")
    if not (isinstance(packet.seq, int) and 0 <= packet.seq <= MAX_SEQ):
        raise PacketError("malformed", f"seq {packet.seq!r} is not in [0, 2^63)")
    _check_range("time", packet.time, 0.0, 2.0**53 / 1000.0)
    r = packet.readings
    body: list = [packet.seq, round(packet.time * 1000.0)]
    for v in VITALS:
        value = getattr(r, v.name)
        _check_range(v.name, value, v.lo, v.hi)
        body.append(round(value * v.scale))
    if r.body_position not in BODY_POSITIONS:
        raise PacketError(
            "malformed",
            f"body_position {r.body_position!r} is not one of {', '.join(BODY_POSITIONS)}",
        )
    body.append(BODY_POSITIONS.index(r.body_position))
    if not 1 <= len(r.ecg_mv) <= MAX_ECG_SAMPLES:
        raise PacketError(
            "malformed", f"ecg_mv has {len(r.ecg_mv)} samples, not 1..{MAX_ECG_SAMPLES}"
        )
    for x in r.ecg_mv:
        _check_range("ecg_mv sample", x, -ECG_LIMIT_MV, ECG_LIMIT_MV)
    ecg = array("h", (round(x * 1000.0) for x in r.ecg_mv))
    if ecg.itemsize != 2:  # pragma: no cover - every CPython platform has a 16-bit short
        raise RuntimeError("array('h') is not 16-bit here")
    body.append(_le(ecg).tobytes())
    pid_b = pid.encode("ascii")
    msg = bytes((VERSION, len(pid_b))) + pid_b + cbor2.dumps(body)
    datagram = msg + hmac.new(key, msg, hashlib.sha256).digest()
    if len(datagram) > MAX_PACKET_BYTES:
        raise PacketError("oversized", f"packet of {len(datagram)} bytes > {MAX_PACKET_BYTES}")
    return datagram


def _le(a: array) -> array:
    import sys

    if sys.byteorder == "big":  # pragma: no cover
        a = array(a.typecode, a)
        a.byteswap()
    return a


def peek_platform(datagram: bytes) -> str | None:
    """The platform id in a datagram's header, or None when the header is malformed
    (unauthenticated: only for routing a datagram to its key)."""
    if len(datagram) < 3 or datagram[0] != VERSION:
        return None
    n = datagram[1]
    if not 1 <= n <= 32 or len(datagram) < 2 + n + 1 + TAG_BYTES:
        return None
    try:
        pid = datagram[2 : 2 + n].decode("ascii")
    except UnicodeDecodeError:
        return None
    return pid if PLATFORM_ID_RE.fullmatch(pid) else None


def _refuse_tag(decoder, tag):
    raise PacketError("malformed", f"CBOR tag {tag.tag} is not allowed in a packet body")


def decode(datagram: bytes, keys: dict[str, bytes]) -> Packet:
    """Verify and parse a datagram; ``keys`` maps platform id -> key.

    Raises ``PacketError`` with ``reason`` ``oversized``, ``malformed`` or ``unauthenticated``.
    """
    if len(datagram) > MAX_PACKET_BYTES:
        raise PacketError("oversized", f"datagram of {len(datagram)} bytes > {MAX_PACKET_BYTES}")
    if len(datagram) < 3 or datagram[0] != VERSION:
        raise PacketError("malformed", "not a version-1 packet")
    pid = peek_platform(datagram)
    if pid is None:
        raise PacketError("malformed", "bad header (platform id)")
    key = keys.get(pid)
    msg, tag = datagram[:-TAG_BYTES], datagram[-TAG_BYTES:]
    expected = hmac.new(key if key is not None else b"\0" * 32, msg, hashlib.sha256).digest()
    if not hmac.compare_digest(expected, tag) or key is None:
        raise PacketError("unauthenticated", "unknown platform or bad authentication tag")
    raw = msg[2 + len(pid) :]
    try:
        body = cbor2.loads(raw, tag_hook=_refuse_tag)
    except PacketError:
        raise
    except Exception as exc:  # noqa: BLE001 - any parser failure is a malformed body
        raise PacketError("malformed", f"body is not CBOR: {type(exc).__name__}") from None
    if not isinstance(body, list) or len(body) != _N_FIELDS:
        raise PacketError("malformed", f"body must be a CBOR array of {_N_FIELDS} items")
    *ints, ecg_raw = body
    if any(type(x) is not int for x in ints):  # bool is not an int here
        raise PacketError("malformed", "every body item but the ECG must be an integer")
    seq, t_ms, *scaled, pos = ints
    if not 0 <= seq <= MAX_SEQ:
        raise PacketError("malformed", f"seq {seq} is not in [0, 2^63)")
    if not 0 < t_ms <= 2**53:
        raise PacketError("malformed", f"time {t_ms} ms is not a positive epoch time")
    values = {}
    for v, q in zip(VITALS, scaled, strict=True):
        x = q / v.scale
        _check_range(v.name, x, v.lo, v.hi)
        values[v.name] = x
    if not 0 <= pos < len(BODY_POSITIONS):
        raise PacketError("malformed", f"body position code {pos} is unknown")
    if (
        type(ecg_raw) is not bytes
        or len(ecg_raw) % 2
        or not 2 <= len(ecg_raw) <= 2 * MAX_ECG_SAMPLES
    ):
        raise PacketError("malformed", f"ecg must be 1..{MAX_ECG_SAMPLES} int16 samples")
    ecg = _le(array("h", ecg_raw))
    limit_uv = round(ECG_LIMIT_MV * 1000)
    if min(ecg) < -limit_uv or max(ecg) > limit_uv:
        raise PacketError("malformed", f"an ecg_mv sample is outside +-{ECG_LIMIT_MV} mV")
    ecg_mv = tuple(s / 1000.0 for s in ecg)
    readings = Readings(**values, ecg_mv=ecg_mv, body_position=BODY_POSITIONS[pos])
    return Packet(platform_id=pid, seq=seq, time=t_ms / 1000.0, readings=readings)
