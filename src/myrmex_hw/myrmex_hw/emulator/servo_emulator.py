"""Servo-bus emulator on a pseudo-terminal: Hitec HMI or Dynamixel 2.0, with wire timing.

The driver opens the pty slave (or the ``--link`` symlink) like a USB adapter. Every byte
the host writes occupies the emulated line for ``bits / baud`` seconds (11 bits for HMI
8N2, 10 for Dynamixel 8N1); echoes and replies are written back when their last bit would
have left the wire, so a full bus cycle takes its real time. HMI runs on a single wire: the
host reads back its own bytes, and the servo's two reply bytes land in the frame's last two
slots. Servos move toward their goal at a speed limit. Faults (drop, corrupt, delay,
silent, vanish, lose, insert: see :mod:`myrmex_hw.emulator.faults`) are injected with
:meth:`ServoEmulator.inject` or ``--fault``.

Run by hand::

    ros2 run myrmex_hw servo_emulator --protocol hmi --link /tmp/myrmex_servo

It prints the path it serves on stdout, then runs until interrupted.
"""

from __future__ import annotations

import argparse
from collections import deque
from collections.abc import Mapping, Sequence
import ctypes
import os
import random
import select
import struct
import sys
import threading
import time

from myrmex_hw import dynamixel as dxl
from myrmex_hw import hmi
from myrmex_hw.emulator.faults import Fault, serve_until_signalled
from myrmex_hw.emulator.pty_link import PtyDevice
from myrmex_hw.errors import DynamixelProtocolError

__all__ = ['EmulatedServo', 'ServoEmulator', 'main']

DEFAULT_BAUD = {'hmi': 19200, 'dynamixel': 1_000_000}
MODEL_XM430_W350 = 1020


def _fine_timer_slack() -> None:
    """Ask Linux for 1 us timer slack on this thread (default 50 us), so replies leave on time.

    This changes only how precisely the thread's sleeps end, not its priority.
    """
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(29, 1000, 0, 0, 0)  # PR_SET_TIMERSLACK, in ns
    except (OSError, AttributeError):
        return  # not Linux: default slack


class EmulatedServo:
    """Position servo with a speed limit (ticks/s); position evolves in emulator time."""

    def __init__(self, servo_id: int, tick: float, max_speed: float) -> None:
        self.servo_id = servo_id
        self.pos = float(tick)
        self.goal = float(tick)
        self.max_speed = max_speed
        self.speed_frac = 1.0
        self.torque = True
        self._t = time.monotonic()

    def at(self, t: float) -> float:
        """Advance to time ``t`` and return the position in ticks."""
        dt = max(0.0, t - self._t)
        self._t = max(self._t, t)
        if self.torque:
            step = self.max_speed * self.speed_frac * dt
            delta = self.goal - self.pos
            self.pos += max(-step, min(step, delta))
        return self.pos

    def set_goal(self, t: float, tick: float) -> None:
        """New goal at time ``t`` (switches torque on)."""
        self.at(t)
        self.goal = float(tick)
        self.torque = True


class ServoEmulator(PtyDevice):
    """A bus of emulated servos behind one pty.

    Args:
        protocol: ``hmi`` or ``dynamixel``.
        ids: servo ids on the bus.
        baudrate: emulated line rate (default 19200 for HMI, 1 Mbps for Dynamixel).
        echo: the host reads back its own bytes (default: HMI yes, Dynamixel no).
        link: optional stable symlink to the pty slave.
        max_speed_dps: servo speed limit in degrees per second.
        initial: starting tick of every servo (default: the protocol's neutral).
        return_delay: Dynamixel Return Delay Time in seconds.
        seed: random seed for probabilistic faults.
    """

    thread_name = 'servo-emulator'

    def __init__(self, protocol: str, ids: Sequence[int], baudrate: int | None = None,
                 echo: bool | None = None, link: str | None = None,
                 max_speed_dps: float = 400.0, initial: float | None = None,
                 return_delay: float = 0.0, seed: int = 0) -> None:
        if protocol not in DEFAULT_BAUD:
            msg = f'servo emulator: unknown protocol {protocol!r}'
            raise ValueError(msg)
        self.protocol = protocol
        self.baudrate = baudrate or DEFAULT_BAUD[protocol]
        self.echo = (protocol == 'hmi') if echo is None else echo
        bits = hmi.BITS_PER_BYTE if protocol == 'hmi' else dxl.BITS_PER_BYTE
        self.byte_time = bits / self.baudrate
        per_deg = 10.0 if protocol == 'hmi' else 4096 / 360.0
        neutral = 1500.0 if protocol == 'hmi' else 2048.0
        start = neutral if initial is None else float(initial)
        self.servos = {i: EmulatedServo(i, start, max_speed_dps * per_deg) for i in ids}
        self.return_delay = return_delay
        if protocol == 'dynamixel':
            dxl.crc16(b'')  # builds the CRC table now, not within the first reply's time
        self.rng = random.Random(seed)
        self.faults: list[tuple[float, Fault]] = []
        super().__init__(link)
        self.applied: list[tuple[float, int, int]] = []
        self.bad_frames = 0
        self.frames = 0
        self.vanished = 0
        self._lock = threading.Lock()
        self._out: deque[tuple[float, bytes]] = deque()
        self._wire_free = 0.0
        self._host_free = 0.0
        self.collisions = 0
        self._rx = bytearray()
        self._rx_t: list[float] = []
        self._frame_fate: dict[str, object] = {}
        self._vanish_at = float('inf')
        self._vanish_for = 0.0

    # -- public API ---------------------------------------------------------------------
    def inject(self, fault: Fault) -> None:
        """Add a fault, active ``fault.after`` s from now."""
        with self._lock:
            if fault.kind == 'vanish':
                self._vanish_at = time.monotonic() + fault.after
                self._vanish_for = fault.duration
            else:
                self.faults.append((time.monotonic() + fault.after, fault))

    def hold(self, ticks: Mapping[int, float]) -> None:
        """Put servos at rest at ``ticks`` (id -> tick): position and goal."""
        t = time.monotonic()
        with self._lock:
            for i, tick in ticks.items():
                servo = self.servos[i]
                servo.at(t)
                servo.pos = servo.goal = float(tick)

    def clear_faults(self) -> None:
        """Remove every fault."""
        with self._lock:
            self.faults.clear()

    def positions(self) -> dict[int, float]:
        """Present position of every servo (ticks)."""
        t = time.monotonic()
        with self._lock:
            return {i: s.at(t) for i, s in self.servos.items()}

    # -- fault helpers --------------------------------------------------------------------
    def _active(self, kind: str, servo: int | None, where: str | None = None) -> Fault | None:
        now = time.monotonic()
        for start, fault in self.faults:
            if fault.kind == kind and now >= start and (where is None or fault.where == where):
                if fault.hits(self.rng, servo):
                    return fault
        return None

    def _flip(self, data: bytes) -> bytes:
        buf = bytearray(data)
        k = self.rng.randrange(len(buf))
        buf[k] ^= 1 << self.rng.randrange(8)
        return bytes(buf)

    # -- main loop --------------------------------------------------------------------------
    def run(self) -> None:
        """Serve until :meth:`stop`."""
        _fine_timer_slack()
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= self._vanish_at:
                self._do_vanish()
                continue
            timeout = 0.05
            if self._out:
                timeout = max(0.0, min(timeout, self._out[0][0] - now))
            try:
                ready, _, _ = select.select([self.pty.master], [], [], timeout)
            except (OSError, ValueError):
                break
            if ready:
                try:
                    data = os.read(self.pty.master, 4096)
                except OSError:
                    data = b''
                if data:
                    with self._lock:
                        self._receive(data, time.monotonic())
            self._flush()

    def _do_vanish(self) -> None:
        self.pty.close()
        self.vanished += 1
        self._out.clear()
        self._rx.clear()
        self._rx_t.clear()
        self._stop.wait(self._vanish_for)
        self._vanish_at = float('inf')
        if not self._stop.is_set():
            self.pty.open()

    def _emit(self, due: float, data: bytes) -> None:
        self._out.append((due, data))

    def _flush(self) -> None:
        now = time.monotonic()
        chunk = bytearray()
        while self._out and self._out[0][0] <= now:
            chunk += self._out.popleft()[1]
        if chunk:
            try:
                os.write(self.pty.master, bytes(chunk))
            except OSError:
                pass  # the pty is being torn down

    def _receive(self, data: bytes, t_arrival: float) -> None:
        if self.protocol == 'hmi':
            for b in data:
                self._wire_free = max(self._wire_free, t_arrival) + self.byte_time
                self._hmi_byte(b, self._wire_free)
            return
        if self._out and self._out[-1][0] > t_arrival:
            # The host started sending while servos still had replies to send: on a
            # half-duplex line they collide, and the late replies are lost.
            self._out.clear()
            self.collisions += 1
        start = max(self._host_free, t_arrival)
        times = [start + (k + 1) * self.byte_time for k in range(len(data))]
        self._host_free = times[-1]
        self._wire_free = max(self._wire_free, times[-1])
        if self.echo:
            self._emit(times[-1], bytes(data))
        self._rx += data
        self._rx_t += times
        self._dxl_parse()

    # -- HMI ------------------------------------------------------------------------------
    def _hmi_byte(self, b: int, t: float) -> None:
        rx = self._rx
        if not rx and b != hmi.HEADER:
            self._echo(b, t)
            return
        if not rx:
            fault = self._active('corrupt', None, 'request')
            self._frame_fate = {'corrupt_at': self.rng.randrange(hmi.REQUEST_LEN)
                                if fault else -1, 'reply': None}
        if len(rx) == self._frame_fate.get('corrupt_at'):
            b ^= 1 << self.rng.randrange(8)
        rx.append(b)
        n = len(rx)
        if n <= hmi.REQUEST_LEN:
            self._echo(b, t)
            if n == hmi.REQUEST_LEN:
                self._frame_fate['reply'] = self._hmi_request(bytes(rx), t)
            return
        reply = self._frame_fate.get('reply')
        if isinstance(reply, bytes):
            byte = reply[n - 6:n - 5]
            if n == 6 and self._frame_fate.get('lose'):
                byte = b''
            elif n == 6 and self._frame_fate.get('insert'):
                byte += bytes((self.rng.randrange(256),))
            self._emit(t + self._hmi_delay(), byte)
        else:
            self._echo(b, t)
        if n == hmi.FRAME_LEN:
            rx.clear()

    def _hmi_delay(self) -> float:
        fault = self._active('delay', None)
        return fault.delay if fault else 0.0

    def _echo(self, b: int, t: float) -> None:
        if self.echo:
            self._emit(t + self._hmi_delay(), bytes((b,)))

    def _hmi_request(self, req: bytes, t: float) -> bytes | None:
        cmd, p1, p2, chk = req[1], req[2], req[3], req[4]
        if hmi.checksum(cmd, p1, p2) != chk:
            self.bad_frames += 1
            return None
        self.frames += 1
        target: int | None = None
        word: int | None = None
        if cmd <= hmi.MAX_SERVO_ID:
            target = cmd
            servo = self.servos.get(cmd)
            if servo is not None:
                tick = (p1 << 8) | p2
                servo.set_goal(t, tick)
                self.applied.append((t, cmd, tick))
                word = round(servo.at(t))
        elif cmd == hmi.CMD_SET_SPEED_READ:
            target = p1
            servo = self.servos.get(p1)
            if servo is not None:
                servo.at(t)
                servo.speed_frac = 1.0 if p2 == 0 else min(p2, 100) / 100.0
                word = round(servo.at(t))
        elif cmd == hmi.CMD_RELEASE:
            target = p1
            servo = self.servos.get(p1)
            if servo is not None:
                servo.at(t)
                servo.torque = False
                word = 0x0300
        elif cmd == hmi.CMD_READ_VERSION and len(self.servos) == 1:
            target = next(iter(self.servos))
            word = 0x6E00 | target
        elif cmd == hmi.CMD_SET_ALL:
            for i, servo in self.servos.items():
                servo.set_goal(t, (p1 << 8) | p2)
                self.applied.append((t, i, (p1 << 8) | p2))
        if word is None or target not in self.servos:
            return None
        if self._active('silent', target) or self._active('drop', target):
            return None
        out = bytes((word >> 8 & 0xFF, word & 0xFF))
        if self._active('corrupt', target, 'reply'):
            out = self._flip(out)
        self._frame_fate['lose'] = self._active('lose', target) is not None
        self._frame_fate['insert'] = self._active('insert', target) is not None
        return out

    # -- Dynamixel ----------------------------------------------------------------------------
    def _dxl_parse(self) -> None:
        rx = self._rx
        while True:
            start = rx.find(dxl.HEADER)
            if start < 0:
                keep = 3 if len(rx) >= 3 else len(rx)
                del rx[:len(rx) - keep]
                del self._rx_t[:len(self._rx_t) - keep]
                return
            if start:
                del rx[:start]
                del self._rx_t[:start]
            if len(rx) < 7:
                return
            total = (rx[5] | rx[6] << 8) + 7
            if total > 1024:
                del rx[:1]
                del self._rx_t[:1]
                continue
            if len(rx) < total:
                return
            raw = bytes(rx[:total])
            t_done = self._rx_t[total - 1]
            del rx[:total]
            del self._rx_t[:total]
            if self._active('corrupt', None, 'request'):
                raw = self._flip(raw)
            try:
                pkt = dxl.decode_packet(raw)
            except DynamixelProtocolError:
                self.bad_frames += 1
                if len(raw) > 4 and raw[4] in self.servos:
                    self._dxl_reply(raw[4], t_done, dxl.status(raw[4], 0x03))
                continue
            self.frames += 1
            self._dxl_packet(pkt, t_done)

    def _lose_or_insert(self, servo: int | None, packet: bytes) -> bytes:
        k = self.rng.randrange(len(packet))
        if self._active('lose', servo):
            return packet[:k] + packet[k + 1:]
        if self._active('insert', servo):
            return packet[:k] + bytes((self.rng.randrange(256),)) + packet[k:]
        return packet

    def _dxl_reply(self, servo_id: int, t_done: float, packet: bytes) -> None:
        if self._active('silent', servo_id) or self._active('drop', servo_id):
            return
        fault = self._active('delay', servo_id)
        if self._active('corrupt', servo_id, 'reply'):
            packet = self._flip(packet)
        packet = self._lose_or_insert(servo_id, packet)
        begin = max(self._wire_free, t_done + self.return_delay + (fault.delay if fault else 0))
        self._wire_free = begin + len(packet) * self.byte_time
        self._emit(self._wire_free, packet)

    def _table_read(self, servo: EmulatedServo, t: float, address: int, length: int) -> bytes:
        table = bytearray(256)
        table[0:2] = struct.pack('<H', MODEL_XM430_W350)
        table[6] = 46
        table[7] = servo.servo_id
        table[9] = round(self.return_delay / 2e-6) & 0xFF
        table[64] = 1 if servo.torque else 0
        table[116:120] = struct.pack('<i', round(servo.goal))
        table[132:136] = struct.pack('<i', round(servo.at(t)))
        return bytes(table[address:address + length])

    def _table_write(self, servo: EmulatedServo, t: float, address: int, data: bytes) -> None:
        if address == dxl.ADDR_GOAL_POSITION and len(data) >= 4:
            tick = struct.unpack('<i', data[:4])[0]
            servo.set_goal(t, tick)
            self.applied.append((t, servo.servo_id, tick))
        elif address == dxl.ADDR_TORQUE_ENABLE and data:
            servo.at(t)
            servo.torque = bool(data[0])

    def _dxl_packet(self, pkt: dxl.Packet, t: float) -> None:
        p = pkt.params
        inst = pkt.instruction
        if inst == dxl.INST_PING:
            ids = sorted(self.servos) if pkt.servo_id == dxl.BROADCAST_ID else [pkt.servo_id]
            for i in ids:
                if i in self.servos:
                    self._dxl_reply(i, t, dxl.status(i, 0, struct.pack('<HB',
                                                                       MODEL_XM430_W350, 46)))
        elif inst == dxl.INST_READ and len(p) == 4 and pkt.servo_id in self.servos:
            address, length = struct.unpack('<HH', p)
            data = self._table_read(self.servos[pkt.servo_id], t, address, length)
            self._dxl_reply(pkt.servo_id, t, dxl.status(pkt.servo_id, 0, data))
        elif inst == dxl.INST_WRITE and len(p) > 2:
            address = p[0] | p[1] << 8
            for i in ([pkt.servo_id] if pkt.servo_id != dxl.BROADCAST_ID else list(self.servos)):
                if i in self.servos:
                    self._table_write(self.servos[i], t, address, p[2:])
            if pkt.servo_id in self.servos:
                self._dxl_reply(pkt.servo_id, t, dxl.status(pkt.servo_id, 0))
        elif inst == dxl.INST_SYNC_WRITE and len(p) >= 4:
            address, length = struct.unpack('<HH', p[:4])
            k = 4
            while k + 1 + length <= len(p):
                i = p[k]
                if i in self.servos:
                    self._table_write(self.servos[i], t, address, p[k + 1:k + 1 + length])
                k += 1 + length
        elif inst == dxl.INST_SYNC_READ and len(p) >= 4:
            address, length = struct.unpack('<HH', p[:4])
            for i in p[4:]:
                if i in self.servos:
                    data = self._table_read(self.servos[i], t, address, length)
                    self._dxl_reply(i, t, dxl.status(i, 0, data))
        elif inst == dxl.INST_FAST_SYNC_READ and len(p) >= 4:
            address, length = struct.unpack('<HH', p[:4])
            blocks = []
            for i in p[4:]:
                if i in self.servos and not (self._active('silent', i)
                                             or self._active('drop', i)):
                    blocks.append((i, 0, self._table_read(self.servos[i], t, address, length)))
            if blocks:
                packet = dxl.fast_sync_status(blocks)
                if self._active('corrupt', None, 'reply'):
                    packet = self._flip(packet)
                packet = self._lose_or_insert(None, packet)
                late = self._active('delay', None)
                begin = max(self._wire_free, t + self.return_delay + (late.delay if late else 0))
                self._wire_free = begin + len(packet) * self.byte_time
                self._emit(self._wire_free, packet)


def _ids(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(','):
        lo, _, hi = part.partition('-')
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def main(args: Sequence[str] | None = None) -> int:
    """Command-line entry point (``ros2 run myrmex_hw servo_emulator``)."""
    parser = argparse.ArgumentParser(prog='servo_emulator', description=__doc__.split('\n')[0])
    parser.add_argument('--protocol', choices=('hmi', 'dynamixel'), default='hmi')
    parser.add_argument('--ids', default='1-18', help='servo ids, e.g. 1-18 or 1,2,5-9')
    parser.add_argument('--baud', type=int, default=None, help='line rate (bit/s)')
    parser.add_argument('--echo', choices=('auto', 'on', 'off'), default='auto',
                        help='host reads back its own bytes (auto: HMI on, Dynamixel off)')
    parser.add_argument('--link', default=None, help='stable symlink to the pty slave')
    parser.add_argument('--max-speed', type=float, default=400.0, help='servo speed (deg/s)')
    parser.add_argument('--return-delay', type=float, default=0.0,
                        help='Dynamixel return delay time (s)')
    parser.add_argument('--fault', action='append', default=[],
                        help='KIND[:key=value,...], e.g. silent:servo=5, corrupt:rate=0.05')
    parser.add_argument('--seed', type=int, default=0)
    # ros2 run passes --ros-args ...; ignore everything after it.
    argv = list(sys.argv[1:] if args is None else args)
    if '--ros-args' in argv:
        argv = argv[:argv.index('--ros-args')]
    opts = parser.parse_args(argv)
    echo = None if opts.echo == 'auto' else opts.echo == 'on'
    emulator = ServoEmulator(opts.protocol, _ids(opts.ids), baudrate=opts.baud, echo=echo,
                             link=opts.link, max_speed_dps=opts.max_speed,
                             return_delay=opts.return_delay, seed=opts.seed)
    return serve_until_signalled(emulator, opts.fault, parser)


if __name__ == '__main__':
    sys.exit(main())
