"""Servo buses: one :class:`ServoBus` interface, HMI, Dynamixel and mock implementations.

A bus works in servo ids and ticks; :mod:`myrmex_hw.bridge` converts to joints and
radians. One call of :meth:`ServoBus.cycle` is one full bus cycle: every target written
and every position read back, with the protocol's minimum number of transactions:

* HMI: the 18 frames are written back to back and read back together (each servo's reply
  lands in its own slots), so the cycle costs the wire time of 18 frames, 72.2 ms;
* Dynamixel: one sync write then one sync read (or fast sync read), sent together.

Bus faults never raise out of ``cycle`` except :class:`~myrmex_hw.errors.TransportError`
(port lost); timeouts and corrupt replies are reported in :class:`CycleResult`.

Replies are validated against the frames the host expects, never taken on trust. HMI (no
checksum on the two reply bytes): a frame's echo must match the request byte for byte
(header, id, parameters, checksum), and its reply counts only when the next frame's header
and command byte follow exactly seven bytes later (for the last frame: the read-back ends
there, no byte more), so a byte lost or inserted anywhere costs the frame it hit, and the
parser resynchronises on the next frame's echo. Dynamixel: header, CRC, instruction (status),
id and parameter length are checked; a status packet that fails its CRC is reported as an
error of the servo it names, not as silence.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
import struct
import time
from typing import Protocol

from myrmex_hw import dynamixel as dxl
from myrmex_hw import hmi
from myrmex_hw.errors import DynamixelProtocolError, HmiProtocolError, TransportError
from myrmex_hw.transport import SerialTransport, wire_time

__all__ = [
    'CycleResult',
    'MockServoBus',
    'SerialDynamixelBus',
    'SerialHmiBus',
    'ServoBus',
]


@dataclass
class CycleResult:
    """Outcome of one bus cycle.

    Attributes:
        positions: present position in ticks of every servo that answered validly.
        timeouts: ids that did not answer.
        errors: ids whose reply was corrupt or reported an error, with the reason.
        written: ids whose target was put on the wire this cycle.
        resyncs: times the parser had to realign on a frame boundary in this cycle.
        wire_time: seconds the cycle's bytes occupy the line.
        duration: seconds the cycle took (host clock).
    """

    positions: dict[int, int] = field(default_factory=dict)
    timeouts: list[int] = field(default_factory=list)
    errors: dict[int, str] = field(default_factory=dict)
    written: list[int] = field(default_factory=list)
    resyncs: int = 0
    wire_time: float = 0.0
    duration: float = 0.0


def _expected_start(starts: Sequence[int | None], k: int) -> int:
    """Where frame ``k`` of a read-back would start, from the frames before it found."""
    for j in range(k - 1, -1, -1):
        found = starts[j]
        if found is not None:
            return found + hmi.FRAME_LEN * (k - j)
    return hmi.FRAME_LEN * k


class ServoBus(Protocol):
    """What the bridge needs from a servo bus (ids and ticks).

    ``on_miss``, when set, is called from within :meth:`cycle` with the id of a servo whose
    reply is already known to be missing or unusable while the rest of the cycle is still on
    the wire (HMI: empty reply slots, or a framing slip right after them), so the fault is
    reported before the cycle ends; the cycle's result lists it as well.
    """

    ids: tuple[int, ...]
    on_miss: Callable[[int], None] | None

    def open(self) -> None:
        """Open the port. Raises TransportError."""

    def close(self) -> None:
        """Close the port; never raises."""

    def ping(self) -> list[int]:
        """Return the ids that answer. Raises TransportError."""

    def cycle(self, targets: Mapping[int, int] | None) -> CycleResult:
        """Write ``targets`` (id -> tick; ``None`` or missing ids: read only), read all."""

    def release(self) -> None:
        """Switch every servo's torque off (motor slack)."""

    def enable(self) -> None:
        """Switch torque on where the protocol needs it (a new target also re-enables)."""

    def cycle_wire_time(self) -> float:
        """Wire time of a full cycle with every target written (s)."""


class SerialHmiBus:
    """Hitec HMI over a single-wire serial line (19200 8N2, echo of the host's bytes).

    Args:
        transport: the serial port.
        ids: servo ids in cycle order.
        read_mode: see :class:`myrmex_hw.hmi.ReadMode`.
        speed: speed byte used by read-only frames (0xE9 sets it as a side effect).
        plausible: tick interval a genuine reply lies in; others count as corrupt.
        margin: seconds added to the wire time before a read times out.
    """

    def __init__(self, transport: SerialTransport, ids: Sequence[int],
                 read_mode: hmi.ReadMode = hmi.ReadMode.SET_POSITION_REPLY, speed: int = 100,
                 plausible: tuple[int, int] = (550, 2450), margin: float = 0.05) -> None:
        self.transport = transport
        self.resyncs = 0
        self.last_resyncs = 0
        self.ids = tuple(ids)
        self.read_mode = read_mode
        self.speed = speed
        self.plausible = plausible
        self.margin = margin
        self.on_miss: Callable[[int], None] | None = None

    def open(self) -> None:
        """Open the port and drop stale input."""
        self.transport.open()
        self.transport.discard_input()

    def close(self) -> None:
        """Close the port."""
        self.transport.close()

    def _wire(self, n_frames: int) -> float:
        return wire_time(n_frames * hmi.FRAME_LEN, self.transport.baudrate, hmi.BITS_PER_BYTE)

    def cycle_wire_time(self) -> float:
        """Wire time of a full cycle (s)."""
        per = 2 if self.read_mode is hmi.ReadMode.SEPARATE else 1
        return self._wire(per * len(self.ids))

    def _read_back(self, frames: list[bytes], watch: Mapping[int, int]) -> bytes:
        """The read-back of ``frames``, one frame at a time: a frame of ``watch`` (frame index
        -> servo id) whose echo sits where it should, but with nobody in its reply slots or
        without the next frame's header 7 bytes later (a reply byte lost or inserted), goes
        to :attr:`on_miss` at once; the full check of the read-back follows."""
        n = sum(len(f) for f in frames)
        deadline = time.monotonic() + self._wire(len(frames)) + self.margin
        rx = b''
        k = 0  # next frame to look at
        while len(rx) < n:
            want = min(n, (k + 1) * hmi.FRAME_LEN + 2) - len(rx) if watch else n - len(rx)
            chunk = self.transport.read(max(1, want), max(0.0, deadline - time.monotonic()))
            if not chunk:
                break
            rx += chunk
            while k + 1 < len(frames) and len(rx) >= (k + 1) * hmi.FRAME_LEN + 2:
                begin, end = k * hmi.FRAME_LEN, (k + 1) * hmi.FRAME_LEN
                if (k in watch and self.on_miss is not None
                        and rx[begin:begin + hmi.REQUEST_LEN] == frames[k][:hmi.REQUEST_LEN]
                        and (rx[end:end + 2] != frames[k + 1][:2]  # a framing slip
                             or rx[begin + hmi.REQUEST_LEN:end] == b'\x00\x00')):  # silence
                    self.on_miss(watch[k])
                k += 1
        return rx

    def _exchange(self, frames: list[bytes],
                  watch: Mapping[int, int] | None = None) -> list[bytes | str | None]:
        """Send frames back to back; each frame's 7 read-back bytes, an error text when they
        cannot be trusted (a framing slip), or None when nothing came back for it."""
        tx = b''.join(frames)
        self.transport.discard_input()
        self.transport.write(tx)
        rx = self._read_back(frames, watch or {})
        if len(rx) == len(tx):
            # A byte inserted anywhere leaves one more behind: wait two byte times for it.
            rx += self.transport.read(8, wire_time(2, self.transport.baudrate,
                                                   hmi.BITS_PER_BYTE))
        self.last_resyncs = 0
        starts: list[int | None] = []
        cursor = 0
        for frame in frames:
            request = frame[:hmi.REQUEST_LEN]
            found: int | None = cursor
            if rx[cursor:cursor + hmi.REQUEST_LEN] != request:
                # A byte lost or added before this frame: look for its echo nearby (late
                # bytes of an earlier cycle may come first), so one bad byte costs one frame.
                hit = rx.find(request, max(0, cursor - 3),
                              cursor + hmi.FRAME_LEN * (3 if not starts else 1) + 3)
                found = hit if hit >= 0 else None
                if found is not None:
                    self.resyncs += 1
                    self.last_resyncs += 1
            starts.append(found)
            if found is not None:
                cursor = found + hmi.FRAME_LEN
            else:
                cursor += hmi.FRAME_LEN
        out: list[bytes | str | None] = []
        for k, begin in enumerate(starts):
            if begin is None:
                # Nothing where the frame would be: silence; something else: garbled.
                out.append(None if len(rx) <= _expected_start(starts, k) else
                           'HMI echo not found: the read-back is garbled')
                continue
            end = begin + hmi.FRAME_LEN
            if k + 1 < len(frames):
                boundary = rx[end:end + 2] == frames[k + 1][:2]
            else:
                boundary = len(rx) == end
            if len(rx) < end:
                out.append('HMI frame cut short: a byte was lost')
            elif not boundary:
                out.append('HMI framing slip: the next frame does not start 7 bytes after '
                           'this one (a reply byte lost or inserted)')
            else:
                out.append(rx[begin:end])
        return out

    def _reply(self, sent: bytes, got: bytes | str | None) -> int | str | None:
        """Reply word, an error text, or None for no answer."""
        if got is None or isinstance(got, str):
            return got
        try:
            word = hmi.reply_of(sent, got)
        except HmiProtocolError as exc:
            return str(exc)
        if word == hmi.NO_REPLY:
            return None
        if not self.plausible[0] <= word <= self.plausible[1]:
            return f'implausible reply {word}'
        return word

    def ping(self, retries: int = 3) -> list[int]:
        """Ids answering a 0xE9 read (servos that miss one get ``retries`` tries)."""
        alive: list[int] = []
        for _ in range(retries):
            todo = [i for i in self.ids if i not in alive]
            if not todo:
                break
            frames = [hmi.set_speed_read_position(i, self.speed) for i in todo]
            replies = [self._reply(f, g) for f, g in zip(frames, self._exchange(frames),
                                                         strict=True)]
            alive += [i for i, r in zip(todo, replies, strict=True) if isinstance(r, int)]
        return [i for i in self.ids if i in alive]

    def cycle(self, targets: Mapping[int, int] | None) -> CycleResult:
        """One transaction per servo (two in SEPARATE mode)."""
        t0 = time.monotonic()
        targets = targets or {}
        frames: list[bytes] = []
        reads: list[tuple[int, int]] = []  # (frame index, id) whose reply is the position
        written: list[int] = []
        for i in self.ids:
            if i in targets:
                frames.append(hmi.set_position(i, targets[i]))
                written.append(i)
                if self.read_mode is hmi.ReadMode.SEPARATE:
                    frames.append(hmi.set_speed_read_position(i, self.speed))
            else:
                frames.append(hmi.set_speed_read_position(i, self.speed))
            reads.append((len(frames) - 1, i))
        got = self._exchange(frames, dict(reads) if self.on_miss is not None else None)
        result = CycleResult(written=written, resyncs=self.last_resyncs,
                             wire_time=self._wire(len(frames)))
        for k, i in reads:
            reply = self._reply(frames[k], got[k])
            if reply is None:
                result.timeouts.append(i)
            elif isinstance(reply, str):
                result.errors[i] = reply
            else:
                result.positions[i] = reply
        result.duration = time.monotonic() - t0
        return result

    def release(self) -> None:
        """Send a release frame to every servo."""
        self._exchange([hmi.release(i) for i in self.ids])

    def enable(self) -> None:
        """HMI servos start holding on the next set-position frame; nothing to send."""


class SerialDynamixelBus:
    """Dynamixel Protocol 2.0 (X series) over a half-duplex adapter (U2D2 or similar).

    Args:
        transport: the serial port (8N1).
        ids: servo ids.
        fast_read: use Fast Sync Read (one combined status packet).
        echo: the adapter echoes the host's bytes (a bare single-wire link).
        margin: seconds added to the expected wire time before a read times out.
    """

    def __init__(self, transport: SerialTransport, ids: Sequence[int], fast_read: bool = False,
                 echo: bool = False, margin: float = 0.003) -> None:
        self.transport = transport
        self.ids = tuple(ids)
        self.fast_read = fast_read
        self.echo = echo
        self.margin = margin
        self.reader = dxl.PacketReader()
        self.on_miss: Callable[[int], None] | None = None  # statuses are read to the end

    def open(self) -> None:
        """Open the port and drop stale input."""
        self.transport.open()
        self.transport.discard_input()

    def close(self) -> None:
        """Close the port."""
        self.transport.close()

    def _wire(self, n_bytes: int) -> float:
        return wire_time(n_bytes, self.transport.baudrate, dxl.BITS_PER_BYTE)

    def _status_bytes(self) -> int:
        n = len(self.ids)
        return 8 + 8 * n if self.fast_read else 15 * n

    def cycle_wire_time(self) -> float:
        """Wire time of sync write + sync read + statuses (s)."""
        n = len(self.ids)
        return self._wire(14 + 5 * n + 14 + n + self._status_bytes())

    def _send(self, tx: bytes) -> None:
        self.transport.discard_input()
        self.reader.clear()
        self.transport.write(tx)
        if self.echo:
            back = self.transport.read(len(tx), self._wire(len(tx)) + self.margin)
            if back != tx:
                self.reader.errors += 1

    def _collect(self, want: set[int], n_bytes: int, inst_len: int,
                 last: int | None = None) -> dict[int, dxl.Packet]:
        """Status packets of ``want`` until all came, the deadline, or the one of ``last``:
        servos answer a sync read in the order of its ids, so after the last one's packet
        nothing more comes (a missing or corrupt one before it costs no wait)."""
        got: dict[int, dxl.Packet] = {}
        deadline = time.monotonic() + self._wire(n_bytes + inst_len) + self.margin
        while want - set(got) and last not in got:
            # Once the deadline has passed, the read is a poll: what arrived in time counts.
            remaining = max(0.0, deadline - time.monotonic())
            data = self.transport.read_available(remaining)
            for pkt in self.reader.feed(data):
                if pkt.is_status and pkt.servo_id in want:
                    got[pkt.servo_id] = pkt
            if not data and remaining <= 0.0:
                break
        return got

    def ping(self, retries: int = 3) -> list[int]:
        """Ids answering a ping (one instruction per id, up to ``retries`` tries each)."""
        alive = []
        margin, self.margin = self.margin, max(self.margin, 0.05)
        try:
            for i in self.ids:
                for _ in range(retries):
                    self._send(dxl.ping(i))
                    if i in self._collect({i}, 14, 10):
                        alive.append(i)
                        break
        finally:
            self.margin = margin
        return alive

    def _write_all(self, address: int, size: int, values: Mapping[int, int]) -> bytes:
        data = {i: struct.pack('<i' if size == 4 else '<B', v) for i, v in values.items()}
        return dxl.sync_write(address, size, data)

    def cycle(self, targets: Mapping[int, int] | None) -> CycleResult:
        """Sync write of Goal Position, then (fast) sync read of Present Position."""
        t0 = time.monotonic()
        tx = b''
        written: list[int] = []
        if targets:
            values = {i: targets[i] for i in self.ids if i in targets}
            tx += self._write_all(dxl.ADDR_GOAL_POSITION, 4, values)
            written = list(values)
        if self.fast_read:
            tx += dxl.fast_sync_read(dxl.ADDR_PRESENT_POSITION, 4, self.ids)
        else:
            tx += dxl.sync_read(dxl.ADDR_PRESENT_POSITION, 4, self.ids)
        result = CycleResult(written=written, wire_time=self._wire(len(tx) + self._status_bytes()))
        self._send(tx)
        if self.fast_read:
            self._collect_fast(result)
        else:
            errors_before = self.reader.errors
            got = self._collect(set(self.ids), self._status_bytes(), len(tx), self.ids[-1])
            result.resyncs = self.reader.errors - errors_before
            for i in self.ids:
                pkt = got.get(i)
                if pkt is None:
                    if i in self.reader.bad_ids:
                        result.errors[i] = ('status packet failed its check: '
                                            f'{self.reader.bad_ids[i]}')
                    else:
                        result.timeouts.append(i)
                elif pkt.error & 0x7F:
                    result.errors[i] = f'status error: {pkt.error_text()}'
                elif len(pkt.data) != 4:
                    result.errors[i] = f'status of {len(pkt.data)} data bytes, expected 4'
                else:
                    result.positions[i] = struct.unpack('<i', pkt.data)[0]
        result.duration = time.monotonic() - t0
        return result

    def _collect_fast(self, result: CycleResult) -> None:
        n = self._status_bytes()
        raw = self.transport.read(n, self._wire(n + 150) + self.margin)
        blocks: dict[int, tuple[int, bytes]] = {}
        if len(raw) == n:
            try:
                blocks = dxl.parse_fast_sync_status(raw, 4)
            except DynamixelProtocolError as exc:
                self.reader.errors += 1
                for i in self.ids:
                    result.errors[i] = str(exc)
                return
        for i in self.ids:
            if i not in blocks:
                result.timeouts.append(i)
            elif blocks[i][0] & 0x7F:
                result.errors[i] = f'status error {blocks[i][0]}'
            else:
                result.positions[i] = struct.unpack('<i', blocks[i][1])[0]

    def release(self) -> None:
        """Torque off on every servo (sync write of Torque Enable = 0)."""
        self._send(self._write_all(dxl.ADDR_TORQUE_ENABLE, 1, dict.fromkeys(self.ids, 0)))

    def enable(self) -> None:
        """Torque on on every servo."""
        self._send(self._write_all(dxl.ADDR_TORQUE_ENABLE, 1, dict.fromkeys(self.ids, 1)))


class MockServoBus:
    """In-memory bus: positions follow targets at a speed limit; no port.

    Args:
        ids: servo ids.
        initial: starting tick of every servo.
        max_step: largest move per cycle in ticks (0: jump to the target).
        fail_open: make :meth:`open` raise (for tests of configure errors).
    """

    def __init__(self, ids: Sequence[int], initial: Mapping[int, int] | int = 2048,
                 max_step: int = 0, fail_open: bool = False) -> None:
        self.ids = tuple(ids)
        start = initial if isinstance(initial, Mapping) else dict.fromkeys(self.ids, initial)
        self.positions: dict[int, int] = {i: int(start[i]) for i in self.ids}
        self.goals: dict[int, int] = dict(self.positions)
        self.max_step = max_step
        self.fail_open = fail_open
        self.on_miss: Callable[[int], None] | None = None  # every servo answers
        self.released = False
        self.is_open = False
        self.log: list[dict[int, int]] = []

    def open(self) -> None:
        """Open (fails when ``fail_open``)."""
        if self.fail_open:
            msg = 'mock bus: open refused (fail_open)'
            raise TransportError(msg)
        self.is_open = True

    def close(self) -> None:
        """Close."""
        self.is_open = False

    def ping(self) -> list[int]:
        """All ids answer."""
        return list(self.ids)

    def cycle_wire_time(self) -> float:
        """No wire."""
        return 0.0

    def cycle(self, targets: Mapping[int, int] | None) -> CycleResult:
        """Apply targets, move, report every position."""
        if not self.is_open:
            msg = 'mock bus is closed'
            raise TransportError(msg)
        written = []
        if targets:
            self.log.append(dict(targets))
            for i, tick in targets.items():
                if i in self.goals:
                    self.goals[i] = int(tick)
                    written.append(i)
            self.released = False
        if not self.released:
            for i in self.ids:
                delta = self.goals[i] - self.positions[i]
                if self.max_step:
                    delta = max(-self.max_step, min(self.max_step, delta))
                self.positions[i] += delta
        return CycleResult(positions=dict(self.positions), written=written)

    def release(self) -> None:
        """Servos go slack: they stop following goals until the next target."""
        self.released = True

    def enable(self) -> None:
        """Torque on."""
        self.released = False
