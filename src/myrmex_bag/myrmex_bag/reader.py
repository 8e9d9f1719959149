"""Read a rosbag2-layout MCAP bag, including one whose writer was killed.

A finished file is read through its summary (log-time order). A file without summary or
footer (the writer died) is scanned record by record up to its last complete record, so
every completed chunk is read. Topics come from the files' channels, cross-checked with
``metadata.yaml`` when present.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
import os
from pathlib import Path
import struct
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
import yaml
import zstandard

from .errors import BagFormatError
from .metadata import METADATA_FILE, BagMetadata, TopicInfo
from .qos import load_profiles
from .writer import PARAMETERS_RECORD

__all__ = ['BagMessage', 'BagReader', 'FileScan', 'scan_file']

# What a truncated or damaged file raises: mcap's own errors, short reads, and the chunk
# decompressors' errors (zstandard.ZstdError; lz4 raises RuntimeError).
_DAMAGE = (McapError, EOFError, struct.error, ValueError, KeyError, OSError,
           zstandard.ZstdError, RuntimeError)


@dataclass(frozen=True)
class BagMessage:
    """One recorded message.

    Attributes:
        topic: absolute topic name.
        type: ``pkg/msg/Type``.
        data: serialized CDR bytes as recorded.
        log_time_ns: receive time, ns.
        publish_time_ns: publisher's source time, ns.
        sequence: publisher sequence number (0 if unknown).
    """

    topic: str
    type: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int
    sequence: int = 0


@dataclass
class FileScan:
    """What a record-by-record scan of one MCAP file found.

    Attributes:
        schemas: schema id -> record.
        channels: channel id -> record.
        messages: the messages of every complete record, in file order.
        complete: the file ends with a valid footer.
        error: why the scan stopped early, or ``''``.
    """

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    metadata: list[Metadata] = field(default_factory=list)
    complete: bool = False
    error: str = ''


def scan_file(path: str | os.PathLike[str]) -> FileScan:
    """Scan an MCAP file from the start, stopping quietly at a truncated or damaged record."""
    scan = FileScan()
    with open(path, 'rb') as stream:
        reader = StreamReader(stream, skip_magic=False, emit_chunks=False)
        try:
            for record in reader.records:
                if isinstance(record, Schema):
                    scan.schemas[record.id] = record
                elif isinstance(record, Channel):
                    scan.channels[record.id] = record
                elif isinstance(record, Message):
                    scan.messages.append(record)
                elif isinstance(record, Metadata):
                    scan.metadata.append(record)
            scan.complete = True
        except _DAMAGE as exc:
            scan.error = f'{type(exc).__name__}: {exc}'
    return scan


def _has_summary(path: Path) -> bool:
    try:
        with open(path, 'rb') as stream:
            return make_reader(stream).get_summary() is not None
    except _DAMAGE:
        return False


class BagReader:
    """Reader of one bag directory (or of a directory of ``.mcap`` files without metadata).

    Args:
        bag_dir: the bag directory, or one of its ``.mcap`` files.

    Raises:
        BagFormatError: no bag there.
    """

    def __init__(self, bag_dir: str | os.PathLike[str]) -> None:
        path = Path(bag_dir)
        if path.is_file() and path.suffix == '.mcap':
            path = path.parent
        if not path.is_dir():
            msg = f'{bag_dir}: no such bag directory'
            raise BagFormatError(msg)
        self.bag_dir = path
        self.metadata: BagMetadata | None = None
        if (path / METADATA_FILE).is_file():
            self.metadata = BagMetadata.read(path)
        self.files = self._file_list()
        if not self.files:
            msg = f'{path}: no .mcap files'
            raise BagFormatError(msg)
        self._topics: dict[str, TopicInfo] | None = None

    def _file_list(self) -> list[Path]:
        listed: list[Path] = []
        if self.metadata is not None:
            listed = [self.bag_dir / f.path for f in self.metadata.files
                      if (self.bag_dir / f.path).is_file()]
        extra = sorted(p for p in self.bag_dir.glob('*.mcap') if p not in listed)
        return listed + sorted(extra, key=_file_index)

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Topics by name, from the files' channels (QoS and hash from channel metadata)."""
        if self._topics is None:
            self._topics = {}
            for path in self.files:
                scan_channels = _channels(path)
                for channel, schema_name in scan_channels:
                    if channel.topic in self._topics:
                        continue
                    self._topics[channel.topic] = TopicInfo(
                        name=channel.topic, type=schema_name,
                        serialization_format=channel.message_encoding,
                        offered_qos_profiles=load_profiles(
                            channel.metadata.get('offered_qos_profiles', '')),
                        type_description_hash=channel.metadata.get('topic_type_hash', ''))
        return dict(self._topics)

    def messages(self, topics: Iterable[str] | None = None,
                 start_ns: int | None = None, stop_ns: int | None = None
                 ) -> Iterator[BagMessage]:
        """Messages in log-time order within each file, files in order.

        Args:
            topics: only these topics (all if ``None``).
            start_ns: only messages with ``log_time_ns >= start_ns``.
            stop_ns: only messages with ``log_time_ns < stop_ns``.
        """
        wanted = None if topics is None else set(topics)
        for path in self.files:
            yield from self._file_messages(path, wanted, start_ns, stop_ns)

    def _file_messages(self, path: Path, wanted: set[str] | None, start_ns: int | None,
                       stop_ns: int | None) -> Iterator[BagMessage]:
        if _has_summary(path):
            with open(path, 'rb') as stream:
                reader = make_reader(stream)
                for schema, channel, message in reader.iter_messages(
                        topics=None if wanted is None else sorted(wanted),
                        start_time=start_ns, end_time=stop_ns, log_time_order=True):
                    yield BagMessage(channel.topic, schema.name if schema else '',
                                     bytes(message.data), message.log_time,
                                     message.publish_time, message.sequence)
            return
        scan = scan_file(path)
        ordered = sorted(scan.messages, key=lambda m: m.log_time)
        for message in ordered:
            found = scan.channels.get(message.channel_id)
            if found is None or (wanted is not None and found.topic not in wanted):
                continue
            channel = found
            if start_ns is not None and message.log_time < start_ns:
                continue
            if stop_ns is not None and message.log_time >= stop_ns:
                continue
            schema = scan.schemas.get(channel.schema_id)
            yield BagMessage(channel.topic, schema.name if schema else '', bytes(message.data),
                             message.log_time, message.publish_time, message.sequence)

    def parameter_snapshots(self) -> list[tuple[int, str, dict[str, Any]]]:
        """``(time_ns, node, parameters)`` snapshots the recorder stored, oldest first."""
        seen: set[tuple[str, str]] = set()
        out: list[tuple[int, str, dict[str, Any]]] = []
        for path in self.files:
            if _has_summary(path):
                with open(path, 'rb') as stream:
                    records = list(make_reader(stream).iter_metadata())
            else:
                records = scan_file(path).metadata
            for record in records:
                if record.name != PARAMETERS_RECORD:
                    continue
                data = record.metadata
                key = (data.get('node', ''), data.get('time_ns', ''))
                if key in seen:
                    continue
                seen.add(key)
                values = yaml.safe_load(data.get('parameters', '')) or {}
                out.append((int(key[1] or 0), key[0], dict(values)))
        return sorted(out, key=lambda s: s[0])

    def complete(self) -> bool:
        """Every file has its summary (the writer closed the bag)."""
        return all(_has_summary(p) for p in self.files)


def _channels(path: Path) -> list[tuple[Channel, str]]:
    if _has_summary(path):
        with open(path, 'rb') as stream:
            summary = make_reader(stream).get_summary()
        assert summary is not None
        return [(c, summary.schemas[c.schema_id].name if c.schema_id in summary.schemas else '')
                for c in summary.channels.values()]
    scan = scan_file(path)
    return [(c, scan.schemas[c.schema_id].name if c.schema_id in scan.schemas else '')
            for c in scan.channels.values()]


def _file_index(path: Path) -> tuple[int, str]:
    stem = path.stem
    tail = stem.rsplit('_', 1)[-1]
    return (int(tail) if tail.isdigit() else -1, path.name)
