"""Hitec HMI serial protocol (HSR-5990TG and siblings): pure frame codec.

Line: 19200 baud, 8 data bits, no parity, 2 stop bits, one signal wire shared by the host
and every servo (wired-OR, open collector). Each transaction is one 7-byte frame::

    byte  0     1    2    3    4    5         6
          0x80  CMD  P1   P2   CHK  reply hi  reply lo

The host sends bytes 0-4 and then two ``0x00`` bytes that keep the line passive; the
addressed servo pulls its two-byte reply into those slots. Because the wire is shared, the
host reads back all seven bytes: its own five (the echo) and the servo's two.
``CHK = (-(0x80 + CMD + P1 + P2)) & 0xFF`` so the five request bytes sum to 0 mod 256.

Positions are in HMI units, the same numbers as PWM pulse widths in microseconds:
600..2400, 1500 neutral, about 10 units per degree. Units exist only in ``myrmex_hw``;
:mod:`myrmex_hw.calibration` converts them to joint radians.

Assumptions where the public record is thin (see the package README):

* the reply of a set-position frame (CMD = servo id) carries the servo's present position,
  so one frame per servo per cycle both writes and reads (the paper's 72 ms for 18 servos
  is exactly 18 such frames back to back). If real firmware does not, use
  :data:`ReadMode.SEPARATE`, which reads with 0xE9 and costs a second frame per servo
  (144.4 ms per cycle);
* a reply of ``00 00`` means nobody pulled the line: the servo did not answer.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum

from myrmex_hw.errors import EchoMismatchError, HmiProtocolError

__all__ = [
    'BITS_PER_BYTE',
    'CMD_GO_STOP',
    'CMD_READ_POSITION_ANY',
    'CMD_READ_VERSION',
    'CMD_RELEASE',
    'CMD_SET_ALL',
    'CMD_SET_SPEED_READ',
    'FRAME_LEN',
    'HEADER',
    'MAX_SERVO_ID',
    'NO_REPLY',
    'REQUEST_LEN',
    'HmiFrame',
    'ReadMode',
    'checksum',
    'decode_frame',
    'encode',
    'go_stop',
    'read_position_any',
    'read_version',
    'release',
    'reply_of',
    'set_position',
    'set_speed_read_position',
]

HEADER = 0x80
FRAME_LEN = 7
REQUEST_LEN = 5
BITS_PER_BYTE = 11  # 8N2: start + 8 data + 2 stop
MAX_SERVO_ID = 0x7F
NO_REPLY = 0x0000

CMD_SET_SPEED_READ = 0xE9
CMD_READ_POSITION_ANY = 0xE5
CMD_SET_ALL = 0xE6
CMD_READ_VERSION = 0xE7
CMD_GO_STOP = 0xEB
CMD_RELEASE = 0xEF


class ReadMode(enum.Enum):
    """How a bus cycle reads positions back."""

    SET_POSITION_REPLY = 'set_position_reply'
    """One frame per servo: set position, present position in the reply slots."""
    SEPARATE = 'separate'
    """Set position, then a 0xE9 set-speed-and-read frame: two frames per servo."""


@dataclass(frozen=True)
class HmiFrame:
    """A decoded 7-byte HMI frame.

    Attributes:
        cmd: command byte (0x00..0x7F is a set-position to that servo id).
        p1: first parameter byte.
        p2: second parameter byte.
        reply: big-endian word in the two reply slots (0 when nobody answered).
    """

    cmd: int
    p1: int
    p2: int
    reply: int

    @property
    def request(self) -> bytes:
        """The five bytes the host sends (header to checksum)."""
        return encode(self.cmd, self.p1, self.p2)[:REQUEST_LEN]


def checksum(cmd: int, p1: int, p2: int) -> int:
    """Checksum byte of a request: ``(-(0x80 + cmd + p1 + p2)) & 0xFF``."""
    return (-(HEADER + cmd + p1 + p2)) & 0xFF


def _byte(name: str, value: int) -> int:
    if not 0 <= value <= 0xFF:
        msg = f'HMI {name} must be a byte 0..255, got {value}'
        raise HmiProtocolError(msg)
    return value


def encode(cmd: int, p1: int = 0, p2: int = 0) -> bytes:
    """Full 7-byte frame the host transmits: request plus two ``0x00`` reply slots."""
    cmd, p1, p2 = _byte('command', cmd), _byte('P1', p1), _byte('P2', p2)
    return bytes((HEADER, cmd, p1, p2, checksum(cmd, p1, p2), 0x00, 0x00))


def _servo_id(servo_id: int) -> int:
    if not 0 <= servo_id <= MAX_SERVO_ID:
        msg = f'HMI servo id must be 0..{MAX_SERVO_ID}, got {servo_id}'
        raise HmiProtocolError(msg)
    return servo_id


def set_position(servo_id: int, position: int) -> bytes:
    """Frame moving ``servo_id`` to ``position`` (HMI units, 0..65535 on the wire)."""
    if not 0 <= position <= 0xFFFF:
        msg = f'HMI position of servo {servo_id} must be 0..65535, got {position}'
        raise HmiProtocolError(msg)
    return encode(_servo_id(servo_id), position >> 8, position & 0xFF)


def set_speed_read_position(servo_id: int, speed: int) -> bytes:
    """Frame 0xE9: set the speed of ``servo_id`` (0..255, 100 = full) and read its position."""
    return encode(CMD_SET_SPEED_READ, _servo_id(servo_id), _byte('speed', speed))


def read_position_any() -> bytes:
    """Frame 0xE5: read the position of whichever servo is on the bus (one servo only)."""
    return encode(CMD_READ_POSITION_ANY, 0, 0)


def read_version() -> bytes:
    """Frame 0xE7: firmware version (reply hi) and id (reply lo); one servo on the bus only."""
    return encode(CMD_READ_VERSION, 0, 0)


def go_stop(go: bool) -> bytes:
    """Frame 0xEB: ``go=False`` holds every servo where it is, ``go=True`` resumes."""
    return encode(CMD_GO_STOP, 0, 1 if go else 0)


def release(servo_id: int) -> bytes:
    """Frame 0xEF: release (motor off, slack). Addressed by P1 = servo id (assumed)."""
    return encode(CMD_RELEASE, _servo_id(servo_id), 0)


def decode_frame(frame: bytes) -> HmiFrame:
    """Decode exactly 7 bytes read from the wire.

    Raises:
        HmiProtocolError: wrong length, header or checksum.
    """
    if len(frame) != FRAME_LEN:
        msg = f'HMI frame must be {FRAME_LEN} bytes, got {len(frame)}'
        raise HmiProtocolError(msg)
    if frame[0] != HEADER:
        msg = f'HMI frame header must be 0x80, got 0x{frame[0]:02X}'
        raise HmiProtocolError(msg)
    cmd, p1, p2, chk = frame[1], frame[2], frame[3], frame[4]
    if checksum(cmd, p1, p2) != chk:
        msg = (f'HMI checksum mismatch: got 0x{chk:02X}, '
               f'expected 0x{checksum(cmd, p1, p2):02X}')
        raise HmiProtocolError(msg)
    return HmiFrame(cmd, p1, p2, (frame[5] << 8) | frame[6])


def reply_of(sent: bytes, received: bytes) -> int:
    """Reply word of one transaction, checking the single-wire echo.

    Args:
        sent: the 7 bytes the host transmitted.
        received: the 7 bytes it read back.

    Returns:
        The big-endian reply word; :data:`NO_REPLY` (0) when no servo pulled the line.

    Raises:
        EchoMismatchError: the echoed request differs from what was sent (line noise,
            collision, or a framing slip).
        HmiProtocolError: wrong length.
    """
    if len(sent) != FRAME_LEN or len(received) != FRAME_LEN:
        msg = (f'HMI transaction needs {FRAME_LEN} bytes each way, '
               f'got {len(sent)} sent and {len(received)} received')
        raise HmiProtocolError(msg)
    if received[:REQUEST_LEN] != sent[:REQUEST_LEN]:
        msg = (f'HMI echo mismatch: sent {sent[:REQUEST_LEN].hex(" ")}, '
               f'read back {received[:REQUEST_LEN].hex(" ")}')
        raise EchoMismatchError(msg)
    return (received[5] << 8) | received[6]
