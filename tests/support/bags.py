"""Read a bag with the two independent readers: ``rosbags`` and ``mcap-ros2-support``."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from mcap_ros2.reader import read_ros2_messages
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

__all__ = ['decode_every_message']

STORE = get_typestore(Stores.ROS2_JAZZY)


def decode_every_message(bag: Path) -> tuple[Counter[str], Counter[str]]:
    """Messages per topic as decoded by rosbags and by mcap-ros2-support (errors propagate)."""
    by_rosbags: Counter[str] = Counter()
    with Reader(bag) as reader:
        for connection, _, raw in reader.messages():
            STORE.deserialize_cdr(raw, connection.msgtype)
            by_rosbags[connection.topic] += 1
    by_mcap: Counter[str] = Counter()
    for path in sorted(bag.glob('*.mcap')):
        for message in read_ros2_messages(str(path)):
            assert message.ros_msg is not None
            by_mcap[message.channel.topic] += 1
    return by_rosbags, by_mcap
