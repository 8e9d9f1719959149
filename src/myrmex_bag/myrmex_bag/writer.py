"""Write a rosbag2-layout MCAP bag: a directory with ``metadata.yaml`` and ``<name>_<i>.mcap``.

Each MCAP file has the ``ros2`` profile, one ``ros2msg`` schema per type (the full
definition with dependencies), one ``cdr`` channel per topic whose metadata carries
``offered_qos_profiles`` (YAML text) and ``topic_type_hash`` exactly as ``metadata.yaml``
lists them, and the serialized messages as received. Messages are grouped in chunks; every
completed chunk is flushed to the operating system, so a writer killed with SIGKILL leaves
files readable up to their last chunk (``repair`` then completes them). :meth:`BagWriter.flush`
closes the open chunk and rewrites ``metadata.yaml``; recorders call it periodically.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
from typing import IO, Any

from mcap.writer import CompressionType, Writer
import yaml

from .errors import BagError, BagFormatError
from .metadata import METADATA_FILE, BagMetadata, FileInfo, TopicInfo
from .qos import QosDict, dump_profiles
from .typesupport import full_definition, type_hash

__all__ = ['COMPRESSIONS', 'PARAMETERS_RECORD', 'BagWriter', 'StorageOptions']

COMPRESSIONS = {'none': CompressionType.NONE, 'lz4': CompressionType.LZ4,
                'zstd': CompressionType.ZSTD}
LIBRARY = 'myrmex_bag (mcap python); rosbag2 layout'
PARAMETERS_RECORD = 'myrmex/parameters'


@dataclass(frozen=True)
class StorageOptions:
    """How a bag is written.

    Attributes:
        max_bagfile_size: split to a new file after this many bytes (0: never).
        max_bagfile_duration_ns: split after this span of message time, ns (0: never).
        chunk_size: bytes of messages per MCAP chunk before it is written out.
        compression: chunk compression, one of ``none``, ``lz4``, ``zstd``.
    """

    max_bagfile_size: int = 0
    max_bagfile_duration_ns: int = 0
    chunk_size: int = 256 * 1024
    compression: str = 'zstd'

    def __post_init__(self) -> None:
        if self.compression not in COMPRESSIONS:
            msg = f'compression: {self.compression!r} is not one of {", ".join(COMPRESSIONS)}'
            raise BagError(msg)
        if self.max_bagfile_size < 0 or self.max_bagfile_duration_ns < 0:
            msg = 'max_bagfile_size and max_bagfile_duration_ns must be >= 0'
            raise BagError(msg)
        if self.chunk_size <= 0:
            msg = f'chunk_size: must be > 0, got {self.chunk_size}'
            raise BagError(msg)


class _File:
    """One open MCAP file of the bag."""

    def __init__(self, path: Path, options: StorageOptions) -> None:
        self.path = path
        self.stream: IO[bytes] = open(path, 'wb')
        self.mcap = Writer(self.stream, chunk_size=options.chunk_size,
                           compression=COMPRESSIONS[options.compression])
        self.mcap.start(profile='ros2', library=LIBRARY)
        self.schemas: dict[str, int] = {}
        self.channels: dict[str, int] = {}
        self.info = FileInfo(path=path.name)
        self.first_ns: int | None = None
        self.last_ns = 0

    def finalize_chunk(self) -> None:
        # mcap's Writer writes a chunk when it is full or at finish(); a recorder also needs
        # to end one on a timer so that a killed process loses at most that period. The
        # method is private in mcap 1.6 (pinned in requirements.txt); tests cover it.
        self.mcap._Writer__finalize_chunk()  # type: ignore[attr-defined]
        self.stream.flush()

    def close(self, metadata: BagMetadata) -> None:
        self.mcap.add_metadata('rosbag2', {'serialized_metadata': metadata.to_yaml()})
        self.mcap.finish()
        self.stream.flush()
        os.fsync(self.stream.fileno())
        self.stream.close()


class BagWriter:
    """Writer of one bag directory.

    Args:
        bag_dir: directory to create; must not exist yet (rosbag2 refuses too).
        options: splitting, chunking and compression.
        custom_data: free-form key/value strings stored in ``metadata.yaml``.

    Raises:
        BagError: ``bag_dir`` already exists.
    """

    def __init__(self, bag_dir: str | os.PathLike[str], options: StorageOptions | None = None,
                 custom_data: dict[str, str] | None = None) -> None:
        self.bag_dir = Path(bag_dir)
        if self.bag_dir.exists():
            msg = f'{self.bag_dir}: already exists; choose a new bag directory'
            raise BagError(msg)
        self.bag_dir.mkdir(parents=True)
        self.options = options or StorageOptions()
        self.metadata = BagMetadata(custom_data=custom_data,
                                    compression_format='', compression_mode='')
        self._topics: dict[str, TopicInfo] = {}
        self._snapshots: list[dict[str, str]] = []
        self._files: list[FileInfo] = []
        self._file: _File | None = None
        self._closed = False
        self._open_file()
        self._write_metadata()

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Topics added so far, by name."""
        return dict(self._topics)

    def add_topic(self, name: str, type_name: str, offered_qos_profiles: list[QosDict],
                  type_description_hash: str | None = None) -> None:
        """Declare a topic before writing its messages (a repeated call is ignored).

        Args:
            name: absolute topic name.
            type_name: ``pkg/msg/Type``; its ``.msg`` files must be installed.
            offered_qos_profiles: the publishers' QoS (rosbag2 metadata v9 dicts).
            type_description_hash: RIHS01 hash as the publishers report it; looked up in the
                installed type description when ``None`` or empty.

        Raises:
            TypeNotFoundError: the type's definition is not installed.
        """
        if name in self._topics:
            return
        if not name.startswith('/'):
            msg = f'topic {name!r}: bag topics are absolute names'
            raise BagError(msg)
        info = TopicInfo(name=name, type=type_name,
                         offered_qos_profiles=[dict(p) for p in offered_qos_profiles],
                         type_description_hash=type_description_hash or type_hash(type_name))
        full_definition(type_name)  # fail now, not at the first message
        self._topics[name] = info
        assert self._file is not None
        self._register(self._file, info)

    def _register(self, file: _File, info: TopicInfo) -> None:
        if info.type not in file.schemas:
            file.schemas[info.type] = file.mcap.register_schema(
                name=info.type, encoding='ros2msg',
                data=full_definition(info.type).encode('utf-8'))
        file.channels[info.name] = file.mcap.register_channel(
            topic=info.name, message_encoding=info.serialization_format,
            schema_id=file.schemas[info.type],
            metadata={'offered_qos_profiles': dump_profiles(info.offered_qos_profiles),
                      'topic_type_hash': info.type_description_hash})

    def add_parameters(self, node: str, values: dict[str, Any], time_ns: int) -> None:
        """Store a snapshot of a node's parameters (an MCAP metadata record, every file).

        ``ros2 bag play`` ignores these records; ``rerun`` uses them for the parameters a
        node had before the recording saw any ``/parameter_events`` from it.

        Args:
            node: fully qualified node name, e.g. ``/robot1/posture_controller``.
            values: parameter name -> value (bool, int, float, str or a list of them).
            time_ns: system time of the snapshot, ns since the epoch.
        """
        record = {'node': node, 'time_ns': str(int(time_ns)),
                  'parameters': yaml.safe_dump(values, sort_keys=True)}
        self._snapshots.append(record)
        if self._file is not None and not self._closed:
            self._file.mcap.add_metadata(PARAMETERS_RECORD, record)

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None, sequence: int = 0) -> None:
        """Append one serialized (CDR) message.

        Args:
            topic: a topic added with :meth:`add_topic`.
            data: the message bytes as received.
            log_time_ns: receive time, ns since the recording clock's epoch.
            publish_time_ns: the publisher's source time, ns (``log_time_ns`` if unknown).
            sequence: publisher sequence number, or 0.

        Raises:
            BagError: unknown topic, or the writer is closed.
        """
        if self._closed:
            msg = f'{self.bag_dir}: writer is closed'
            raise BagError(msg)
        info = self._topics.get(topic)
        if info is None:
            msg = f'topic {topic!r} was not added to {self.bag_dir}'
            raise BagError(msg)
        assert self._file is not None
        if self._should_split(log_time_ns):
            self._split()
        file = self._file
        file.mcap.add_message(channel_id=file.channels[topic], log_time=int(log_time_ns),
                              data=bytes(data),
                              publish_time=int(log_time_ns if publish_time_ns is None
                                               else publish_time_ns),
                              sequence=int(sequence) & 0xFFFFFFFF)
        if file.first_ns is None:
            file.first_ns = log_time_ns
        file.first_ns = min(file.first_ns, log_time_ns)
        file.last_ns = max(file.last_ns, log_time_ns)
        file.info.message_count += 1
        info.message_count += 1

    def _should_split(self, log_time_ns: int) -> bool:
        file = self._file
        assert file is not None
        if file.info.message_count == 0:
            return False
        if self.options.max_bagfile_size and file.stream.tell() >= self.options.max_bagfile_size:
            return True
        span = log_time_ns - (file.first_ns or log_time_ns)
        return bool(self.options.max_bagfile_duration_ns
                    and span >= self.options.max_bagfile_duration_ns)

    def _open_file(self) -> None:
        index = len(self._files)
        path = self.bag_dir / f'{self.bag_dir.name}_{index}.mcap'
        file = _File(path, self.options)
        self._file = file
        self._files.append(file.info)
        for info in self._topics.values():
            self._register(file, info)
        for record in self._snapshots:
            file.mcap.add_metadata(PARAMETERS_RECORD, record)

    def _close_file(self) -> None:
        file = self._file
        assert file is not None
        self._update_file_info(file)
        file.close(self._snapshot())
        self._file = None

    def _split(self) -> None:
        self._close_file()
        self._open_file()
        self._write_metadata()

    @staticmethod
    def _update_file_info(file: _File) -> None:
        if file.first_ns is not None:
            file.info.starting_time_ns = file.first_ns
            file.info.duration_ns = file.last_ns - file.first_ns

    def _snapshot(self) -> BagMetadata:
        files = [f for f in self._files]
        if self._file is not None:
            self._update_file_info(self._file)
        started = [f for f in files if f.message_count]
        meta = BagMetadata(topics=[TopicInfo(**vars(t)) for t in self._topics.values()],
                           files=[FileInfo(**vars(f)) for f in files],
                           custom_data=self.metadata.custom_data)
        meta.message_count = sum(t.message_count for t in self._topics.values())
        if started:
            meta.starting_time_ns = min(f.starting_time_ns for f in started)
            end = max(f.starting_time_ns + f.duration_ns for f in started)
            meta.duration_ns = end - meta.starting_time_ns
        return meta

    def _write_metadata(self) -> None:
        self.metadata = self._snapshot()
        self.metadata.write(self.bag_dir)

    def flush(self) -> None:
        """End the open chunk, push it to the OS and rewrite ``metadata.yaml``."""
        if self._closed or self._file is None:
            return
        self._file.finalize_chunk()
        self._write_metadata()

    def close(self) -> BagMetadata:
        """Finish the last file (summary, footer) and write the final ``metadata.yaml``."""
        if self._closed:
            return self.metadata
        self._close_file()
        self._closed = True
        self._write_metadata()
        return self.metadata

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def check_bag_dir(bag_dir: str | os.PathLike[str]) -> Path:
    """``bag_dir`` as a Path if it holds a bag (``metadata.yaml`` or ``.mcap`` files).

    Raises:
        BagFormatError: not a bag directory.
    """
    path = Path(bag_dir)
    if path.is_file() and path.suffix == '.mcap':
        return path.parent
    if not path.is_dir() or not ((path / METADATA_FILE).is_file()
                                 or any(path.glob('*.mcap'))):
        msg = f'{path}: not a bag directory (no {METADATA_FILE} and no .mcap files)'
        raise BagFormatError(msg)
    return path
