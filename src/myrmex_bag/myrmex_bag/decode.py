"""Decode recorded CDR bytes without rclpy, with the ``mcap_ros2`` decoder and our schemas.

Decoded messages are ``mcap_ros2`` dynamic objects (attribute access, ``__slots__`` lists
the fields in order). :func:`flatten` turns one into ``{'header.stamp.sec': 1, ...}``;
arrays become ``name[i]`` columns, and JointState-like ``name``/``position`` pairs stay
indexed (the joint names are columns of their own).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache
from typing import Any

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from myrmex_kinematics.quaternion import quat_to_euler

from .typesupport import full_definition

__all__ = ['decoder', 'flatten', 'quaternion_to_roll_pitch_yaw', 'stamp_ns']


@lru_cache(maxsize=128)
def decoder(type_name: str) -> Callable[[bytes], Any]:
    """A function decoding CDR bytes of ``type_name`` (``pkg/msg/Type``)."""
    schema = Schema(id=1, name=type_name, encoding='ros2msg',
                    data=full_definition(type_name).encode('utf-8'))
    decode = DecoderFactory().decoder_for('cdr', schema)
    assert decode is not None
    return decode  # type: ignore[no-any-return]


def flatten(message: Any, prefix: str = '') -> dict[str, Any]:
    """Scalar fields of a decoded message keyed by dotted path; arrays as ``path[i]``."""
    out: dict[str, Any] = {}
    slots = getattr(message, '__slots__', None)
    if slots is None:
        out[prefix or 'value'] = message
        return out
    for name in slots:
        value = getattr(message, name)
        key = f'{prefix}.{name}' if prefix else name
        if isinstance(value, list | tuple | bytes):
            for i, item in enumerate(value):
                out.update(flatten(item, f'{key}[{i}]'))
        elif hasattr(value, '__slots__'):
            out.update(flatten(value, key))
        else:
            out[key] = value
    return out


def stamp_ns(message: Any) -> int | None:
    """``header.stamp`` of a decoded message in ns, or ``None`` if it has no header."""
    header = getattr(message, 'header', None)
    if header is None:
        return None
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def quaternion_to_roll_pitch_yaw(x: float, y: float, z: float, w: float
                                 ) -> tuple[float, float, float]:
    """Roll (about x), pitch (about y), yaw (about z) in rad of a unit quaternion (ZYX)."""
    return quat_to_euler((x, y, z, w))
