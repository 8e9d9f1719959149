"""Repair a bag whose recorder died: complete every MCAP file and rewrite ``metadata.yaml``.

A file without summary is scanned up to its last complete record; its schemas, channels and
messages are copied, in their original order and with their original bytes and times, into
a new file with summary and footer, which then replaces the damaged one (kept as
``<name>.mcap.damaged`` unless ``keep_damaged`` is false). ``metadata.yaml`` is then rebuilt
from the files, like ``ros2 bag reindex``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import os
from pathlib import Path

from mcap.writer import CompressionType, Writer

from .errors import BagFormatError
from .metadata import BagMetadata, FileInfo, TopicInfo
from .qos import load_profiles
from .reader import _file_index, _has_summary, scan_file

__all__ = ['RepairReport', 'rebuild_metadata', 'repair_bag']


@dataclass
class RepairReport:
    """What :func:`repair_bag` did.

    Attributes:
        repaired: files that lacked a summary and were rewritten.
        recovered: messages kept per repaired file.
        notes: the scan's reason for stopping, per repaired file.
        metadata: the new metadata.
    """

    repaired: list[str] = field(default_factory=list)
    recovered: dict[str, int] = field(default_factory=dict)
    notes: dict[str, str] = field(default_factory=dict)
    metadata: BagMetadata | None = None


def _rewrite(path: Path, keep_damaged: bool) -> tuple[int, str]:
    scan = scan_file(path)
    tmp = path.with_name(path.name + '.repairing')
    with open(tmp, 'wb') as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile='ros2', library='myrmex_bag repair')
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}
        for sid, schema in sorted(scan.schemas.items()):
            schema_ids[sid] = writer.register_schema(schema.name, schema.encoding, schema.data)
        for cid, channel in sorted(scan.channels.items()):
            channel_ids[cid] = writer.register_channel(
                channel.topic, channel.message_encoding, schema_ids.get(channel.schema_id, 0),
                dict(channel.metadata))
        kept = 0
        for message in scan.messages:
            if message.channel_id not in channel_ids:
                continue
            writer.add_message(channel_ids[message.channel_id], message.log_time,
                               bytes(message.data), message.publish_time, message.sequence)
            kept += 1
        writer.finish()
        stream.flush()
        os.fsync(stream.fileno())
    if keep_damaged:
        os.replace(path, path.with_name(path.name + '.damaged'))
    os.replace(tmp, path)
    return kept, scan.error


def rebuild_metadata(bag_dir: str | os.PathLike[str],
                     previous: BagMetadata | None = None) -> BagMetadata:
    """Metadata computed from the ``.mcap`` files of ``bag_dir`` (all must be complete).

    Topic order, QoS and hashes come from the channels; ``custom_data`` from ``previous``.
    """
    from mcap.reader import make_reader

    path = Path(bag_dir)
    topics: dict[str, TopicInfo] = {}
    files: list[FileInfo] = []
    for mcap_path in sorted(path.glob('*.mcap'), key=_file_index):
        with open(mcap_path, 'rb') as stream:
            summary = make_reader(stream).get_summary()
        if summary is None or summary.statistics is None:
            msg = f'{mcap_path}: no summary; repair the file first'
            raise BagFormatError(msg)
        stats = summary.statistics
        for cid, channel in summary.channels.items():
            schema = summary.schemas.get(channel.schema_id)
            info = topics.setdefault(channel.topic, TopicInfo(
                name=channel.topic, type=schema.name if schema else '',
                serialization_format=channel.message_encoding,
                offered_qos_profiles=load_profiles(
                    channel.metadata.get('offered_qos_profiles', '')),
                type_description_hash=channel.metadata.get('topic_type_hash', '')))
            info.message_count += stats.channel_message_counts.get(cid, 0)
        count = stats.message_count
        files.append(FileInfo(
            path=mcap_path.name,
            starting_time_ns=stats.message_start_time if count else 0,
            duration_ns=(stats.message_end_time - stats.message_start_time) if count else 0,
            message_count=count))
    meta = BagMetadata(topics=list(topics.values()), files=files,
                       custom_data=previous.custom_data if previous else None)
    meta.message_count = sum(f.message_count for f in files)
    started = [f for f in files if f.message_count]
    if started:
        meta.starting_time_ns = min(f.starting_time_ns for f in started)
        meta.duration_ns = max(f.starting_time_ns + f.duration_ns
                               for f in started) - meta.starting_time_ns
    return meta


def repair_bag(bag_dir: str | os.PathLike[str], keep_damaged: bool = True) -> RepairReport:
    """Complete every unfinished file of ``bag_dir`` and rewrite its ``metadata.yaml``.

    Raises:
        BagFormatError: ``bag_dir`` holds no ``.mcap`` file.
    """
    path = Path(bag_dir)
    mcaps = sorted(path.glob('*.mcap'), key=_file_index)
    if not path.is_dir() or not mcaps:
        msg = f'{bag_dir}: no .mcap files to repair'
        raise BagFormatError(msg)
    previous = None
    try:
        previous = BagMetadata.read(path)
    except BagFormatError:
        previous = None
    report = RepairReport()
    for mcap_path in mcaps:
        if not _has_summary(mcap_path):
            kept, note = _rewrite(mcap_path, keep_damaged)
            report.repaired.append(mcap_path.name)
            report.recovered[mcap_path.name] = kept
            report.notes[mcap_path.name] = note
    meta = rebuild_metadata(path, previous)
    meta.write(path)
    report.metadata = meta
    return report
