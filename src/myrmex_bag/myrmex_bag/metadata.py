"""``metadata.yaml`` of a rosbag2 bag, version 9 (ROS 2 Jazzy), read and written.

Times are integer nanoseconds: ``starting_time`` since the epoch of the recording clock
(system time, or sim time when recorded with ``use_sim_time``), ``duration`` from the
first to the last message.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import os
from pathlib import Path
from typing import Any

import yaml

from .errors import BagFormatError
from .qos import QosDict, load_profiles

__all__ = ['METADATA_FILE', 'VERSION', 'BagMetadata', 'FileInfo', 'TopicInfo']

METADATA_FILE = 'metadata.yaml'
VERSION = 9


@dataclass
class TopicInfo:
    """One topic of a bag.

    Attributes:
        name: absolute topic name, e.g. ``/joint_states``.
        type: ``pkg/msg/Type``.
        offered_qos_profiles: QoS of each publisher seen when recording.
        type_description_hash: ``RIHS01_...``.
        serialization_format: always ``cdr`` here.
        message_count: messages of this topic in the bag.
    """

    name: str
    type: str
    offered_qos_profiles: list[QosDict] = field(default_factory=list)
    type_description_hash: str = ''
    serialization_format: str = 'cdr'
    message_count: int = 0


@dataclass
class FileInfo:
    """One ``.mcap`` file of a bag; ``path`` relative to the bag directory."""

    path: str
    starting_time_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0


@dataclass
class BagMetadata:
    """The content of ``metadata.yaml``."""

    topics: list[TopicInfo] = field(default_factory=list)
    files: list[FileInfo] = field(default_factory=list)
    starting_time_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0
    storage_identifier: str = 'mcap'
    compression_format: str = ''
    compression_mode: str = ''
    custom_data: dict[str, str] | None = None
    ros_distro: str = 'jazzy'
    version: int = VERSION

    def topic(self, name: str) -> TopicInfo | None:
        """The topic called ``name``, or ``None``."""
        return next((t for t in self.topics if t.name == name), None)

    def to_dict(self) -> dict[str, Any]:
        """The document as rosbag2 writes it (key ``rosbag2_bagfile_information``)."""
        return {'rosbag2_bagfile_information': {
            'version': self.version,
            'storage_identifier': self.storage_identifier,
            'duration': {'nanoseconds': int(self.duration_ns)},
            'starting_time': {'nanoseconds_since_epoch': int(self.starting_time_ns)},
            'message_count': int(self.message_count),
            'topics_with_message_count': [
                {
                    'topic_metadata': {
                        'name': t.name,
                        'type': t.type,
                        'serialization_format': t.serialization_format,
                        'offered_qos_profiles': [dict(p) for p in t.offered_qos_profiles],
                        'type_description_hash': t.type_description_hash,
                    },
                    'message_count': int(t.message_count),
                }
                for t in self.topics
            ],
            'compression_format': self.compression_format,
            'compression_mode': self.compression_mode,
            'relative_file_paths': [f.path for f in self.files],
            'files': [
                {
                    'path': f.path,
                    'starting_time': {'nanoseconds_since_epoch': int(f.starting_time_ns)},
                    'duration': {'nanoseconds': int(f.duration_ns)},
                    'message_count': int(f.message_count),
                }
                for f in self.files
            ],
            # yaml-cpp reads custom_data as a map: write {} rather than null when empty.
            'custom_data': dict(self.custom_data or {}),
            'ros_distro': self.ros_distro,
        }}

    def to_yaml(self) -> str:
        """YAML text of :meth:`to_dict`."""
        text: str = yaml.safe_dump(self.to_dict(), sort_keys=False, default_flow_style=False)
        return text

    def write(self, bag_dir: str | os.PathLike[str]) -> Path:
        """Write ``metadata.yaml`` into ``bag_dir`` atomically (temporary file, then rename)."""
        path = Path(bag_dir) / METADATA_FILE
        tmp = path.with_name(METADATA_FILE + '.tmp')
        with open(tmp, 'w', encoding='utf-8') as stream:
            stream.write(self.to_yaml())
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(tmp, path)
        return path

    @classmethod
    def from_dict(cls, doc: Any, source: str = 'metadata') -> BagMetadata:
        """Parse a metadata document (versions 5 to 9).

        Raises:
            BagFormatError: required keys are missing.
        """
        try:
            info = doc['rosbag2_bagfile_information']
            topics = [
                TopicInfo(
                    name=str(t['topic_metadata']['name']),
                    type=str(t['topic_metadata']['type']),
                    serialization_format=str(t['topic_metadata'].get('serialization_format',
                                                                     'cdr')),
                    offered_qos_profiles=load_profiles(
                        t['topic_metadata'].get('offered_qos_profiles')),
                    type_description_hash=str(
                        t['topic_metadata'].get('type_description_hash', '') or ''),
                    message_count=int(t.get('message_count', 0)),
                )
                for t in info.get('topics_with_message_count') or []
            ]
            files = [
                FileInfo(
                    path=str(f['path']),
                    starting_time_ns=int(f['starting_time']['nanoseconds_since_epoch']),
                    duration_ns=int(f['duration']['nanoseconds']),
                    message_count=int(f['message_count']),
                )
                for f in info.get('files') or []
            ]
            if not files:
                files = [FileInfo(path=str(p)) for p in info.get('relative_file_paths') or []]
            return cls(
                topics=topics,
                files=files,
                starting_time_ns=int(info['starting_time']['nanoseconds_since_epoch']),
                duration_ns=int(info['duration']['nanoseconds']),
                message_count=int(info['message_count']),
                storage_identifier=str(info.get('storage_identifier', 'mcap')),
                compression_format=str(info.get('compression_format', '') or ''),
                compression_mode=str(info.get('compression_mode', '') or ''),
                custom_data=dict(info.get('custom_data') or {}) or None,
                ros_distro=str(info.get('ros_distro', '') or ''),
                version=int(info['version']),
            )
        except (KeyError, TypeError, ValueError) as exc:
            msg = f'{source}: not a rosbag2 metadata document ({type(exc).__name__}: {exc})'
            raise BagFormatError(msg) from None

    @classmethod
    def read(cls, bag_dir: str | os.PathLike[str]) -> BagMetadata:
        """Read ``bag_dir/metadata.yaml``.

        Raises:
            BagFormatError: the file is missing or malformed.
        """
        path = Path(bag_dir) / METADATA_FILE
        if not path.is_file():
            msg = f'{bag_dir}: no {METADATA_FILE} (run "myrmex_bag repair {bag_dir}")'
            raise BagFormatError(msg)
        try:
            doc = yaml.safe_load(path.read_text(encoding='utf-8'))
        except yaml.YAMLError as exc:
            msg = f'{path}: invalid YAML: {exc}'
            raise BagFormatError(msg) from None
        return cls.from_dict(doc, str(path))
