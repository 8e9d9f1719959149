"""Hitec HMI codec: the SERVO Magazine vectors, round trips and fuzzing."""

from hypothesis import given
from hypothesis import strategies as st
import pytest

from myrmex_hw import hmi
from myrmex_hw.errors import EchoMismatchError, HmiProtocolError


def test_reference_vectors():
    assert hmi.read_version() == bytes.fromhex('80 E7 00 00 99 00 00')
    assert hmi.set_position(0, 1500) == bytes.fromhex('80 00 05 DC 9F 00 00')
    reply = hmi.reply_of(hmi.read_version(), bytes.fromhex('80 E7 00 00 99 6E 00'))
    assert reply == 0x6E00


def test_command_frames():
    assert hmi.set_speed_read_position(3, 100)[:4] == bytes((0x80, 0xE9, 3, 100))
    assert hmi.go_stop(False)[:4] == bytes((0x80, 0xEB, 0, 0))
    assert hmi.go_stop(True)[:4] == bytes((0x80, 0xEB, 0, 1))
    assert hmi.release(5)[:4] == bytes((0x80, 0xEF, 5, 0))
    assert hmi.read_position_any() == bytes((0x80, 0xE5, 0, 0, 0x9B, 0, 0))


@given(st.integers(0, 0x7F), st.integers(0, 0xFFFF), st.integers(0, 0xFFFF))
def test_round_trip_and_checksum(servo_id, position, reply):
    frame = hmi.set_position(servo_id, position)
    assert sum(frame[:5]) % 256 == 0
    wire = frame[:5] + reply.to_bytes(2, 'big')
    decoded = hmi.decode_frame(wire)
    assert (decoded.cmd, (decoded.p1 << 8) | decoded.p2, decoded.reply) == (
        servo_id, position, reply)
    assert hmi.reply_of(frame, wire) == reply


def test_errors_are_pinned():
    with pytest.raises(HmiProtocolError, match='servo id must be 0..127, got 128'):
        hmi.set_position(128, 1500)
    with pytest.raises(HmiProtocolError, match='position of servo 1 must be 0..65535'):
        hmi.set_position(1, -1)
    with pytest.raises(HmiProtocolError, match='checksum mismatch'):
        hmi.decode_frame(bytes.fromhex('80 00 05 DC 9E 00 00'))
    with pytest.raises(EchoMismatchError, match='echo mismatch'):
        hmi.reply_of(hmi.set_position(0, 1500), bytes.fromhex('80 00 05 DD 9F 05 DC'))


@given(st.binary(max_size=20))
def test_fuzz_decode(data):
    try:
        frame = hmi.decode_frame(data)
    except HmiProtocolError:
        return
    assert (0x80 + frame.cmd + frame.p1 + frame.p2 + data[4]) % 256 == 0


@given(st.binary(min_size=7, max_size=7), st.binary(min_size=7, max_size=7))
def test_fuzz_reply(sent, received):
    try:
        hmi.reply_of(sent, received)
    except HmiProtocolError:
        return
    assert sent[:5] == received[:5]
