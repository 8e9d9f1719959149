"""``description_publisher``: the robot's URDF on ``robot_description``, latched.

Publishes the URDF once on ``robot_description`` (std_msgs/String, reliable, transient
local, keep-last 1), so robot_state_publisher, RViz and Foxglove get it whenever they join
and show the robot from ``joint_states``. The URDF is the file ``urdf_path``, or by default
the one ``myrmex_kinematics.urdf`` generates from the robot description.
"""

from __future__ import annotations

from pathlib import Path
import sys
from typing import Any
import xml.etree.ElementTree as ET

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from myrmex_ros_util.params import ParameterConfigError, ParamSpec, ParamTable
from myrmex_ros_util.spinning import run_node

__all__ = ['DESCRIPTION_QOS', 'PARAMS', 'DescriptionPublisher', 'load_urdf', 'main']

PARAMS = ParamTable([
    ParamSpec('urdf_path', '', 'URDF file to publish; empty: the one generated from the '
              'robot description (myrmex_kinematics.urdf)', read_only=True),
])

DESCRIPTION_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)


def load_urdf(path: str) -> str:
    """URDF text of ``path``, or of the packaged model when ``path`` is empty.

    Raises:
        ParameterConfigError: the file is missing or is not a URDF.
    """
    from myrmex_kinematics import urdf

    if path:
        file = Path(path)
        if not file.is_file():
            msg = f'invalid parameters: urdf_path: no file {path}'
            raise ParameterConfigError(msg)
        text = file.read_text(encoding='utf-8')
    elif urdf.default_urdf_path().is_file():
        text = urdf.default_urdf_path().read_text(encoding='utf-8')
    else:
        from myrmex_kinematics.model import load_model

        text = urdf.generate_urdf(load_model(None))
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        msg = f'invalid parameters: urdf_path: {path or "generated URDF"} is not XML: {exc}'
        raise ParameterConfigError(msg) from None
    if root.tag != 'robot':
        msg = f'invalid parameters: urdf_path: {path} has root <{root.tag}>, not <robot>'
        raise ParameterConfigError(msg)
    return text


class DescriptionPublisher(Node):
    """Latches the URDF on ``robot_description``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('description_publisher', **kwargs)
        self.params = PARAMS.declare(self)
        self.urdf = load_urdf(self.params['urdf_path'])
        self.publisher = self.create_publisher(String, 'robot_description', DESCRIPTION_QOS)
        self.publisher.publish(String(data=self.urdf))
        self.get_logger().info(
            f'published robot_description ({len(self.urdf)} bytes, '
            f'{self.urdf.count("<joint ")} joints)')


def main(args: list[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM; returns 1 if the URDF cannot be loaded."""
    return run_node('description_publisher', DescriptionPublisher, (ParameterConfigError,), args)


if __name__ == '__main__':
    sys.exit(main())
