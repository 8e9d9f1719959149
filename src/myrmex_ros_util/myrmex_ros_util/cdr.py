"""rclpy's ``serialize_message`` cut to the bytes Fast-CDR actually wrote.

``rclpy.serialization.serialize_message`` (``rmw_serialize`` of rmw_fastrtps) sizes the
message with the type support's *estimate* and reports that estimate as the message's
length. The estimate aligns the elements of every sequence, empty or not, while Fast-CDR
(``Cdr::serialize_array``) writes no alignment for an empty sequence, as the CDR rule says
(XCDR1: a sequence is its uint32 length, then its elements, each aligned to its own size;
with no element, nothing is aligned). So a message with empty float64 sequences after an
offset of 4 mod 8, such as a JointState with only efforts, comes out with up to 4 stray
bytes per empty sequence after its end (uninitialised memory). rclpy and Fast DDS ignore
them; strict readers (``rosbags``) reject the message (``CDR message size mismatch``).

:func:`cdr_size` walks the message as CDR lays it out (alignment counted from the end of
the 4-byte encapsulation header) and :func:`serialize` returns exactly those bytes.
"""

from __future__ import annotations

from typing import Any

__all__ = ['cdr_size', 'serialize']

_ENCAPSULATION = 4
_SIZES = {
    'boolean': 1, 'octet': 1, 'char': 1, 'uint8': 1, 'int8': 1,
    'int16': 2, 'uint16': 2, 'wchar': 2,
    'int32': 4, 'uint32': 4, 'float': 4,
    'int64': 8, 'uint64': 8, 'double': 8,
}


def _align(offset: int, size: int) -> int:
    return offset + (-offset) % size


def _basic_size(type_: Any) -> int:
    try:
        return _SIZES[type_.typename]
    except KeyError:
        msg = f'cdr_size: no CDR size for {type_.typename!r}'
        raise ValueError(msg) from None


def _value(offset: int, type_: Any, value: Any) -> int:
    from rosidl_parser.definition import (
        AbstractNestedType,
        AbstractSequence,
        AbstractString,
        AbstractWString,
        BasicType,
        NamespacedType,
    )

    if isinstance(type_, BasicType):
        size = _basic_size(type_)
        return _align(offset, size) + size
    if isinstance(type_, AbstractWString):
        msg = 'cdr_size: wide strings are not supported'
        raise ValueError(msg)
    if isinstance(type_, AbstractString):
        return _align(offset, 4) + 4 + len(value.encode()) + 1
    if isinstance(type_, NamespacedType):
        return _message(offset, value)
    if isinstance(type_, AbstractNestedType):
        if isinstance(type_, AbstractSequence):
            offset = _align(offset, 4) + 4
        count = len(value)
        element = type_.value_type
        if isinstance(element, BasicType):
            if count == 0:
                return offset
            size = _basic_size(element)
            return _align(offset, size) + size * count
        for item in value:
            offset = _value(offset, element, item)
        return offset
    msg = f'cdr_size: unsupported field type {type_!r}'
    raise ValueError(msg)


def _message(offset: int, msg: Any) -> int:
    for name, type_ in zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES, strict=True):
        offset = _value(offset, type_, getattr(msg, name))
    return offset


def cdr_size(msg: Any) -> int:
    """Length in bytes of ``msg`` in little-endian XCDR1, the encapsulation header included."""
    return _ENCAPSULATION + _message(0, msg)


def serialize(msg: Any) -> bytes:
    """``rclpy.serialization.serialize_message(msg)`` without the estimate's stray tail."""
    from rclpy.serialization import serialize_message

    data = serialize_message(msg)
    size = cdr_size(msg)
    if size > len(data):
        msg_ = (f'{type(msg).__name__}: CDR size {size} B exceeds the {len(data)} B '
                'rclpy serialized')
        raise ValueError(msg_)
    return bytes(data[:size])
