"""A stock teleop: drives the robot with geometry_msgs/Twist on ``cmd_vel`` as
teleop_twist_keyboard does (reliable, depth 10, the command repeated while a key is
held: 20 Hz here), and watches ``sim/ground_truth`` (nav_msgs/Odometry). Imports rclpy and standard
message packages only.

Run as ``python teleop_client.py [NAMESPACE]``; writes one JSON report on stdout: the
displacement in the start heading's frame while walking forward, the yaw change while
turning, and the motion after the stop command.
"""

from __future__ import annotations

import math
from pathlib import Path
import sys
import time
from typing import Any

from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
import rclpy
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from support.stock import run_client  # stock itself (tests/support/stock.py)

WALL_LIMIT = 180.0


def yaw_of(msg: Odometry) -> float:
    q = msg.pose.pose.orientation
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def drive(node: Node) -> dict[str, Any]:
    ns = sys.argv[1].rstrip('/') if len(sys.argv) > 1 else ''
    latest: list[Odometry] = []
    node.create_subscription(Odometry, f'{ns}/sim/ground_truth', latest.append,
                             qos_profile_sensor_data)
    pub = node.create_publisher(Twist, f'{ns}/cmd_vel', 10)
    deadline = time.monotonic() + WALL_LIMIT

    def sim_now() -> float:
        stamp = latest[-1].header.stamp
        return stamp.sec + 1e-9 * stamp.nanosec

    def hold(twist: Twist | None, sim_seconds: float) -> Odometry:
        """Publish ``twist`` at 20 Hz wall (nothing if None) for ``sim_seconds`` of sim time."""
        end = sim_now() + sim_seconds
        next_pub = 0.0
        while sim_now() < end and time.monotonic() < deadline:
            if twist is not None and time.monotonic() >= next_pub:
                pub.publish(twist)
                next_pub = time.monotonic() + 0.05
            rclpy.spin_once(node, timeout_sec=0.02)
        return latest[-1]

    def settle(stop: Twist, label: str) -> dict[str, float]:
        """Zero command for 3 s ('k' in teleop_twist_keyboard), then none for 2 s (key released);
        the motion during the last 2 s."""
        stopped = hold(stop, 3.0)
        rest = hold(None, 2.0)
        dyaw = yaw_of(rest) - yaw_of(stopped)
        return {f'stop_{label}_m': math.hypot(
                    rest.pose.pose.position.x - stopped.pose.pose.position.x,
                    rest.pose.pose.position.y - stopped.pose.pose.position.y),
                f'stop_{label}_yaw_rad': math.atan2(math.sin(dyaw), math.cos(dyaw))}

    while not latest and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    report: dict[str, Any] = {}
    stop = Twist()
    start = hold(stop, 1.0)
    forward = Twist()
    forward.linear.x = 0.06
    wall = time.monotonic()
    walked = hold(forward, 5.0)
    report['walk_wall_s'] = time.monotonic() - wall
    dx = walked.pose.pose.position.x - start.pose.pose.position.x
    dy = walked.pose.pose.position.y - start.pose.pose.position.y
    heading = yaw_of(start)
    report['walk_forward_m'] = math.cos(heading) * dx + math.sin(heading) * dy
    report['walk_lateral_m'] = -math.sin(heading) * dx + math.cos(heading) * dy
    report.update(settle(stop, 'after_walk'))
    before_turn = latest[-1]
    turn = Twist()
    turn.angular.z = 0.3
    turned = hold(turn, 5.0)
    dyaw = yaw_of(turned) - yaw_of(before_turn)
    report['turn_yaw_rad'] = math.atan2(math.sin(dyaw), math.cos(dyaw))
    report.update(settle(stop, 'after_turn'))
    report['sim_seconds'] = sim_now()
    report['z_m'] = [m.pose.pose.position.z for m in (start, walked, before_turn, turned,
                                                        latest[-1])]
    return report


if __name__ == '__main__':
    sys.exit(run_client('teleop_twist_keyboard', drive))
