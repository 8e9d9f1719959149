"""Messages serialized once, then republished with only their stamp and numbers rewritten.

rclpy converts a Python message field by field before serializing it. For the sim's
outputs, published a few times per millisecond of wall time between physics steps, that
conversion costs about twice the DDS write itself (about 27 of 40 µs CPU per message, cold
caches, measured with ``bench/bench_sim.py``). The sim's messages keep their layout from one
publication to the next (same names, frames, covariances and array lengths), so the CDR
bytes are produced once by rclpy's own serializer (cut to the length Fast-CDR wrote:
:mod:`myrmex_ros_util.cdr`), and each publication only overwrites ``header.stamp`` and the
float64 fields in place.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import struct
from typing import Any

from myrmex_ros_util.cdr import serialize

__all__ = ['SerializedMessage']

_CDR_LE = b'\x00\x01'
_STAMP = struct.Struct('<iI')
_STAMP_OFFSET = 4  # after the encapsulation header; every message here starts with a stamp


def _sentinel(k: int) -> float:
    """A float64 that cannot occur in the sim's messages; distinct for each ``k``."""
    return 1.0e300 * (1.0 + k / 4096.0)


class SerializedMessage:
    """CDR bytes of one message whose stamp and float64 blocks are rewritten per publication.

    Args:
        msg: the message with every constant field set (names, frame ids, covariances,
            array lengths); it is modified (the variable fields hold sentinels afterwards).
        blocks: for each run of float64 values that changes between publications, its
            length and a function that stores a sequence of that many floats into ``msg``
            (as the message's own fields would be assigned).

    Raises:
        ValueError: the serialized layout is not little-endian CDR, or a block cannot be
            located in it.
    """

    def __init__(self, msg: Any,
                 blocks: Sequence[tuple[int, Callable[[Any, Sequence[float]], None]]]) -> None:
        first = 0
        for count, store in blocks:
            store(msg, [_sentinel(first + i) for i in range(count)])
            first += count
        data = serialize(msg)
        if data[:2] != _CDR_LE:
            msg_ = f'{type(msg).__name__}: serialized as {data[:2]!r}, not little-endian CDR'
            raise ValueError(msg_)
        self._buffer = bytearray(data)
        self._blocks: list[tuple[struct.Struct, int]] = []
        first = 0
        for count, _ in blocks:
            offset = data.find(struct.pack('<d', _sentinel(first)))
            packer = struct.Struct(f'<{count}d')
            expected = packer.pack(*(_sentinel(first + i) for i in range(count)))
            if offset < 0 or data[offset:offset + packer.size] != expected \
                    or data.count(expected[:8]) != 1:
                msg_ = f'{type(msg).__name__}: float64 block {len(self._blocks)} not found'
                raise ValueError(msg_)
            self._blocks.append((packer, offset))
            first += count

    def bytes(self, sec: int, nanosec: int, *values: Sequence[float]) -> bytes:
        """The message stamped ``sec`` s + ``nanosec`` ns with the blocks set to ``values``.

        Args:
            sec: ``header.stamp.sec``.
            nanosec: ``header.stamp.nanosec``.
            values: one sequence of floats per block, in the constructor's order and lengths.
        """
        buffer = self._buffer
        _STAMP.pack_into(buffer, _STAMP_OFFSET, sec, nanosec)
        for (packer, offset), block in zip(self._blocks, values, strict=True):
            packer.pack_into(buffer, offset, *block)
        return bytes(buffer)
