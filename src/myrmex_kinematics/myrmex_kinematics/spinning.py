"""Spin a node, surviving the rclpy wheels' occasional failure to convert a taken message.

Under heavy CPU load the Jazzy rclpy wheels sometimes raise ``RuntimeError: Unable to convert
call argument '0' to Python object`` from ``Subscription.take_message`` (the message taken
from DDS could not be turned into a Python object; compare ros2/rclpy#848 and
ros/joint_state_publisher#117). ``rclpy.spin`` lets it end the process, and the launcher then
stops the whole graph. :func:`spin` drops that one message, logs it (throttled, with a count)
and goes on; every other exception still ends the spin.

Every Myrmex node's ``main`` spins with it. The node and executor are passed in, so this module
imports no ROS package and every package can use it.
"""

from __future__ import annotations

from typing import Any

__all__ = ['TAKE_FAILURE', 'spin']

TAKE_FAILURE = 'Unable to convert call argument'


def spin(node: Any, executor: Any) -> int:
    """Spin ``node`` on ``executor`` until its context shuts down; return the messages dropped.

    Args:
        node: an ``rclpy.node.Node`` (or lifecycle node).
        executor: an rclpy executor on the node's context, e.g. ``SingleThreadedExecutor()``.

    Raises:
        Whatever the callbacks or the executor raise, except the take failure above.
    """
    executor.add_node(node)
    dropped = 0
    try:
        while node.context.ok():
            try:
                executor.spin_once(timeout_sec=0.5)
            except RuntimeError as exc:
                if TAKE_FAILURE not in str(exc):
                    raise
                dropped += 1
                node.get_logger().error(
                    f'a message taken from DDS could not be converted and was dropped '
                    f'({dropped} so far): {exc}', throttle_duration_sec=5.0)
    finally:
        executor.remove_node(node)
    return dropped
