"""The sensor packet: round trip, authentication, and strict validation of every field."""

from __future__ import annotations

import hashlib
import hmac
import os
import stat

import cbor2
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hotcold.iot import packet as pk
from hotcold.iot.errors import KeyFileError, PacketError
from hotcold.iot.keys import add_platform, load_keys

KEY = bytes(range(32))
KEYS = {"P1": KEY}


def readings(**over) -> pk.Readings:
    base = dict(
        heart_rate_bpm=72.3,
        spo2_pct=97.5,
        body_temp_c=36.81,
        breathing_rate_bpm=14.2,
        airflow=-0.437,
        skin_conductance_us=4.25,
        skin_resistance_kohm=235.3,
        ecg_mv=tuple(round(0.01 * i - 0.2, 3) for i in range(50)),
        body_position="upright",
    )
    base.update(over)
    return pk.Readings(**base)


def packet(**over) -> pk.Packet:
    base = dict(platform_id="P1", seq=1_765_000_000_000, time=1765000000.25, readings=readings())
    base.update(over)
    return pk.Packet(**base)


def sign(msg: bytes, key: bytes = KEY) -> bytes:
    return msg + hmac.new(key, msg, hashlib.sha256).digest()


def body_datagram(body) -> bytes:
    """A correctly signed datagram around an arbitrary CBOR body (what a key holder could send)."""
    return sign(bytes((1, 2)) + b"P1" + cbor2.dumps(body))


def test_round_trip_keeps_every_reading_at_its_resolution() -> None:
    p = packet()
    d = pk.encode(p, KEY)
    assert len(d) <= pk.MAX_PACKET_BYTES
    q = pk.decode(d, KEYS)
    assert (q.platform_id, q.seq, q.time) == (p.platform_id, p.seq, p.time)
    assert q.readings == p.readings  # values chosen on the wire's resolution grid


def test_layout_is_the_documented_one() -> None:
    d = pk.encode(packet(), KEY)
    assert d[0] == pk.VERSION and d[1] == 2 and d[2:4] == b"P1"
    msg, tag = d[:-32], d[-32:]
    assert tag == hmac.new(KEY, msg, hashlib.sha256).digest()
    body = cbor2.loads(msg[4:])
    assert body[0] == 1_765_000_000_000 and body[1] == 1765000000250
    assert body[2] == 723 and body[3] == 975 and body[4] == 3681
    assert pk.BODY_POSITIONS[body[9]] == "upright"
    assert len(body[10]) == 2 * 50 and int.from_bytes(body[10][:2], "little", signed=True) == -200


def test_a_full_packet_is_small() -> None:
    d = pk.encode(packet(readings=readings(ecg_mv=(9.999,) * pk.MAX_ECG_SAMPLES)), KEY)
    assert len(d) < 300


@pytest.mark.parametrize("flip", [0, 5, 20, -1, -40])
def test_any_flipped_bit_is_unauthenticated_or_malformed(flip: int) -> None:
    d = bytearray(pk.encode(packet(), KEY))
    d[flip] ^= 0x01
    with pytest.raises(PacketError) as err:
        pk.decode(bytes(d), KEYS)
    assert err.value.reason in ("unauthenticated", "malformed")


def test_forged_with_another_key_and_unknown_platform() -> None:
    with pytest.raises(PacketError, match="authentication") as err:
        pk.decode(pk.encode(packet(), b"k" * 32), KEYS)
    assert err.value.reason == "unauthenticated"
    with pytest.raises(PacketError) as err:
        pk.decode(pk.encode(packet(platform_id="P2"), KEY), KEYS)
    assert err.value.reason == "unauthenticated"


def test_oversized() -> None:
    with pytest.raises(PacketError) as err:
        pk.decode(b"\x01" * (pk.MAX_PACKET_BYTES + 1), KEYS)
    assert err.value.reason == "oversized"


@pytest.mark.parametrize(
    "field,value",
    [
        ("heart_rate_bpm", 19.0),
        ("heart_rate_bpm", 251.0),
        ("spo2_pct", 100.1),
        ("body_temp_c", 50.0),
        ("airflow", 1.5),
        ("skin_conductance_us", 0.0),
        ("body_position", "flying"),
        ("ecg_mv", ()),
        ("ecg_mv", (11.0,)),
        ("heart_rate_bpm", float("nan")),
    ],
)
def test_encode_refuses_out_of_range(field: str, value) -> None:
    with pytest.raises(PacketError):
        pk.encode(packet(readings=readings(**{field: value})), KEY)


GOOD_BODY = [5, 1765000000250, 723, 975, 3681, 142, -437, 425, 2353, 5, b"\x00\x00" * 10]


def test_good_body_decodes() -> None:
    assert pk.decode(body_datagram(GOOD_BODY), KEYS).readings.heart_rate_bpm == 72.3


@pytest.mark.parametrize(
    "index,value",
    [
        (0, -1),  # seq
        (0, 2**63),  # seq beyond 63 bits
        (1, 0),  # time
        (2, 2600),  # heart rate 260
        (2, True),  # a bool is not an int
        (3, 97.5),  # a float where fixed-point is required
        (9, 6),  # unknown position
        (10, b"\x00"),  # odd number of ECG bytes
        (10, b""),  # no ECG
        (10, b"\x00\x00" * 101),  # too many samples
        (10, (20000).to_bytes(2, "little") * 3),  # 20 mV
        (10, "ecg"),
    ],
)
def test_signed_but_invalid_bodies_are_malformed(index: int, value) -> None:
    body = list(GOOD_BODY)
    body[index] = value
    with pytest.raises(PacketError) as err:
        pk.decode(body_datagram(body), KEYS)
    assert err.value.reason == "malformed"


@pytest.mark.parametrize("body", [GOOD_BODY[:-1], {"seq": 1}, 7, GOOD_BODY + [1]])
def test_wrong_shapes_are_malformed(body) -> None:
    with pytest.raises(PacketError) as err:
        pk.decode(body_datagram(body), KEYS)
    assert err.value.reason == "malformed"


def test_cbor_tags_and_garbage_after_a_valid_tag_are_malformed() -> None:
    for raw in (b"\xc1\x1a\x00\x00\x00\x01", b"\xd9\xd9\xf7\x80", b"\xff\xff", b"\x9f"):
        with pytest.raises(PacketError) as err:
            pk.decode(sign(bytes((1, 2)) + b"P1" + raw), KEYS)
        assert err.value.reason == "malformed"


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=600))
def test_arbitrary_bytes_only_ever_raise_packet_error(data: bytes) -> None:
    with pytest.raises(PacketError):
        pk.decode(data, KEYS)


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_arbitrary_signed_bodies_only_ever_raise_packet_error_or_decode(raw: bytes) -> None:
    try:
        p = pk.decode(sign(bytes((1, 2)) + b"P1" + raw), KEYS)
    except PacketError:
        return
    assert 20 <= p.readings.heart_rate_bpm <= 250


def test_key_file_created_private_and_loaded(tmp_path) -> None:
    f = tmp_path / "keys.json"
    k1 = add_platform(f, "P1")
    k2 = add_platform(f, "P2")
    assert stat.S_IMODE(os.stat(f).st_mode) == 0o600
    assert load_keys(f) == {"P1": k1, "P2": k2} and len(k1) == 32 and k1 != k2
    with pytest.raises(KeyFileError, match="already"):
        add_platform(f, "P1")


def test_key_file_refusals(tmp_path) -> None:
    f = tmp_path / "keys.json"
    add_platform(f, "P1")
    os.chmod(f, 0o644)
    with pytest.raises(KeyFileError, match="chmod 600"):
        load_keys(f)
    os.chmod(f, 0o600)
    f.write_text('{"format": "hotcold-keys/1", "platforms": {"P1": "abcd"}}')
    with pytest.raises(KeyFileError, match="at least 32 bytes"):
        load_keys(f)
    f.write_text('{"format": "hotcold-keys/1", "platforms": {"bad id": "' + "00" * 32 + '"}}')
    with pytest.raises(KeyFileError, match="invalid"):
        load_keys(f)
    with pytest.raises(KeyFileError, match="No such file"):
        load_keys(tmp_path / "missing.json")
