"""ros2msg schemas for the Foxglove server and the bag writer, tf2_msgs included."""

from __future__ import annotations

import pytest

from myrmex_bag.typesupport import full_definition
from myrmex_ros_util.schemas import SchemaNotFoundError, ros2msg_schema


@pytest.mark.parametrize('type_name', [
    'tf2_msgs/msg/TFMessage', 'sensor_msgs/msg/JointState', 'nav_msgs/msg/Odometry',
    'std_msgs/msg/String', 'diagnostic_msgs/msg/DiagnosticArray', 'sensor_msgs/msg/Imu'])
def test_schema_is_the_bag_writers(type_name: str) -> None:
    assert ros2msg_schema(type_name) == full_definition(type_name)


def test_tf_message_schema_names_its_dependencies() -> None:
    text = ros2msg_schema('tf2_msgs/msg/TFMessage')
    assert text.startswith('geometry_msgs/TransformStamped[] transforms')
    for dep in ('geometry_msgs/TransformStamped', 'geometry_msgs/Transform',
                'std_msgs/Header', 'builtin_interfaces/Time'):
        assert f'MSG: {dep}\n' in text


def test_unknown_type_is_refused() -> None:
    with pytest.raises(SchemaNotFoundError, match='nope_msgs/msg/Nope.msg'):
        ros2msg_schema('nope_msgs/msg/Nope')
