"""Dynamixel 2.0 codec: e-manual examples, dynamixel-sdk as an oracle, stuffing, fuzzing."""

import struct

import dynamixel_sdk
from dynamixel_sdk.protocol2_packet_handler import Protocol2PacketHandler
from hypothesis import given
from hypothesis import strategies as st
import pytest

from myrmex_hw import dynamixel as dxl
from myrmex_hw.errors import DynamixelProtocolError

# ROBOTIS e-manual, protocol 2.0 worked examples.
EMANUAL = [
    (dxl.ping(1), 'FF FF FD 00 01 03 00 01 19 4E'),
    (dxl.read(1, 132, 4), 'FF FF FD 00 01 07 00 02 84 00 04 00 1D 15'),
    (dxl.write(1, 116, bytes((0x00, 0x02, 0x00, 0x00))),
     'FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89'),
    (dxl.sync_read(132, 4, [1, 2]), 'FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA'),
    (dxl.sync_write(116, 4, {1: bytes((0x96, 0, 0, 0)), 2: bytes((0xAA, 0, 0, 0))}),
     'FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87'),
    (dxl.status(1, 0, bytes((0x06, 0x04, 0x26))), 'FF FF FD 00 01 07 00 55 00 06 04 26 65 5D'),
]


@pytest.mark.parametrize(('packet', 'expected'), EMANUAL)
def test_emanual_examples(packet, expected):
    assert packet == bytes.fromhex(expected)


def test_crc_check_value():
    assert dxl.crc16(b'123456789') == 0xFEE8


class _CapturePort:
    """Duck-typed dynamixel_sdk port that records the bytes the SDK would send."""

    is_using = False

    def __init__(self):
        self.sent = b''

    def clearPort(self):
        pass

    def writePort(self, packet):
        self.sent += bytes(packet)
        return len(packet)

    def setPacketTimeout(self, n):
        pass


@given(st.binary(max_size=64))
def test_crc_matches_sdk(data):
    assert dxl.crc16(data) == Protocol2PacketHandler().updateCRC(0, list(data), len(data))


@given(st.dictionaries(st.integers(1, 252), st.integers(0, 4095), min_size=1, max_size=18))
def test_sync_write_matches_sdk(goals):
    port = _CapturePort()
    ph = dynamixel_sdk.PacketHandler(2.0)
    group = dynamixel_sdk.GroupSyncWrite(port, ph, 116, 4)
    for i, g in goals.items():
        group.addParam(i, list(struct.pack('<i', g)))
    assert group.txPacket() == dynamixel_sdk.COMM_SUCCESS
    ours = dxl.sync_write(116, 4, {i: struct.pack('<i', g) for i, g in goals.items()})
    assert ours == port.sent


@given(st.lists(st.integers(1, 252), min_size=1, max_size=18, unique=True))
def test_sync_read_matches_sdk(ids):
    for fast in (False, True):
        port = _CapturePort()
        group = dynamixel_sdk.GroupSyncRead(port, dynamixel_sdk.PacketHandler(2.0), 132, 4)
        for i in ids:
            group.addParam(i)
        tx = group.fastSyncReadTxPacket() if fast else group.txPacket()
        assert tx == dynamixel_sdk.COMM_SUCCESS
        ours = (dxl.fast_sync_read if fast else dxl.sync_read)(132, 4, ids)
        assert ours == port.sent


@given(st.binary(max_size=40).map(lambda b: b.replace(b'\x00', b'\xff')))
def test_stuffing_matches_sdk_add_stuffing(params):
    # Compare with addStuffing's return value (4.1.0's txPacket ignores it, see the notes).
    ph = Protocol2PacketHandler()
    body = [0xFF, 0xFF, 0xFD, 0x00, 1, 0, 0, dxl.INST_WRITE, *params, 0, 0]
    length = len(params) + 3
    body[5], body[6] = length & 0xFF, length >> 8
    stuffed = ph.addStuffing(body)
    crc = ph.updateCRC(0, stuffed, len(stuffed) - 2)
    stuffed[-2], stuffed[-1] = crc & 0xFF, crc >> 8
    assert dxl.encode_packet(1, dxl.INST_WRITE, params) == bytes(stuffed)


@given(st.binary(max_size=60))
def test_stuff_round_trip(region):
    stuffed = dxl.stuff(region)
    assert b'\xff\xff\xfd' not in stuffed.replace(b'\xff\xff\xfd\xfd', b'')
    assert dxl.unstuff(stuffed) == region


def test_stuffing_in_a_packet():
    pkt = dxl.write(1, 116, b'\xff\xff\xfd\x00')
    assert pkt == bytes.fromhex('FF FF FD 00 01 0A 00 03 74 00 FF FF FD FD 00') + pkt[-2:]
    assert dxl.decode_packet(pkt).params == b'\x74\x00\xff\xff\xfd\x00'


def test_errors_are_pinned():
    with pytest.raises(DynamixelProtocolError, match='CRC mismatch'):
        dxl.decode_packet(bytes.fromhex('FF FF FD 00 01 03 00 01 19 4F'))
    with pytest.raises(DynamixelProtocolError, match='header must be FF FF FD 00'):
        dxl.decode_packet(bytes.fromhex('FF FF FE 00 01 03 00 01 19 4E'))
    with pytest.raises(DynamixelProtocolError, match='stuffing violated'):
        dxl.unstuff(b'\xff\xff\xfd\x01')
    status = dxl.decode_packet(dxl.status(3, 0x84))
    assert status.error_text() == 'data range error, alert (hardware error status set)'


def test_fast_sync_status_round_trip():
    blocks = [(i, 0, struct.pack('<i', 1000 + i)) for i in range(1, 19)]
    pkt = dxl.fast_sync_status(blocks)
    assert len(pkt) == 8 + 8 * 18
    assert dxl.parse_fast_sync_status(pkt, 4) == {i: (0, d) for i, _, d in blocks}
    bad = bytearray(pkt)
    bad[20] ^= 1
    with pytest.raises(DynamixelProtocolError, match='CRC mismatch'):
        dxl.parse_fast_sync_status(bytes(bad), 4)


@given(st.binary(max_size=80))
def test_fuzz_decode_packet(data):
    try:
        pkt = dxl.decode_packet(data)
    except DynamixelProtocolError:
        return
    assert dxl.crc16(data[:-2]) == data[-2] | data[-1] << 8
    assert dxl.encode_packet(pkt.servo_id, pkt.instruction, pkt.params) == data


packets = st.builds(dxl.encode_packet, st.integers(0, 252),
                    st.integers(0, 255), st.binary(max_size=12))


@given(st.lists(st.one_of(packets, st.binary(max_size=12)), max_size=8), st.integers(1, 9))
def test_fuzz_stream_reader(parts, chunk):
    data = b''.join(parts)
    reader = dxl.PacketReader()
    got = []
    for k in range(0, len(data), chunk):
        got += reader.feed(data[k:k + chunk])
    for pkt in got:
        # Every packet yielded is a valid packet that was really on the wire.
        assert dxl.encode_packet(pkt.servo_id, pkt.instruction, pkt.params) in data


@given(st.binary(max_size=40), st.integers(1, 252), st.integers(0, 4095))
def test_reader_recovers_after_garbage(garbage, servo_id, tick):
    pkt = dxl.status(servo_id, 0, struct.pack('<i', tick))
    reader = dxl.PacketReader()
    got = reader.feed(garbage + b'\x00' * 20 + pkt)
    assert got[-1] == dxl.decode_packet(pkt)


@given(st.binary(max_size=40))
def test_fuzz_unstuff(region):
    try:
        out = dxl.unstuff(region)
    except DynamixelProtocolError:
        return
    assert dxl.stuff(out) == region


@given(st.binary(max_size=200), st.integers(0, 8))
def test_fuzz_fast_sync_status(data, length):
    try:
        blocks = dxl.parse_fast_sync_status(data, length)
    except DynamixelProtocolError:
        return
    assert dxl.crc16(data[:-2]) == data[-2] | data[-1] << 8
    assert all(len(d) == length for _, d in blocks.values())
