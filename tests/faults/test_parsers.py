"""Byte-level faults against the parsers, property-based: no invented value ever comes out.

A fake line returns the read-back a real single-wire HMI bus would give, with one byte lost,
inserted or flipped anywhere; the Dynamixel and IMU stream parsers get their streams with
arbitrary damage. Whatever the damage, every value a parser returns is one that was sent.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import struct
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st
import pytest

from myrmex_hw import dynamixel as dxl
from myrmex_hw import hmi
from myrmex_hw import imu_protocol as proto
from myrmex_hw.bus import SerialHmiBus

IDS = list(range(1, 19))


class FakeLine:
    """The read-back of one HMI cycle, damaged by ``mutate`` (bytes -> bytes)."""

    baudrate = 19200

    def __init__(self, positions: dict[int, int], mutate) -> None:
        self.positions = positions
        self.mutate = mutate
        self.rx = b''

    def discard_input(self) -> None:
        self.rx = b''

    def write(self, tx: bytes) -> None:
        out = bytearray()
        for k in range(0, len(tx), hmi.FRAME_LEN):
            frame = tx[k:k + hmi.FRAME_LEN]
            servo = frame[1] if frame[1] <= hmi.MAX_SERVO_ID else frame[2]
            word = self.positions.get(servo, 0)
            out += frame[:hmi.REQUEST_LEN] + bytes((word >> 8, word & 0xFF))
        self.rx = self.mutate(bytes(out))

    def read(self, n: int, timeout: float) -> bytes:
        out, self.rx = self.rx[:n], self.rx[n:]
        return out


positions_st = st.fixed_dictionaries({i: st.integers(600, 2400) for i in IDS})


def _cycle(positions, mutate):
    bus = SerialHmiBus(FakeLine(positions, mutate), IDS)  # type: ignore[arg-type]
    return bus.cycle(dict.fromkeys(IDS, 1500))


@settings(max_examples=200, deadline=None)
@given(positions_st, st.integers(0, 18 * 7 - 1))
def test_hmi_lost_byte_invents_nothing(positions, at):
    result = _cycle(positions, lambda b: b[:at] + b[at + 1:])
    assert all(positions[i] == p for i, p in result.positions.items())
    assert len(result.positions) >= 16  # one lost byte costs at most two frames


@settings(max_examples=200, deadline=None)
@given(positions_st, st.integers(0, 18 * 7), st.integers(0, 255))
def test_hmi_inserted_byte_invents_nothing(positions, at, byte):
    result = _cycle(positions, lambda b: b[:at] + bytes((byte,)) + b[at:])
    assert all(positions[i] == p for i, p in result.positions.items())
    assert len(result.positions) >= 16


@settings(max_examples=200, deadline=None)
@given(positions_st, st.integers(0, 18 * 7 - 1), st.integers(0, 7))
def test_hmi_flipped_bit_outside_a_reply_invents_nothing(positions, at, bit):
    result = _cycle(positions, lambda b: b[:at] + bytes((b[at] ^ (1 << bit),)) + b[at + 1:])
    frame, offset = divmod(at, hmi.FRAME_LEN)
    for i, p in result.positions.items():
        if not (i == IDS[frame] and offset >= hmi.REQUEST_LEN):
            assert positions[i] == p  # a flip in the echo costs its frame
    if offset < hmi.REQUEST_LEN:
        assert IDS[frame] in result.errors


@dataclass(frozen=True)
class Stream:
    """A stream parser under test: what is sent, and what the parser gives back."""

    sent: st.SearchStrategy[list[bytes]]  # the frames sent, each as its bytes
    reader: Callable[[], Any]  # a new parser: .feed(bytes) -> items
    as_sent: Callable[[Any], bytes | None]  # a returned item as the frame it came from
    accounted: Callable[[Any], bool] | None = None  # the parser counts what it did not return


def _status(item: Any) -> bytes | None:
    return dxl.status(item.servo_id, item.error, item.data) if item.is_status else None


STREAMS = {
    'dynamixel': Stream(
        st.fixed_dictionaries({i: st.integers(0, 4095) for i in IDS}).map(
            lambda values: [dxl.status(i, 0, struct.pack('<i', v)) for i, v in values.items()]),
        dxl.PacketReader, _status,
        lambda reader: reader.errors > 0 or reader.pending > 0),
    'imu': Stream(
        st.lists(st.builds(
            proto.ImuSample, st.integers(0, 255), st.integers(0, 65535),
            st.tuples(*[st.integers(-4096, 4095)] * 3),
            st.tuples(*[st.integers(-30000, 30000)] * 3),
            st.tuples(*[st.integers(-2048, 2047)] * 3), st.integers(0, 3)),
            min_size=1, max_size=8).map(lambda samples: [proto.encode_frame(s) for s in samples]),
        proto.FrameReader, proto.encode_frame),
}

DAMAGE = st.lists(st.tuples(st.sampled_from(['lose', 'insert', 'flip']), st.integers(0, 10_000),
                            st.integers(0, 255)), min_size=1, max_size=4)


@pytest.mark.parametrize('name', sorted(STREAMS))
@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_a_stream_reader_returns_only_frames_that_were_sent(name: str, data: Any) -> None:
    stream = STREAMS[name]
    sent = data.draw(stream.sent)
    wire = bytearray(b''.join(sent))
    for kind, where, byte in data.draw(DAMAGE):
        k = where % len(wire)
        if kind == 'lose':
            del wire[k]
        elif kind == 'insert':
            wire.insert(k, byte)
        else:
            wire[k] ^= 1 << (byte % 8)
    reader = stream.reader()
    got = reader.feed(bytes(wire))
    assert all(stream.as_sent(item) in sent for item in got)
    if stream.accounted is not None and len(got) < len(sent):
        assert stream.accounted(reader)  # counted, or a frame still incomplete


@given(st.builds(proto.ImuSample, st.integers(0, 255), st.integers(0, 65535),
                 st.tuples(*[st.integers(-32768, 32767)] * 3),
                 st.tuples(*[st.integers(-32768, 32767)] * 3),
                 st.tuples(*[st.integers(-32768, 32767)] * 3), st.integers(0, 15)))
def test_imu_sample_checks_follow_ranges_and_flags(sample):
    reason, mag_ok = proto.sample_faults(sample)
    accel_bad = sample.flags & proto.FLAG_ACCEL_FAIL or max(map(abs, sample.accel)) > 4096
    gyro_bad = sample.flags & proto.FLAG_GYRO_FAIL or max(map(abs, sample.gyro)) > 30500
    assert bool(reason) == bool(accel_bad or gyro_bad)
    if mag_ok:
        assert sample.mag_new and all(-2048 <= c < 2048 for c in sample.mag)
