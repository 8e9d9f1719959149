"""Messages of several standard types, and helpers to compare decoded values."""

from __future__ import annotations

import math
from typing import Any

from geometry_msgs.msg import Twist
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String

JOINTS = [f'leg{i}_{j}' for i in range(1, 7) for j in ('thigh', 'femur', 'tibia')]

TOPICS = {
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/imu/data': 'sensor_msgs/msg/Imu',
    '/cmd_vel': 'geometry_msgs/msg/Twist',
    '/robot_description': 'std_msgs/msg/String',
    '/clock': 'rosgraph_msgs/msg/Clock',
}


def make_message(topic: str, i: int) -> Any:
    """The ``i``-th test message of ``topic``; values depend on ``i`` only."""
    if topic == '/joint_states':
        # effort filled: Fast CDR pads an empty trailing float64 sequence to 8 bytes, which
        # rosbags' strict size check refuses (a quirk of the encoder, not of the bag).
        msg = JointState(name=JOINTS, position=[0.01 * i + k for k in range(18)],
                         velocity=[-0.5 * i] * 18, effort=[0.25] * 18)
        msg.header.stamp.sec, msg.header.stamp.nanosec = 100 + i // 100, (i % 100) * 10_000_000
        msg.header.frame_id = 'base_link'
        return msg
    if topic == '/imu/data':
        msg = Imu()
        half = 0.001 * i
        msg.orientation.x, msg.orientation.w = math.sin(half), math.cos(half)
        msg.angular_velocity.z = 0.1 * i
        msg.linear_acceleration.z = 9.81
        msg.header.stamp.sec = 100 + i
        msg.header.frame_id = 'imu_link'
        return msg
    if topic == '/cmd_vel':
        msg = Twist()
        msg.linear.x, msg.angular.z = 0.06, -0.01 * i
        return msg
    if topic == '/robot_description':
        return String(data=f'<robot name="myrmex" rev="{i}"/>')
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = i, 5
    return msg


def serialized(topic: str, i: int) -> bytes:
    """CDR bytes of :func:`make_message`."""
    return bytes(serialize_message(make_message(topic, i)))


def same_values(decoded: Any, original: Any) -> bool:
    """Field-by-field equality of an ``mcap_ros2`` decoded message and an rclpy message."""
    for name in original.get_fields_and_field_types():
        a, b = getattr(decoded, name), getattr(original, name)
        if hasattr(b, 'get_fields_and_field_types'):
            if not same_values(a, b):
                return False
        elif list(a) != list(b) if isinstance(b, list | tuple) or hasattr(b, 'tolist') else a != b:
            return False
    return True
