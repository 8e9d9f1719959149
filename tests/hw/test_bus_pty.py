"""Servo buses against the emulators on real ptys: wire bytes, servo motion, every fault.

The emulator runs in a thread of the test process on the master side of a pty; the bus
opens the slave like a USB adapter. "Wrong commands reaching the bus" are goal positions
the emulated servos accepted that the test never commanded; their count must be zero.
"""

from __future__ import annotations

import struct
import time

import dynamixel_sdk
import pytest

from myrmex_hw import hmi
from myrmex_hw.bus import SerialDynamixelBus, SerialHmiBus
from myrmex_hw.emulator.faults import Fault, parse_fault
from myrmex_hw.emulator.servo_emulator import ServoEmulator
from myrmex_hw.errors import TransportError
from myrmex_hw.transport import SerialTransport

IDS = list(range(1, 19))
pytestmark = pytest.mark.integration


def make(protocol: str, link=None, fast=False, **kwargs):
    emu = ServoEmulator(protocol, IDS, link=link, **kwargs).start()
    if protocol == 'hmi':
        bus = SerialHmiBus(SerialTransport(emu.path, 19200, 2), IDS)
    else:
        # A generous read margin: these tests are about correctness on a loaded machine,
        # where the emulator thread may be descheduled for milliseconds (bench_hw does timing).
        bus = SerialDynamixelBus(SerialTransport(emu.path, 1_000_000), IDS, fast_read=fast,
                                 margin=0.02)
    bus.open()
    return emu, bus


@pytest.fixture
def hmi_bus():
    emu, bus = make('hmi')
    yield emu, bus
    bus.close()
    emu.stop()


@pytest.fixture(params=[False, True], ids=['sync_read', 'fast_sync_read'])
def dxl_bus(request):
    emu, bus = make('dynamixel', fast=request.param)
    yield emu, bus
    bus.close()
    emu.stop()


def wrong_commands(emu: ServoEmulator, allowed: set[int]) -> list[tuple[int, int]]:
    return [(i, tick) for _, i, tick in emu.applied if tick not in allowed]


def test_hmi_cycle_bytes_motion_and_reply(hmi_bus):
    emu, bus = hmi_bus
    assert bus.ping() == IDS
    start = emu.frames
    results = [bus.cycle(dict.fromkeys(IDS, 1600)) for _ in range(6)]
    # One 7-byte frame per servo per cycle on the wire, nothing else.
    assert emu.frames - start == 6 * 18
    assert bus.transport.bytes_written >= 6 * 18 * hmi.FRAME_LEN
    seen = [r.positions[1] for r in results]
    assert seen == sorted(seen) and seen[0] < 1600  # moving at the speed limit...
    assert seen[-1] == 1600  # ...and arrived (400 deg/s: 10 deg in 25 ms)
    assert all(not r.timeouts and not r.errors for r in results)
    assert wrong_commands(emu, {1600}) == []


def test_hmi_silent_servo_reported_mid_cycle(hmi_bus):
    """A silent servo reaches ``on_miss`` while the rest of its cycle is still on the wire;
    a healthy bus never calls it."""
    emu, bus = hmi_bus
    misses: list[tuple[int, int]] = []  # (servo, bytes read back when reported)
    bus.on_miss = lambda servo: misses.append((servo, bus.transport.bytes_read))
    for _ in range(5):
        assert not bus.cycle(dict.fromkeys(IDS, 1500)).timeouts
    assert misses == []
    emu.inject(Fault('silent', servo=5))
    for _ in range(5):
        before = bus.transport.bytes_read
        result = bus.cycle(dict.fromkeys(IDS, 1500))
        assert result.timeouts == [5]
        servo, read = misses.pop()
        assert misses == []
        # Reported once the next frame's header followed servo 5's empty slots: 5 frames and
        # 2 bytes into the 18-frame read-back.
        assert servo == 5
        assert read - before == 5 * hmi.FRAME_LEN + 2
    emu.clear_faults()
    # A reply byte lost: the slip shows where servo 5's frame should end, long before the
    # read-back times out for want of that byte.
    emu.inject(Fault('lose', servo=5))
    for _ in range(3):
        before = bus.transport.bytes_read
        result = bus.cycle(dict.fromkeys(IDS, 1500))
        assert 5 in result.errors and 5 not in result.positions
        servo, read = misses.pop()
        assert (servo, read - before) == (5, 5 * hmi.FRAME_LEN + 2)
        assert misses == []


def test_hmi_separate_read_mode():
    emu, _ = make('hmi')
    bus = SerialHmiBus(SerialTransport(emu.path, 19200, 2), IDS, hmi.ReadMode.SEPARATE)
    try:
        bus.open()
        r = bus.cycle(dict.fromkeys(IDS, 1450))
        assert r.wire_time == pytest.approx(2 * 18 * 7 * 11 / 19200)
        assert set(r.positions) == set(IDS)
    finally:
        bus.close()
        emu.stop()


def test_dynamixel_cycle(dxl_bus):
    emu, bus = dxl_bus
    assert bus.ping() == IDS
    for _ in range(40):
        r = bus.cycle(dict.fromkeys(IDS, 2100))
    assert r.positions == dict.fromkeys(IDS, 2100)
    assert wrong_commands(emu, {2100}) == []


def hold(bus, emu, cycles, tick):
    """Cycles commanding a constant target; returns (results, truth)."""
    for _ in range(30):
        bus.cycle(dict.fromkeys(IDS, tick))
        if all(round(p) == tick for p in emu.positions().values()):
            break
    return [bus.cycle(dict.fromkeys(IDS, tick)) for _ in range(cycles)]


def recovers(bus, tick, cycles=20):
    """Every servo answers again within ``cycles`` cycles once the fault is gone."""
    return any(len(bus.cycle(dict.fromkeys(IDS, tick)).positions) == len(IDS)
               for _ in range(cycles))


def assert_no_wrong_positions(results, tick):
    for r in results:
        for i, p in r.positions.items():
            assert p == tick, f'servo {i} reported {p}, truth {tick}'


@pytest.mark.parametrize('fault', ['silent:servo=5', 'drop:rate=0.3',
                                   'corrupt:rate=0.3,where=request', 'delay:delay=0.2'])
def test_hmi_faults(hmi_bus, fault):
    emu, bus = hmi_bus
    hold(bus, emu, 1, 1550)
    emu.inject(parse_fault(fault))
    results = hold(bus, emu, 8, 1550)
    bad = sum(len(r.timeouts) + len(r.errors) for r in results)
    assert bad > 0
    if fault.startswith('silent'):
        assert all(r.timeouts == [5] for r in results)
    assert_no_wrong_positions(results, 1550)
    emu.clear_faults()
    time.sleep(0.3)  # let late bytes of the delayed cycles arrive and be discarded
    assert recovers(bus, 1550)
    assert_no_wrong_positions(hold(bus, emu, 3, 1550), 1550)
    assert wrong_commands(emu, {1550}) == []


@pytest.mark.parametrize('fault', ['silent:servo=7', 'drop:rate=0.3', 'corrupt:rate=0.5',
                                   'corrupt:rate=0.5,where=request', 'delay:delay=0.05'])
def test_dynamixel_faults(dxl_bus, fault):
    emu, bus = dxl_bus
    hold(bus, emu, 1, 2000)
    emu.inject(parse_fault(fault))
    results = hold(bus, emu, 20, 2000)
    assert sum(len(r.timeouts) + len(r.errors) for r in results) > 0
    assert_no_wrong_positions(results, 2000)
    emu.clear_faults()
    time.sleep(0.05)
    assert recovers(bus, 2000)
    assert_no_wrong_positions(hold(bus, emu, 3, 2000), 2000)
    # A corrupted request either fails its CRC at the servo or is not a goal write at all.
    assert wrong_commands(emu, {2000}) == []


@pytest.mark.parametrize('protocol', ['hmi', 'dynamixel'])
def test_port_vanishes_and_comes_back(tmp_path, protocol):
    link = tmp_path / 'ttyV0'
    emu, bus = make(protocol, link=str(link))
    tick = 1500 if protocol == 'hmi' else 2048
    try:
        bus.cycle(dict.fromkeys(IDS, tick))
        emu.inject(Fault('vanish', duration=0.5))
        with pytest.raises(TransportError, match='lost|not open'):
            for _ in range(50):
                bus.cycle(dict.fromkeys(IDS, tick))
        with pytest.raises(TransportError, match='cannot open'):
            bus.open()
        deadline = time.monotonic() + 5
        while True:
            try:
                bus.open()
                break
            except TransportError:
                assert time.monotonic() < deadline
                time.sleep(0.05)
        assert bus.ping() == IDS
        assert set(bus.cycle(dict.fromkeys(IDS, tick)).positions) == set(IDS)
        assert emu.vanished == 1
    finally:
        bus.close()
        emu.stop()


def test_dynamixel_sdk_talks_to_the_emulator():
    """The vendor SDK, unmodified, over the pty: an independent check of the emulator."""
    emu = ServoEmulator('dynamixel', IDS).start()
    port = dynamixel_sdk.PortHandler(emu.path)
    try:
        assert port.openPort()
        ph = dynamixel_sdk.PacketHandler(2.0)
        model, comm, err = ph.ping(port, 3)
        assert (model, comm, err) == (1020, dynamixel_sdk.COMM_SUCCESS, 0)
        writer = dynamixel_sdk.GroupSyncWrite(port, ph, 116, 4)
        for i in IDS:
            writer.addParam(i, list(struct.pack('<i', 1000 + i)))
        assert writer.txPacket() == dynamixel_sdk.COMM_SUCCESS
        time.sleep(0.5)
        reader = dynamixel_sdk.GroupSyncRead(port, ph, 132, 4)
        for i in IDS:
            reader.addParam(i)
        assert reader.txRxPacket() == dynamixel_sdk.COMM_SUCCESS
        assert [reader.getData(i, 132, 4) for i in IDS] == [1000 + i for i in IDS]
    finally:
        port.closePort()
        emu.stop()


class _LossyTransport(SerialTransport):
    """Loses one byte of what is read back, as line noise eating a start bit would."""

    def __init__(self, *args, lose_at: int, **kwargs):
        super().__init__(*args, **kwargs)
        self.lose_at = lose_at

    def read(self, n, timeout):
        data = super().read(n, timeout)
        if self.lose_at >= 0 and len(data) > self.lose_at:
            data = data[:self.lose_at] + data[self.lose_at + 1:]
            self.lose_at = -1
        return data


def test_hmi_lost_byte_costs_one_frame():
    emu = ServoEmulator('hmi', IDS).start()
    bus = SerialHmiBus(_LossyTransport(emu.path, 19200, 2, lose_at=3 * 7 + 2), IDS)
    try:
        bus.open()
        result = bus.cycle(dict.fromkeys(IDS, 1500))
        assert set(result.positions) == set(IDS) - {4}
        assert 4 in result.errors or 4 in result.timeouts
        assert result.positions == dict.fromkeys(set(IDS) - {4}, 1500)
        assert bus.resyncs >= 1
    finally:
        bus.close()
        emu.stop()
