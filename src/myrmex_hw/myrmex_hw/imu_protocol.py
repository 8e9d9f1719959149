"""Framed binary protocol of the ATmega328 IMU board (ADXL345 + ITG-3200 + HMC5883L).

The paper's board samples all nine axes at 100 Hz and streams them to the host. Its wire
format is not published, so Myrmex defines this one (firmware sketch in the README).

Line: 115200 baud 8N1, board to host only. One 27-byte frame per 10 ms sample
(2.34 ms on the wire, 23 % of the line)::

    off size field
     0   2   sync          0xA5 0x5A
     2   1   version       0x01
     3   1   seq           uint8, +1 per frame, wraps
     4   2   t_ms          uint16 LE, board millis() mod 65536
     6   6   accel x,y,z   int16 LE, ADXL345 full resolution (3.9 mg/LSB nominal)
    12   6   gyro  x,y,z   int16 LE, ITG-3200 (14.375 LSB per deg/s nominal)
    18   6   mag   x,y,z   int16 LE, HMC5883L at gain 1090 LSB/G (-4096 = overflow)
    24   1   flags         bit0 mag sample is new, bit1 mag overflow,
                           bit2 accel read failed, bit3 gyro read failed
    25   2   crc           CRC-16/XMODEM (poly 0x1021, init 0) of bytes 2..24, LE

CRC-16/XMODEM is what avr-libc's ``_crc_xmodem_update`` computes, so the firmware needs
no table. Axes are the sensor axes; :mod:`myrmex_hw.imu_calibration` maps them to
``imu_link`` and converts counts to SI units.
"""

from __future__ import annotations

from dataclasses import dataclass
import struct

from myrmex_hw.errors import ImuProtocolError

__all__ = [
    'ACCEL_MAX_COUNTS',
    'BAUD',
    'FLAG_ACCEL_FAIL',
    'FLAG_GYRO_FAIL',
    'FLAG_MAG_NEW',
    'FLAG_MAG_OVERFLOW',
    'FRAME_LEN',
    'GYRO_MAX_COUNTS',
    'MAG_MAX_COUNTS',
    'SYNC',
    'VERSION',
    'FrameReader',
    'ImuSample',
    'crc16_xmodem',
    'decode_frame',
    'encode_frame',
    'sample_faults',
]

SYNC = b'\xa5\x5a'
VERSION = 0x01
FRAME_LEN = 27
BAUD = 115200
FLAG_MAG_NEW = 0x01
FLAG_MAG_OVERFLOW = 0x02
FLAG_ACCEL_FAIL = 0x04
FLAG_GYRO_FAIL = 0x08

_BODY = struct.Struct('<BBH3h3h3hB')  # version .. flags: 23 bytes


@dataclass(frozen=True)
class ImuSample:
    """One decoded board sample, in raw sensor counts.

    Attributes:
        seq: frame sequence number 0..255.
        t_ms: board time in ms modulo 65536.
        accel: accelerometer counts (x, y, z).
        gyro: gyroscope counts (x, y, z).
        mag: magnetometer counts (x, y, z).
        flags: status bits (``FLAG_*``).
    """

    seq: int
    t_ms: int
    accel: tuple[int, int, int]
    gyro: tuple[int, int, int]
    mag: tuple[int, int, int]
    flags: int = FLAG_MAG_NEW

    @property
    def mag_new(self) -> bool:
        """The magnetometer triple is a new sample (HMC5883L runs at <= 75 Hz)."""
        return bool(self.flags & FLAG_MAG_NEW)


def crc16_xmodem(data: bytes, crc: int = 0) -> int:
    """CRC-16/XMODEM (poly 0x1021, init ``crc``, unreflected, no final XOR)."""
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
        crc &= 0xFFFF
    return crc


def _i16(name: str, values: tuple[int, int, int]) -> tuple[int, int, int]:
    for v in values:
        if not -32768 <= v <= 32767:
            msg = f'IMU {name} count {v} does not fit int16'
            raise ImuProtocolError(msg)
    return values


def encode_frame(sample: ImuSample) -> bytes:
    """Encode one sample as the board sends it."""
    if not 0 <= sample.seq <= 0xFF or not 0 <= sample.t_ms <= 0xFFFF:
        msg = f'IMU seq {sample.seq} or t_ms {sample.t_ms} out of range'
        raise ImuProtocolError(msg)
    if not 0 <= sample.flags <= 0xFF:
        msg = f'IMU flags {sample.flags} out of range'
        raise ImuProtocolError(msg)
    body = _BODY.pack(VERSION, sample.seq, sample.t_ms, *_i16('accel', sample.accel),
                      *_i16('gyro', sample.gyro), *_i16('mag', sample.mag), sample.flags)
    crc = crc16_xmodem(body)
    return SYNC + body + struct.pack('<H', crc)


def decode_frame(frame: bytes) -> ImuSample:
    """Decode exactly one 27-byte frame.

    Raises:
        ImuProtocolError: wrong length, sync, version or CRC.
    """
    if len(frame) != FRAME_LEN:
        msg = f'IMU frame must be {FRAME_LEN} bytes, got {len(frame)}'
        raise ImuProtocolError(msg)
    if frame[:2] != SYNC:
        msg = f'IMU frame sync must be A5 5A, got {bytes(frame[:2]).hex(" ")}'
        raise ImuProtocolError(msg)
    body = bytes(frame[2:25])
    got = frame[25] | (frame[26] << 8)
    crc = crc16_xmodem(body)
    if crc != got:
        msg = f'IMU frame CRC mismatch: got 0x{got:04X}, expected 0x{crc:04X}'
        raise ImuProtocolError(msg)
    version, seq, t_ms, ax, ay, az, gx, gy, gz, mx, my, mz, flags = _BODY.unpack(body)
    if version != VERSION:
        msg = f'IMU frame version {version} is not supported (expected {VERSION})'
        raise ImuProtocolError(msg)
    return ImuSample(seq, t_ms, (ax, ay, az), (gx, gy, gz), (mx, my, mz), flags)


class FrameReader:
    """Incremental stream parser: resynchronises on the sync word, never raises from feed.

    Attributes:
        crc_errors: frames dropped for a CRC, version or length error.
        bytes_skipped: bytes discarded while hunting for a sync word.
        seq_gaps: frames missing according to the sequence counter.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.crc_errors = 0
        self.bytes_skipped = 0
        self.seq_gaps = 0
        self.last_error = ''
        self._last_seq: int | None = None

    def reset(self) -> None:
        """Forget buffered bytes and the sequence history (after a reconnect)."""
        self._buf.clear()
        self._last_seq = None

    def feed(self, data: bytes) -> list[ImuSample]:
        """Append ``data``; return every valid sample now complete, in order."""
        buf = self._buf
        buf += data
        out: list[ImuSample] = []
        while True:
            start = buf.find(SYNC)
            if start < 0:
                keep = 1 if buf[-1:] == SYNC[:1] else 0
                self.bytes_skipped += len(buf) - keep
                del buf[:len(buf) - keep]
                break
            if start:
                self.bytes_skipped += start
                del buf[:start]
            if len(buf) < FRAME_LEN:
                break
            try:
                sample = decode_frame(bytes(buf[:FRAME_LEN]))
            except ImuProtocolError as exc:
                self.crc_errors += 1
                self.last_error = str(exc)
                del buf[:1]
                continue
            del buf[:FRAME_LEN]
            if self._last_seq is not None:
                self.seq_gaps += (sample.seq - self._last_seq - 1) % 256
            self._last_seq = sample.seq
            out.append(sample)
        return out


#: Largest magnitude of a genuine reading, counts. ADXL345 full resolution at +-16 g is 13 bits
#: (-4096..4095); the ITG-3200's +-2000 deg/s at 14.375 LSB/(deg/s) is +-28750, +6 % for its
#: sensitivity tolerance; HMC5883L outputs -2048..2047 (-4096 = overflow).
ACCEL_MAX_COUNTS = 4096
GYRO_MAX_COUNTS = 30500
MAG_MAX_COUNTS = 2048


def sample_faults(sample: ImuSample) -> tuple[str, bool]:
    """Why ``sample``'s accelerometer or gyro reading cannot be used ('' if it can), and
    whether its magnetometer triple can.

    A read-failed flag, or a count beyond the sensor's range (a railed or garbled reading),
    rejects that sensor.
    """
    reasons = []
    if sample.flags & FLAG_ACCEL_FAIL:
        reasons.append('accelerometer read failed (board flag)')
    elif max(abs(c) for c in sample.accel) > ACCEL_MAX_COUNTS:
        reasons.append(f'accelerometer {sample.accel} counts beyond +-{ACCEL_MAX_COUNTS}')
    if sample.flags & FLAG_GYRO_FAIL:
        reasons.append('gyro read failed (board flag)')
    elif max(abs(c) for c in sample.gyro) > GYRO_MAX_COUNTS:
        reasons.append(f'gyro {sample.gyro} counts beyond +-{GYRO_MAX_COUNTS}')
    mag_ok = sample.mag_new and not sample.flags & FLAG_MAG_OVERFLOW and all(
        -MAG_MAX_COUNTS <= c < MAG_MAX_COUNTS for c in sample.mag)
    return '; '.join(reasons), mag_ok
