"""A stock rclpy script: ``cmd_vel`` at 0.06 m/s for a span of wall time, as a user would.

Publishes geometry_msgs/Twist on ``cmd_vel`` at 20 Hz (teleop_twist_keyboard's habit) for
``WALK`` wall seconds, then zero for ``STOP`` wall seconds, and watches ``sim/ground_truth``
(nav_msgs/Odometry: the sim's time and the true pose), ``sim/foot_contacts`` (the normal force
on each foot, in ``effort``) and ``/diagnostics`` (the simulator's status). Imports rclpy and
standard message packages only.

Run as ``python cmd_vel_wall_client.py WALK STOP [NAMESPACE]``; writes one JSON report on
stdout: per ground-truth sample while walking, (wall time, sim time, x, y); the contact
forces at the end; the simulator's last status.
"""

from __future__ import annotations

from pathlib import Path
import sys
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
import rclpy
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from support.stock import run_client  # stock itself (tests/support/stock.py)

SPEED = 0.06
WAIT_LIMIT = 120.0


def walk_and_stop(node: Node) -> dict[str, Any]:
    walk, stop = float(sys.argv[1]), float(sys.argv[2])
    ns = sys.argv[3].rstrip('/') if len(sys.argv) > 3 else ''
    samples: list[tuple[float, float, float, float]] = []
    contacts: list[list[float]] = []
    sim_status: dict[str, Any] = {}

    def on_truth(msg: Odometry) -> None:
        stamp = msg.header.stamp
        p = msg.pose.pose.position
        samples.append((time.monotonic(), stamp.sec + 1e-9 * stamp.nanosec, p.x, p.y))

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.endswith(': simulator'):
                sim_status.update(level=int.from_bytes(status.level, 'little')
                                  if isinstance(status.level, bytes) else int(status.level),
                                  message=status.message,
                                  values={kv.key: kv.value for kv in status.values})
                sim_status.setdefault('messages', []).append(status.message)

    node.create_subscription(Odometry, f'{ns}/sim/ground_truth', on_truth,
                             qos_profile_sensor_data)
    node.create_subscription(JointState, f'{ns}/sim/foot_contacts',
                             lambda m: contacts.append(list(m.effort)), qos_profile_sensor_data)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
    pub = node.create_publisher(Twist, f'{ns}/cmd_vel', 10)
    deadline = time.monotonic() + WAIT_LIMIT

    def publish_for(twist: Twist, seconds: float) -> None:
        end = time.monotonic() + seconds
        next_pub = 0.0
        while time.monotonic() < end:
            if time.monotonic() >= next_pub:
                pub.publish(twist)
                next_pub = time.monotonic() + 0.05
            rclpy.spin_once(node, timeout_sec=0.02)

    while (not samples or pub.get_subscription_count() == 0) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    publish_for(Twist(), 1.0)
    forward = Twist()
    forward.linear.x = SPEED
    first = len(samples)
    publish_for(forward, walk)
    walked = samples[first:]
    publish_for(Twist(), stop)
    return {'walk': walked, 'contacts': contacts[-1] if contacts else [],
            'sim_status': sim_status}


if __name__ == '__main__':
    sys.exit(run_client('cmd_vel_wall', walk_and_stop))
