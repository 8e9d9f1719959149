"""``imu_fusion`` while the whole graph walks in the simulator, against ground truth.

Real parts only: ``sim`` (pybullet, in lockstep with the posture controller, paced at real
time as the experiments run it), ``imu_fusion``, ``gait_planner``, ``posture_controller``
and ``description_publisher`` as processes over DDS. The probe commands 0.06 m/s on
``cmd_vel`` and compares ``imu/data`` with ``sim/ground_truth`` sample by sample (matched
on header stamps) from 2 s after the first command.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np
import pytest

from myrmex_bringup.graph import build_graph
from myrmex_kinematics.quaternion import tilt_between

pytestmark = [pytest.mark.integration, pytest.mark.slow]
LOG = logging.getLogger(__name__)
SIM = {'lockstep': True, 'real_time': True, 'real_time_factor': 1.0}


def _stamp(header) -> float:
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


def test_tilt_error_while_walking(launch_nodes, rclpy_context):
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu

    graph = launch_nodes(build_graph('sim', overrides={'sim': SIM}),
                         wait_topics=['imu/data', 'sim/ground_truth', 'gait/body_twist',
                                      'joint_commands'], timeout=90.0)
    probe = rclpy_context.node('walk_probe')
    deep = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
    truth: dict[int, tuple[list[float], float]] = {}
    est: list[tuple[float, list[float]]] = []

    def on_truth(m) -> None:
        o = m.pose.pose.orientation
        truth[round(_stamp(m.header) * 1000)] = ([o.x, o.y, o.z, o.w], m.pose.pose.position.x)

    probe.create_subscription(Odometry, 'sim/ground_truth', on_truth, deep)
    probe.create_subscription(Imu, 'imu/data', lambda m: est.append((_stamp(m.header), [
        m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w])), deep)
    pub = probe.create_publisher(Twist, 'cmd_vel', 10)
    assert rclpy_context.spin_until(lambda: len(est) > 100, timeout=60.0), graph.log[-3000:]
    rclpy_context.spin_for(2.0)
    t_start = est[-1][0]
    cmd = Twist()
    cmd.linear.x = 0.06
    deadline = time.monotonic() + 120.0
    while est[-1][0] < t_start + 14.0 and time.monotonic() < deadline:
        pub.publish(cmd)
        rclpy_context.spin_for(0.1)
    graph.check()

    errors, xs = [], []
    for t, q in est:
        sample = truth.get(round(t * 1000))
        if sample is not None and t > t_start + 2.0:
            errors.append(math.degrees(tilt_between(q, sample[0])))
            xs.append(sample[1])
    err = np.array(errors)
    assert len(err) > 500, (len(err), est[-1][0] - t_start)
    rms = float(np.sqrt(np.mean(err ** 2)))
    walked = xs[-1] - xs[0]
    summary = (f'walking tilt error RMS {rms:.3f} deg, max {err.max():.3f} deg over '
               f'{len(err)} samples; walked {walked:.3f} m')
    LOG.info(summary)
    assert walked > 0.05, summary  # it is a walk
    assert rms <= 1.0, summary
