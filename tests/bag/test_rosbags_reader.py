"""A second independent reader: ``rosbags`` (its own CDR decoder and type store).

``rosbags`` matches each MCAP channel with the topics of ``metadata.yaml`` and silently yields
nothing for a topic whose channel disagrees, so reading every message back through it checks
the agreement of the two; its Jazzy type store also computes RIHS01 hashes independently.
"""

from __future__ import annotations

from pathlib import Path

from bagdata import TOPICS, make_message, same_values
import pytest
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from test_bag_files import OPTIONS, write_bag

from myrmex_bag.typesupport import type_hash

STORE = get_typestore(Stores.ROS2_JAZZY)


@pytest.mark.parametrize('kind', sorted(OPTIONS))
def test_rosbags_reads_every_message(tmp_path: Path, kind: str) -> None:
    bag = tmp_path / 'bag'
    sent = write_bag(bag, OPTIONS[kind])
    by_time = {t: (topic, i) for topic, i, t in sent}
    got = 0
    with Reader(bag) as reader:
        assert reader.message_count == len(sent)
        assert {c.topic for c in reader.connections} == set(TOPICS)
        for connection in reader.connections:
            assert connection.msgtype == TOPICS[connection.topic]
            assert connection.ext.offered_qos_profiles[0].depth == 10
        for connection, timestamp, raw in reader.messages():
            topic, i = by_time[timestamp]
            assert connection.topic == topic
            decoded = STORE.deserialize_cdr(raw, connection.msgtype)
            assert same_values(_Slots(decoded), make_message(topic, i))
            got += 1
    assert got == len(sent)


@pytest.mark.parametrize('type_name', sorted(set(TOPICS.values())))
def test_type_hashes_agree_with_rosbags(type_name: str) -> None:
    assert type_hash(type_name) == STORE.hash_rihs01(type_name)


def test_rosbags_reads_a_recorded_bag_with_its_type_hashes(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    write_bag(bag, OPTIONS['zstd'], count=3)
    with Reader(bag) as reader:
        for connection in reader.connections:
            assert connection.digest == STORE.hash_rihs01(connection.msgtype)


class _Slots:
    """rosbags messages are dataclasses; give them the ``__slots__`` view ``same_values`` uses."""

    def __init__(self, msg: object) -> None:
        self._msg = msg

    def __getattr__(self, name: str) -> object:
        value = getattr(self._msg, name)
        if hasattr(value, '__dataclass_fields__'):
            return _Slots(value)
        if hasattr(value, 'tolist'):
            return value.tolist()
        return value
