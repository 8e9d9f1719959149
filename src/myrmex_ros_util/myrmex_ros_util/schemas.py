"""``ros2msg`` schemas of installed message types, for tools that forward raw CDR messages.

A ``ros2msg`` schema is the type's ``.msg`` text followed by the text of every type it
depends on, each after a line of 80 ``=`` and ``MSG: <pkg>/<Type>`` (depth first, the
dependencies of one file in sorted order, each type once): what rosbag2 stores in an MCAP
file and what Foxglove decodes CDR with. The ``.msg`` files are read from ``share/`` in
``AMENT_PREFIX_PATH`` and then in ``sys.prefix`` (where the PyPI wheels put theirs); no ROS
package is imported. The bag writer (``myrmex_bag.typesupport.full_definition``) and the
Foxglove server both take their schemas from here.
"""

from __future__ import annotations

from functools import lru_cache
import os
from pathlib import Path
import re
import sys

__all__ = ['SchemaNotFoundError', 'ros2msg_schema']

_TYPE_RE = re.compile(r'^([a-zA-Z][a-zA-Z0-9_]*)/(?:msg/)?([a-zA-Z][a-zA-Z0-9_]*)$')
_FIELD_TYPE_RE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'})
_SEPARATOR = '=' * 80 + '\n'


class SchemaNotFoundError(LookupError):
    """A message type, or a type it depends on, has no ``.msg`` file on this machine."""


def _msg_file(package: str, name: str) -> Path:
    prefixes = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(Path(sys.prefix))
    for prefix in prefixes:
        path = prefix / 'share' / package / 'msg' / f'{name}.msg'
        if path.is_file():
            return path
    msg = f'no {package}/msg/{name}.msg under {", ".join(str(p / "share") for p in prefixes)}'
    raise SchemaNotFoundError(msg)


@lru_cache(maxsize=256)
def ros2msg_schema(type_name: str) -> str:
    """The concatenated ``ros2msg`` definition of ``type_name`` (``pkg/msg/Type``).

    Raises:
        SchemaNotFoundError: not a message type name, or a ``.msg`` file is missing.
    """
    seen: set[str] = set()

    def text_of(name: str, depth: int) -> str:
        match = _TYPE_RE.match(name)
        if match is None or depth <= 0:
            msg = f'{name!r} is not a message type name, or nests too deep'
            raise SchemaNotFoundError(msg)
        package = match.group(1)
        text = _msg_file(package, match.group(2)).read_text(encoding='utf-8')
        out = text
        deps = set()
        for field in _FIELD_TYPE_RE.finditer(text):
            field_type = field.group(1)
            if field_type not in _PRIMITIVES:
                deps.add(field_type if '/' in field_type else f'{package}/{field_type}')
        for dep in sorted(deps):
            if dep not in seen:
                seen.add(dep)
                out += '\n' + _SEPARATOR + f'MSG: {dep}\n' + text_of(dep, depth - 1)
        return out

    return text_of(type_name, 50)
