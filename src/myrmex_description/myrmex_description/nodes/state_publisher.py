"""``state_publisher``: every URDF link on ``tf`` and ``tf_static`` from ``joint_states``.

The role of robot_state_publisher, on the standard types: the URDF comes from
``robot_description`` (std_msgs/String, transient local, as RViz and Foxglove read it); its
fixed joints go once on ``tf_static`` (tf2_msgs/TFMessage, reliable, transient local,
keep-last 1) and are sent again when a new description arrives; its moving joints go on
``tf`` (reliable, volatile, keep-last 100) for every ``joint_states`` message, stamped with
that message's header stamp, so the rate is the joint-state rate. A message that names only
some joints (servo_bridge when a servo did not answer) publishes only those; a non-finite
position or a message whose name and position lengths differ is refused, counted and logged
(throttled), and shows on ``/diagnostics``. The math is :mod:`myrmex_description.tf_tree`.
"""

from __future__ import annotations

import math
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TransformStamped
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from sensor_msgs.msg import JointState
from std_msgs.msg import Header, String
from tf2_msgs.msg import TFMessage

from myrmex_description.tf_tree import TfTree, Transform, UrdfError
from myrmex_ros_util.diagnostics import diagnostic_array, input_status
from myrmex_ros_util.health import WARN
from myrmex_ros_util.params import ParameterConfigError, ParamSpec, ParamTable
from myrmex_ros_util.spinning import run_node

__all__ = ['PARAMS', 'STATIC_QOS', 'TF_QOS', 'StatePublisher', 'main']

PARAMS = ParamTable([
    ParamSpec('frame_prefix', '', 'prefix put before every link name in the frame ids '
              '(as robot_state_publisher\'s frame_prefix), e.g. "robot1/"', read_only=True),
    ParamSpec('diagnostics_period', 1.0, 'seconds between /diagnostics messages',
              range=(0.1, 60.0), read_only=True),
    ParamSpec('input_timeout', 0.5, 'joint_states older than this (s of the node clock) are '
              'reported stale on /diagnostics', range=(0.01, 60.0)),
])

# The QoS of tf2_ros's static and dynamic broadcasters, so tf2 listeners match.
STATIC_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
DESCRIPTION_QOS = STATIC_QOS


def to_msg(t: Transform, header: Header, prefix: str) -> TransformStamped:
    """One core transform as a geometry_msgs/TransformStamped."""
    msg = TransformStamped()
    msg.header.stamp = header.stamp
    msg.header.frame_id = prefix + t.parent
    msg.child_frame_id = prefix + t.child
    tr, q = msg.transform.translation, msg.transform.rotation
    tr.x, tr.y, tr.z = (float(v) for v in t.translation)
    q.x, q.y, q.z, q.w = (float(v) for v in t.rotation)
    return msg


class StatePublisher(Node):
    """URDF + ``joint_states`` -> ``tf`` and ``tf_static``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('state_publisher', **kwargs)
        self.params = PARAMS.declare(self)
        self.prefix = str(self.params['frame_prefix'])
        self.tree: TfTree | None = None
        self.counts = {'published': 0, 'refused': 0, 'descriptions': 0}
        self.last_refusal = ''
        self.description_error = ''
        self.last_rx_ns: int | None = None
        self.pub_tf = self.create_publisher(TFMessage, 'tf', TF_QOS)
        self.pub_static = self.create_publisher(TFMessage, 'tf_static', STATIC_QOS)
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', reliable)
        self.create_subscription(String, 'robot_description', self.on_description,
                                 DESCRIPTION_QOS)
        self.create_subscription(JointState, 'joint_states', self.on_joint_states,
                                 qos_profile_sensor_data)
        self.create_timer(float(self.params['diagnostics_period']), self.on_diagnostics)

    def on_description(self, msg: String) -> None:
        try:
            tree = TfTree.from_urdf(msg.data)
        except UrdfError as exc:
            self.description_error = f'robot_description refused: {exc}'
            self.get_logger().error(self.description_error, throttle_duration_sec=5.0)
            return
        self.tree, self.description_error = tree, ''
        self.counts['descriptions'] += 1
        header = Header(stamp=self.get_clock().now().to_msg())
        self.pub_static.publish(TFMessage(transforms=[
            to_msg(t, header, self.prefix) for t in tree.static_transforms()]))
        self.get_logger().info(
            f'robot_description: {len(tree.links)} links, {len(tree.moving)} moving joints, '
            f'root {tree.root}')

    def refuse(self, reason: str) -> None:
        self.counts['refused'] += 1
        self.last_refusal = reason
        self.get_logger().warning(f'joint_states refused: {reason}', throttle_duration_sec=2.0)

    def on_joint_states(self, msg: JointState) -> None:
        self.last_rx_ns = self.get_clock().now().nanoseconds
        if self.tree is None:
            return
        if len(msg.name) != len(msg.position):
            self.refuse(f'{len(msg.name)} names but {len(msg.position)} positions')
            return
        positions = dict(zip(msg.name, msg.position, strict=True))
        bad = sorted(n for n, q in positions.items() if not math.isfinite(q))
        if bad:
            self.refuse(f'non-finite position for {", ".join(bad)}')
            return
        transforms = self.tree.transforms(positions)
        if transforms:
            self.pub_tf.publish(TFMessage(transforms=[
                to_msg(t, msg.header, self.prefix) for t in transforms]))
            self.counts['published'] += 1

    def on_diagnostics(self) -> None:
        now = self.get_clock().now()
        if self.tree is None:
            level, message = WARN, self.description_error or 'no robot_description received yet'
        else:
            level, message = input_status(now.nanoseconds, self.last_rx_ns,
                                          float(self.params['input_timeout']), 'joint_states',
                                          self.last_refusal)
        self.last_refusal = ''
        self.pub_diag.publish(diagnostic_array(now.to_msg(), 'state_publisher', 'myrmex',
                                               (level, message, self.counts)))


def main(args: list[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM; returns 1 on a bad parameter."""
    return run_node('state_publisher', StatePublisher, (ParameterConfigError,), args)


if __name__ == '__main__':
    sys.exit(main())
