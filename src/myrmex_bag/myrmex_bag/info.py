"""``info``: a bag summary in the layout ``ros2 bag info`` prints (Jazzy)."""

from __future__ import annotations

import os
from pathlib import Path
import time

from .metadata import BagMetadata
from .reader import BagReader
from .repair import rebuild_metadata

__all__ = ['bag_metadata', 'format_info']

_INDENT = ' ' * 19


def format_size(size: int) -> str:
    """Bytes as ``ros2 bag info`` prints them (``B``, ``KiB``, ``MiB``, ...)."""
    units = ['B', 'KiB', 'MiB', 'GiB', 'TiB']
    value = float(size)
    index = 0
    while value >= 1024.0 and index < len(units) - 1:
        value /= 1024.0
        index += 1
    return f'{int(value)} B' if index == 0 else f'{value:.1f} {units[index]}'


def format_time_point(ns: int) -> str:
    """``Mon dd yyyy hh:mm:ss.mmm (sec.mmm)`` in local time, as rosbag2 prints it."""
    sec, rem = divmod(int(ns), 1_000_000_000)
    ms = rem // 1_000_000
    stamp = time.strftime('%b %e %Y %H:%M:%S', time.localtime(sec))
    return f'{stamp}.{ms:03d} ({sec}.{ms:03d})'


def bag_metadata(bag_dir: str | os.PathLike[str]) -> BagMetadata:
    """The bag's metadata: ``metadata.yaml`` of a closed bag, else computed from its files.

    A bag whose recorder died has a stale ``metadata.yaml``; counts then come from a scan
    of the complete records of its files.
    """
    reader = BagReader(bag_dir)
    if reader.metadata is not None and reader.complete():
        return reader.metadata
    if reader.complete():
        return rebuild_metadata(reader.bag_dir, reader.metadata)
    topics = reader.topics
    counts = dict.fromkeys(topics, 0)
    first: int | None = None
    last = 0
    for message in reader.messages():
        counts[message.topic] = counts.get(message.topic, 0) + 1
        first = message.log_time_ns if first is None else min(first, message.log_time_ns)
        last = max(last, message.log_time_ns)
    meta = BagMetadata(topics=list(topics.values()),
                       files=list(reader.metadata.files) if reader.metadata else [])
    for topic in meta.topics:
        topic.message_count = counts.get(topic.name, 0)
    meta.message_count = sum(counts.values())
    meta.starting_time_ns = first or 0
    meta.duration_ns = (last - first) if first is not None else 0
    if not meta.files:
        from .metadata import FileInfo
        meta.files = [FileInfo(path=p.name) for p in reader.files]
    return meta


def format_info(bag_dir: str | os.PathLike[str]) -> str:
    """The text ``ros2 bag info <bag_dir>`` prints for an MCAP bag."""
    meta = bag_metadata(bag_dir)
    path = Path(bag_dir)
    if path.is_file():
        path = path.parent
    size = sum(p.stat().st_size for p in path.iterdir() if p.is_file()
               and (p.suffix == '.mcap' or p.name == 'metadata.yaml'))
    lines = ['']
    files = [f.path for f in meta.files] or ['']
    lines.append('Files:             ' + files[0])
    lines.extend(_INDENT + f for f in files[1:])
    lines.append('Bag size:          ' + format_size(size))
    lines.append('Storage id:        ' + meta.storage_identifier)
    lines.append('ROS Distro:        ' + (meta.ros_distro or 'unknown'))
    lines.append(f'Duration:          {meta.duration_ns / 1e9:.3f}s')
    lines.append('Start:             ' + format_time_point(meta.starting_time_ns))
    lines.append('End:               '
                 + format_time_point(meta.starting_time_ns + meta.duration_ns))
    lines.append(f'Messages:          {meta.message_count}')
    topic_lines = [f'Topic: {t.name} | Type: {t.type} | Count: {t.message_count} | '
                   f'Serialization Format: {t.serialization_format}' for t in meta.topics]
    if topic_lines:
        lines.append('Topic information: ' + topic_lines[0])
        lines.extend(_INDENT + t for t in topic_lines[1:])
    else:
        lines.append('Topic information: ')
    lines.append('Service:           0')
    lines.append('Service information: ')
    return '\n'.join(lines) + '\n'
