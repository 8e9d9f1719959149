"""Serial transport behind ``serial.serial_for_url``: device paths, ptys and ``loop://``.

Every pyserial, termios or OS error becomes :class:`~myrmex_hw.errors.TransportError`
(pyserial lets ``termios.error`` through from the flush of a port that is going away), so
callers handle a lost port (USB adapter unplugged, emulator gone) in one place. The
transport never sleeps; reads wait at most the timeout given.
"""

from __future__ import annotations

import os
import select
import termios
import time

import serial

from myrmex_hw.errors import TransportError

__all__ = ['SerialTransport', 'wire_time']

#: What a port that vanishes under pyserial may raise.
_PORT_ERRORS = (serial.SerialException, OSError, TypeError, termios.error)


def wire_time(n_bytes: int, baudrate: int, bits_per_byte: int) -> float:
    """Seconds that ``n_bytes`` take on the line (start, data and stop bits)."""
    return n_bytes * bits_per_byte / baudrate


class SerialTransport:
    """A serial port opened by URL, with bounded reads.

    Args:
        url: device path (``/dev/ttyUSB0``, a pty path) or pyserial URL (``loop://``).
        baudrate: line rate in bit/s.
        stopbits: 1 or 2.
    """

    def __init__(self, url: str, baudrate: int, stopbits: int = 1) -> None:
        self.url = url
        self.baudrate = baudrate
        self.stopbits = stopbits
        self._port: serial.SerialBase | None = None
        self.bytes_written = 0
        self.bytes_read = 0

    @property
    def is_open(self) -> bool:
        """True while the port is open."""
        return self._port is not None

    def open(self) -> None:
        """Open the port (no-op if open).

        Raises:
            TransportError: the port does not exist or cannot be configured.
        """
        if self._port is not None:
            return
        stop = serial.STOPBITS_TWO if self.stopbits == 2 else serial.STOPBITS_ONE
        try:
            port = serial.serial_for_url(self.url, baudrate=self.baudrate, stopbits=stop,
                                         bytesize=serial.EIGHTBITS, parity=serial.PARITY_NONE,
                                         timeout=0, write_timeout=1.0, exclusive=None)
        except (*_PORT_ERRORS, ValueError) as exc:
            msg = f'cannot open serial port {self.url}: {exc}'
            raise TransportError(msg) from None
        self._port = port

    def close(self) -> None:
        """Close the port; never raises."""
        port, self._port = self._port, None
        if port is not None:
            try:
                port.close()
            except _PORT_ERRORS:
                pass  # the device is already gone; nothing left to release

    def _require(self) -> serial.SerialBase:
        if self._port is None:
            msg = f'serial port {self.url} is not open'
            raise TransportError(msg)
        return self._port

    def _lost(self, exc: BaseException) -> TransportError:
        self.close()
        return TransportError(f'serial port {self.url} lost: {exc}')

    def write(self, data: bytes) -> None:
        """Queue ``data`` for transmission.

        Raises:
            TransportError: the port is closed or lost.
        """
        port = self._require()
        try:
            port.write(data)
        except _PORT_ERRORS as exc:
            raise self._lost(exc) from None
        self.bytes_written += len(data)

    def discard_input(self) -> None:
        """Drop bytes received but not read (stale replies)."""
        port = self._require()
        try:
            port.reset_input_buffer()
        except _PORT_ERRORS as exc:
            raise self._lost(exc) from None

    def read(self, n: int, timeout: float) -> bytes:
        """Read up to ``n`` bytes, returning early once ``n`` have arrived.

        Bytes already received when the timeout expires are returned, however late the
        calling thread runs.

        Args:
            n: bytes wanted.
            timeout: seconds to wait at most.

        Returns:
            The bytes received, possibly fewer than ``n`` on timeout.

        Raises:
            TransportError: the port is closed or lost.
        """
        port = self._require()
        out = bytearray()
        deadline = time.monotonic() + timeout
        fd = getattr(port, 'fd', None)
        try:
            while len(out) < n:
                # Past the deadline the wait is a poll: bytes that arrived in time count even
                # when this thread ran late (a busy host must not turn them into a timeout).
                remaining = max(0.0, deadline - time.monotonic())
                if isinstance(fd, int):
                    # A device or pty: select + os.read, no termios round trip per call.
                    ready, _, _ = select.select([fd], [], [], remaining)
                    if not ready:
                        break
                    chunk = os.read(fd, n - len(out))
                    if not chunk:
                        msg = 'device reports readiness but returned no data'
                        raise serial.SerialException(msg)
                else:
                    port.timeout = remaining
                    chunk = port.read(n - len(out))
                    if not chunk:
                        break
                out += chunk
        except _PORT_ERRORS as exc:
            raise self._lost(exc) from None
        self.bytes_read += len(out)
        return bytes(out)

    def read_available(self, timeout: float, max_bytes: int = 4096) -> bytes:
        """Wait up to ``timeout`` for data; return what is buffered (empty on timeout).

        Raises:
            TransportError: the port is closed or lost.
        """
        port = self._require()
        fd = getattr(port, 'fd', None)
        try:
            if isinstance(fd, int):
                ready, _, _ = select.select([fd], [], [], timeout)
                if not ready:
                    return b''
                data = os.read(fd, max_bytes)
                if not data:
                    msg = 'device reports readiness but returned no data'
                    raise serial.SerialException(msg)
            else:
                port.timeout = timeout
                data = port.read(1)
                if data and port.in_waiting:
                    data += port.read(min(port.in_waiting, max_bytes - 1))
        except _PORT_ERRORS as exc:
            raise self._lost(exc) from None
        self.bytes_read += len(data)
        return bytes(data)
