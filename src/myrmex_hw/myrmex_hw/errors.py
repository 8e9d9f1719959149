"""Error hierarchy of myrmex_hw.

Every exception raised on purpose by this package derives from :class:`HwError`. Codec
errors derive from :class:`ProtocolError`, one subclass per wire protocol, so a parser fed
arbitrary bytes raises only its own class. Messages name the servo, joint, byte offset or
parameter at fault.
"""

from __future__ import annotations

__all__ = [
    'BusTimeoutError',
    'CalibrationError',
    'DynamixelProtocolError',
    'DynamixelStatusError',
    'EchoMismatchError',
    'HmiProtocolError',
    'HwError',
    'ImuProtocolError',
    'ProtocolError',
    'ServoPingError',
    'TransportError',
]


class HwError(Exception):
    """Base class of every error raised by myrmex_hw."""


class ProtocolError(HwError):
    """Bytes that do not form a valid frame of a wire protocol."""


class HmiProtocolError(ProtocolError):
    """Invalid Hitec HMI frame: header, checksum, length or field range."""


class EchoMismatchError(HmiProtocolError):
    """On the single-wire HMI bus, the host read back bytes that differ from those it sent."""


class DynamixelProtocolError(ProtocolError):
    """Invalid Dynamixel Protocol 2.0 packet: header, length, stuffing or CRC."""


class ImuProtocolError(ProtocolError):
    """Invalid IMU-board frame: sync, length, version or CRC."""


class DynamixelStatusError(HwError):
    """A Dynamixel status packet reported an error in its ERR byte."""

    def __init__(self, servo_id: int, error: int, message: str) -> None:
        super().__init__(message)
        self.servo_id = servo_id
        self.error = error


class BusTimeoutError(HwError):
    """One or more servos did not answer within the bus timeout."""

    def __init__(self, servo_ids: list[int], message: str) -> None:
        super().__init__(message)
        self.servo_ids = servo_ids


class ServoPingError(HwError):
    """At configure time, some servos did not answer a ping."""

    def __init__(self, servo_ids: list[int], message: str) -> None:
        super().__init__(message)
        self.servo_ids = servo_ids


class TransportError(HwError):
    """The serial port could not be opened, or was lost (adapter unplugged, pty closed)."""


class CalibrationError(HwError):
    """A calibration file is missing, malformed or inconsistent; the message names the entry."""
