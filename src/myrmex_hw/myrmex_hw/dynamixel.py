"""Dynamixel Protocol 2.0: pure packet codec (CRC-16, byte stuffing, instructions, status).

Packet layout (ROBOTIS e-manual, protocol 2.0)::

    FF FF FD 00 | ID | LEN_L LEN_H | INST | PARAM... | CRC_L CRC_H

``LEN`` counts INST, the (stuffed) parameters and the CRC. Status packets have
``INST = 0x55`` and the ERR byte as their first parameter. The CRC is CRC-16 with
polynomial 0x8005, init 0, no reflection (CRC-16/BUYPASS), over everything from the first
header byte to the last stuffed parameter, sent low byte first. Stuffing inserts ``FD``
after every ``FF FF FD`` in the INST..PARAM region.

Multi-byte fields are little-endian. Positions here are raw servo ticks; conversion to
radians happens in :mod:`myrmex_hw.calibration`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
import struct

from myrmex_hw.errors import DynamixelProtocolError

__all__ = [
    'ADDR_GOAL_POSITION',
    'ADDR_MODEL_NUMBER',
    'ADDR_PRESENT_POSITION',
    'ADDR_RETURN_DELAY',
    'ADDR_TORQUE_ENABLE',
    'BITS_PER_BYTE',
    'BROADCAST_ID',
    'ERROR_NAMES',
    'HEADER',
    'INST_FAST_SYNC_READ',
    'INST_PING',
    'INST_READ',
    'INST_STATUS',
    'INST_SYNC_READ',
    'INST_SYNC_WRITE',
    'INST_WRITE',
    'Packet',
    'PacketReader',
    'crc16',
    'decode_packet',
    'encode_packet',
    'fast_sync_read',
    'fast_sync_status',
    'parse_fast_sync_status',
    'ping',
    'read',
    'status',
    'stuff',
    'sync_read',
    'sync_write',
    'unstuff',
    'write',
]

HEADER = b'\xff\xff\xfd\x00'
BROADCAST_ID = 0xFE
MAX_ID = 252
BITS_PER_BYTE = 10  # 8N1

INST_PING = 0x01
INST_READ = 0x02
INST_WRITE = 0x03
INST_STATUS = 0x55
INST_SYNC_READ = 0x82
INST_SYNC_WRITE = 0x83
INST_FAST_SYNC_READ = 0x8A

# X-series control table (e.g. XM430, XL430).
ADDR_MODEL_NUMBER = 0
ADDR_RETURN_DELAY = 9
ADDR_TORQUE_ENABLE = 64
ADDR_GOAL_POSITION = 116
ADDR_PRESENT_POSITION = 132

ERROR_NAMES = {
    1: 'result fail',
    2: 'instruction error',
    3: 'CRC error',
    4: 'data range error',
    5: 'data length error',
    6: 'data limit error',
    7: 'access error',
}

_MIN_PACKET = 10  # header 4, id, len 2, inst, crc 2
_MAX_LEN = 0xFFFF


def _make_table() -> tuple[int, ...]:
    table = []
    for i in range(256):
        crc = i << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


_TABLE = _make_table()


_TABLE16: list[int] = []


def _table16() -> list[int]:
    # A 16-bit register shifts out completely after two bytes, so the CRC of the pair
    # (hi, lo) from state c is the CRC from state 0 of the word c ^ (hi << 8 | lo).
    if not _TABLE16:
        t8 = _TABLE
        _TABLE16.extend(((t8[hi] << 8) & 0xFFFF) ^ t8[(t8[hi] >> 8) ^ lo]
                        for hi in range(256) for lo in range(256))
    return _TABLE16


def crc16(data: bytes, crc: int = 0) -> int:
    """CRC-16/BUYPASS (poly 0x8005, init ``crc``, unreflected) of ``data``."""
    table = _table16()
    n = len(data)
    for word in struct.unpack_from(f'>{n // 2}H', data):
        crc = table[crc ^ word]
    if n % 2:
        crc = ((crc << 8) ^ _TABLE[((crc >> 8) ^ data[-1]) & 0xFF]) & 0xFFFF
    return crc


def stuff(region: bytes) -> bytes:
    """Insert ``FD`` after every ``FF FF FD`` of the INST..PARAM region."""
    if b'\xff\xff\xfd' not in region:
        return bytes(region)
    out = bytearray()
    for b in region:
        out.append(b)
        if b == 0xFD and len(out) >= 3 and out[-3] == 0xFF and out[-2] == 0xFF:
            # Only an original FF FF FD triggers: a stuffed FD is never preceded by FF FF.
            out.append(0xFD)
    return bytes(out)


def unstuff(region: bytes) -> bytes:
    """Remove the ``FD`` inserted by :func:`stuff` (``FF FF FD FD`` -> ``FF FF FD``).

    Raises:
        DynamixelProtocolError: an ``FF FF FD`` is not followed by the stuffing ``FD``.
    """
    if b'\xff\xff\xfd' not in region:
        return bytes(region)
    out = bytearray()
    i = 0
    n = len(region)
    while i < n:
        b = region[i]
        out.append(b)
        i += 1
        if b == 0xFD and len(out) >= 3 and out[-3] == 0xFF and out[-2] == 0xFF:
            if i >= n or region[i] != 0xFD:
                msg = f'Dynamixel stuffing violated at byte {i}: FF FF FD not followed by FD'
                raise DynamixelProtocolError(msg)
            i += 1
    return bytes(out)


@dataclass(frozen=True)
class Packet:
    """A decoded Protocol 2.0 packet (instruction or status).

    Attributes:
        servo_id: packet id (0xFE broadcast).
        instruction: instruction byte; :data:`INST_STATUS` for status packets.
        params: parameters after unstuffing (for a status packet, ERR is ``params[0]``).
    """

    servo_id: int
    instruction: int
    params: bytes = field(default=b'')

    @property
    def is_status(self) -> bool:
        """True for a status packet."""
        return self.instruction == INST_STATUS

    @property
    def error(self) -> int:
        """ERR byte of a status packet (bit 7 alert, bits 0-6 error number)."""
        return self.params[0] if self.is_status and self.params else 0

    @property
    def data(self) -> bytes:
        """Status payload after the ERR byte."""
        return self.params[1:] if self.is_status else self.params

    def error_text(self) -> str:
        """Human-readable ERR byte, e.g. ``'CRC error'`` or ``'alert'``."""
        parts = []
        num = self.error & 0x7F
        if num:
            parts.append(ERROR_NAMES.get(num, f'error {num}'))
        if self.error & 0x80:
            parts.append('alert (hardware error status set)')
        return ', '.join(parts) or 'no error'


def encode_packet(servo_id: int, instruction: int, params: bytes = b'') -> bytes:
    """Encode one packet, stuffing INST..PARAM and appending the CRC."""
    if not (0 <= servo_id <= MAX_ID or servo_id == BROADCAST_ID):
        msg = f'Dynamixel id must be 0..{MAX_ID} or 0xFE, got {servo_id}'
        raise DynamixelProtocolError(msg)
    body = stuff(bytes((instruction,)) + bytes(params))
    length = len(body) + 2
    if length > _MAX_LEN:
        msg = f'Dynamixel packet too long: LEN {length}'
        raise DynamixelProtocolError(msg)
    head = HEADER + bytes((servo_id, length & 0xFF, length >> 8))
    pkt = head + body
    crc = crc16(pkt)
    return pkt + bytes((crc & 0xFF, crc >> 8))


def _le(value: int, size: int) -> bytes:
    return int(value).to_bytes(size, 'little', signed=value < 0)


def ping(servo_id: int) -> bytes:
    """Ping instruction."""
    return encode_packet(servo_id, INST_PING)


def read(servo_id: int, address: int, length: int) -> bytes:
    """Read instruction: ``length`` bytes from ``address``."""
    return encode_packet(servo_id, INST_READ, _le(address, 2) + _le(length, 2))


def write(servo_id: int, address: int, data: bytes) -> bytes:
    """Write instruction: ``data`` at ``address``."""
    return encode_packet(servo_id, INST_WRITE, _le(address, 2) + bytes(data))


def sync_write(address: int, length: int, data: Mapping[int, bytes]) -> bytes:
    """Sync write (broadcast): ``data[id]`` (``length`` bytes each) at ``address``."""
    params = bytearray(_le(address, 2) + _le(length, 2))
    for servo_id, chunk in data.items():
        if len(chunk) != length:
            msg = f'sync write to servo {servo_id}: {len(chunk)} bytes, expected {length}'
            raise DynamixelProtocolError(msg)
        params.append(servo_id)
        params += chunk
    return encode_packet(BROADCAST_ID, INST_SYNC_WRITE, bytes(params))


def sync_read(address: int, length: int, ids: Iterable[int]) -> bytes:
    """Sync read (broadcast): each listed servo returns its own status packet, in order."""
    return encode_packet(BROADCAST_ID, INST_SYNC_READ,
                         _le(address, 2) + _le(length, 2) + bytes(ids))


def fast_sync_read(address: int, length: int, ids: Iterable[int]) -> bytes:
    """Fast sync read (broadcast): the servos answer with one combined status packet."""
    return encode_packet(BROADCAST_ID, INST_FAST_SYNC_READ,
                         _le(address, 2) + _le(length, 2) + bytes(ids))


def status(servo_id: int, error: int = 0, data: bytes = b'') -> bytes:
    """Status packet (as a servo sends it)."""
    return encode_packet(servo_id, INST_STATUS, bytes((error,)) + bytes(data))


def fast_sync_status(blocks: Sequence[tuple[int, int, bytes]]) -> bytes:
    """Combined fast-sync-read status packet from ``(id, error, data)`` blocks, in order.

    Layout: ``FF FF FD 00 FE LEN 55 | ERR ID DATA CRC | ... | ERR ID DATA CRC``; each
    block's CRC is the running CRC of the packet from its first byte (assumed; the last
    one is the packet CRC, which is the ROBOTIS definition). Stuffing is not applied
    inside this packet's blocks in this codec: callers keep ``FF FF FD`` out of the data
    (a position in ticks never contains it).
    """
    payload_len = sum(4 + len(d) for _, _, d in blocks) + 1
    length = payload_len
    pkt = bytearray(HEADER + bytes((BROADCAST_ID, length & 0xFF, length >> 8, INST_STATUS)))
    for servo_id, error, data in blocks:
        pkt += bytes((error, servo_id)) + bytes(data)
        crc = crc16(bytes(pkt))
        pkt += bytes((crc & 0xFF, crc >> 8))
    return bytes(pkt)


def parse_fast_sync_status(frame: bytes, length: int) -> dict[int, tuple[int, bytes]]:
    """Split a complete fast-sync-read status packet into ``{id: (error, data)}``.

    Every block CRC (running CRC, see :func:`fast_sync_status`) is checked.

    Raises:
        DynamixelProtocolError: bad header, length or CRC.
    """
    if len(frame) < 8 or frame[:4] != HEADER:
        msg = 'fast sync read: bad header'
        raise DynamixelProtocolError(msg)
    declared = frame[5] | (frame[6] << 8)
    if frame[4] != BROADCAST_ID or frame[7] != INST_STATUS:
        msg = 'fast sync read: not a broadcast status packet'
        raise DynamixelProtocolError(msg)
    if declared != len(frame) - 7:
        msg = f'fast sync read: LEN {declared} but {len(frame) - 7} bytes follow'
        raise DynamixelProtocolError(msg)
    block = length + 4
    if (len(frame) - 8) % block:
        msg = f'fast sync read: {len(frame) - 8} payload bytes is not a multiple of {block}'
        raise DynamixelProtocolError(msg)
    out: dict[int, tuple[int, bytes]] = {}
    pos = 8
    while pos < len(frame):
        end = pos + block
        crc = crc16(frame[:end - 2])
        got = frame[end - 2] | (frame[end - 1] << 8)
        if crc != got:
            msg = f'fast sync read: CRC mismatch in block at byte {pos} (servo {frame[pos + 1]})'
            raise DynamixelProtocolError(msg)
        out[frame[pos + 1]] = (frame[pos], bytes(frame[pos + 2:end - 2]))
        pos = end
    return out


def decode_packet(data: bytes) -> Packet:
    """Decode exactly one complete packet (no leading or trailing bytes).

    Raises:
        DynamixelProtocolError: bad header, length, CRC or stuffing.
    """
    data = bytes(data)
    if len(data) < _MIN_PACKET:
        msg = f'Dynamixel packet too short: {len(data)} bytes'
        raise DynamixelProtocolError(msg)
    if data[:4] != HEADER:
        msg = f'Dynamixel header must be FF FF FD 00, got {data[:4].hex(" ")}'
        raise DynamixelProtocolError(msg)
    length = data[5] | (data[6] << 8)
    if length < 3 or length + 7 != len(data):
        msg = f'Dynamixel LEN {length} does not match {len(data)} packet bytes'
        raise DynamixelProtocolError(msg)
    crc = crc16(data[:-2])
    got = data[-2] | (data[-1] << 8)
    if crc != got:
        msg = f'Dynamixel CRC mismatch: got 0x{got:04X}, expected 0x{crc:04X}'
        raise DynamixelProtocolError(msg)
    body = unstuff(data[7:-2])
    return Packet(data[4], body[0], bytes(body[1:]))


class PacketReader:
    """Incremental stream parser: feed bytes, get complete, CRC-checked packets.

    Garbage, truncated and corrupted packets are skipped by resynchronising on the next
    header; each skip increments :attr:`errors`, and :attr:`bad_ids` maps the id byte of
    every packet that failed its check (since :meth:`clear`) to the reason. ``feed`` never
    raises.
    """

    def __init__(self, max_len: int = 1024) -> None:
        self._buf = bytearray()
        self.max_len = max_len
        self.errors = 0
        self.last_error = ''
        self.bad_ids: dict[int, str] = {}

    def clear(self) -> None:
        """Drop buffered bytes (e.g. after a timeout) and the ids of failed packets."""
        self._buf.clear()
        self.bad_ids = {}

    @property
    def pending(self) -> int:
        """Number of buffered bytes not yet part of a packet."""
        return len(self._buf)

    def feed(self, data: bytes) -> list[Packet]:
        """Append ``data`` and return every packet now complete, in order."""
        self._buf += data
        out: list[Packet] = []
        buf = self._buf
        while True:
            start = buf.find(HEADER)
            if start < 0:
                # Keep a possible partial header at the end.
                keep = 0
                for k in (3, 2, 1):
                    if len(buf) >= k and bytes(buf[-k:]) == HEADER[:k]:
                        keep = k
                        break
                if len(buf) > keep:
                    self._skip(len(buf) - keep, 'bytes without a header')
                del buf[:len(buf) - keep]
                break
            if start:
                self._skip(start, 'bytes before a header')
                del buf[:start]
            if len(buf) < 7:
                break
            length = buf[5] | (buf[6] << 8)
            if length < 3 or length > self.max_len:
                self._skip(1, f'implausible LEN {length}')
                del buf[:1]
                continue
            total = length + 7
            if len(buf) < total:
                break
            try:
                out.append(decode_packet(bytes(buf[:total])))
            except DynamixelProtocolError as exc:
                # The id byte of a packet that failed its CRC says whose reply was corrupt
                # (if the id byte itself was hit, it names nobody we asked).
                self.bad_ids[buf[4]] = str(exc)
                self._skip(1, str(exc))
                del buf[:1]
                continue
            del buf[:total]
        return out

    def _skip(self, count: int, why: str) -> None:
        self.errors += 1
        self.last_error = f'{why} ({count} bytes dropped)'
