"""The CDR length of a message: rclpy's estimate against the bytes Fast-CDR writes.

``rclpy.serialization.serialize_message`` reports the type support's size estimate, which
aligns the elements of empty sequences that Fast-CDR (rightly, XCDR1) does not align: a
JointState with efforts only comes out 8 bytes too long, and ``rosbags`` refuses it
(``CDR message size mismatch``). ``myrmex_ros_util.cdr.serialize`` gives the exact bytes;
``rosbags``' own serializer is the independent reference for the length.
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import Imu, JointState

from myrmex_ros_util.cdr import cdr_size, serialize

STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types

floats = st.lists(st.floats(allow_nan=False, width=64), max_size=7)
names = st.lists(st.text(alphabet='abcdefgh_0123456789', max_size=12), max_size=7)


def _rosbags_joint_state(msg: JointState) -> bytes:
    header = T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=msg.header.stamp.sec,
                                               nanosec=msg.header.stamp.nanosec),
        frame_id=msg.header.frame_id)
    value = T['sensor_msgs/msg/JointState'](
        header=header, name=list(msg.name), position=np.array(msg.position, dtype=float),
        velocity=np.array(msg.velocity, dtype=float), effort=np.array(msg.effort, dtype=float))
    return bytes(STORE.serialize_cdr(value, 'sensor_msgs/msg/JointState'))


@settings(max_examples=200, deadline=None)
@given(names, floats, floats, floats, st.text(alphabet='abc_', max_size=9))
def test_length_is_that_of_an_independent_serializer(name: list[str], position: list[float],
                                                     velocity: list[float], effort: list[float],
                                                     frame: str) -> None:
    msg = JointState(name=name, position=position, velocity=velocity, effort=effort)
    msg.header.frame_id = frame
    reference = _rosbags_joint_state(msg)
    data = serialize(msg)
    assert cdr_size(msg) == len(data) == len(reference)
    assert len(serialize_message(msg)) >= len(data)
    decoded = STORE.deserialize_cdr(data, 'sensor_msgs/msg/JointState')
    assert list(decoded.effort) == effort and list(decoded.name) == name
    back = deserialize_message(data, JointState)
    assert list(back.position) == position and list(back.velocity) == velocity


def test_the_sims_contact_message_was_8_bytes_too_long_and_now_decodes() -> None:
    # /sim/foot_contacts: six names, efforts only.
    msg = JointState(name=[f'leg{i}_foot' for i in range(1, 7)], effort=[1.5] * 6)
    assert len(serialize_message(msg)) == len(serialize(msg)) + 8
    decoded = STORE.deserialize_cdr(serialize(msg), 'sensor_msgs/msg/JointState')
    assert list(decoded.effort) == [1.5] * 6


def test_fixed_arrays_and_nested_messages() -> None:
    msg = Imu()
    msg.header.frame_id = 'imu_link'
    msg.orientation_covariance = [0.1] * 9
    assert cdr_size(msg) == len(serialize_message(msg))
    STORE.deserialize_cdr(serialize(msg), 'sensor_msgs/msg/Imu')
