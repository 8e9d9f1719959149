"""Message definitions and RIHS01 type hashes, read from the installed message packages.

rosbag2 stores, per type, the ``ros2msg`` schema: the type's ``.msg`` text followed by the text
of every type it depends on, each after a separator line and ``MSG: <pkg>/<Type>`` (depth
first, dependencies of one file in sorted order, each type once). The type hash is the
``RIHS01_...`` string that rosidl computed at build time and shipped in
``share/<pkg>/msg/<Type>.json``; we read it, never recompute it.

Share folders are searched in ``AMENT_PREFIX_PATH`` and then in ``sys.prefix`` (the
virtualenv, where the PyPI wheels install ``share/``). No ROS package is imported.
"""

from __future__ import annotations

from functools import lru_cache
import json
import os
from pathlib import Path
import re
import sys

from myrmex_ros_util.schemas import SchemaNotFoundError, ros2msg_schema

from .errors import TypeNotFoundError

__all__ = ['full_definition', 'message_class', 'split_type_name', 'type_hash']

_TYPE_RE = re.compile(r'^([a-zA-Z][a-zA-Z0-9_]*)/(?:(msg|srv)/)?([a-zA-Z][a-zA-Z0-9_]*)$')


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """Split ``pkg/msg/Type`` or ``pkg/Type`` into ``(pkg, 'msg', Type)``.

    Raises:
        TypeNotFoundError: the name is not a ROS 2 interface name.
    """
    match = _TYPE_RE.match(type_name)
    if match is None:
        msg = f'{type_name!r} is not a message type name (expected pkg/msg/Type)'
        raise TypeNotFoundError(msg)
    return match.group(1), match.group(2) or 'msg', match.group(3)


def _prefixes() -> list[Path]:
    prefixes = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(Path(sys.prefix))
    return prefixes


def _interface_file(type_name: str, suffix: str) -> Path:
    pkg, sub, name = split_type_name(type_name)
    for prefix in _prefixes():
        path = prefix / 'share' / pkg / sub / f'{name}{suffix}'
        if path.is_file():
            return path
    searched = ', '.join(str(p / 'share') for p in _prefixes())
    msg = f'no {name}{suffix} for {type_name} under {searched}'
    raise TypeNotFoundError(msg)


def full_definition(type_name: str) -> str:
    """The concatenated ``ros2msg`` definition of ``type_name`` as rosbag2 writes it.

    Args:
        type_name: e.g. ``sensor_msgs/msg/JointState``.

    Raises:
        TypeNotFoundError: a ``.msg`` file of the type or a dependency is not installed.
    """
    try:
        return ros2msg_schema(type_name)
    except SchemaNotFoundError as exc:
        raise TypeNotFoundError(str(exc)) from None


@lru_cache(maxsize=256)
def type_hash(type_name: str) -> str:
    """The ``RIHS01_<sha256>`` hash of ``type_name`` from its installed type description.

    Raises:
        TypeNotFoundError: no ``.json`` type description, or it lacks the type's hash.
    """
    pkg, sub, name = split_type_name(type_name)
    full = f'{pkg}/{sub}/{name}'
    path = _interface_file(full, '.json')
    data = json.loads(path.read_text(encoding='utf-8'))
    for entry in data.get('type_hashes', []):
        if entry.get('type_name') == full:
            return str(entry['hash_string'])
    msg = f'{path} has no type hash for {full}'
    raise TypeNotFoundError(msg)


def message_class(type_name: str) -> type:
    """The generated Python class of ``pkg/msg/Type`` (imports the message package).

    Raises:
        TypeNotFoundError: the message package or type is not installed.
    """
    import importlib

    pkg, sub, name = split_type_name(type_name)
    try:
        module = importlib.import_module(f'{pkg}.{sub}')
        cls = getattr(module, name)
    except (ImportError, AttributeError):
        msg = f'message type {type_name} is not installed (no Python module {pkg}.{sub}.{name})'
        raise TypeNotFoundError(msg) from None
    return cls  # type: ignore[no-any-return]
