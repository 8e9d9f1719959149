"""``imu_fusion`` against pybullet ground truth: the robot on the Fig. 10 tilting platform.

Real parts only: the ``sim`` process (pybullet, noisy and biased IMU model) and the
``imu_fusion`` process talk over DDS; the probe compares ``imu/data`` with
``sim/ground_truth`` sample by sample (matched on header stamps). The platform pitches to
+-20 deg and rolls to +-10 deg at 10 deg/s with 2 s holds, so the run has both static tilts
and motion.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from myrmex_control.bringup.graph import NodeLaunch, build_graph
from myrmex_control.quaternion import quat_to_euler, tilt_between

pytestmark = pytest.mark.integration

FUSION = NodeLaunch('myrmex_control', 'imu_fusion', 'imu_fusion', ('imu_fusion.yaml',),
                    {'use_sim_time': True})


def _stamp(header) -> float:
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


def test_tilt_error_on_the_tilting_platform(launch_nodes, rclpy_context):
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu

    nodes = [*build_graph('sim', scenario='platform6', control=False), FUSION]
    graph = launch_nodes(nodes, wait_topics=['imu/data', 'sim/ground_truth'], timeout=60.0)
    probe = rclpy_context.node('fusion_truth_probe')
    deep = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
    truth: dict[int, list[float]] = {}
    est: list[tuple[float, list[float]]] = []

    def on_truth(m) -> None:
        o = m.pose.pose.orientation
        truth[round(_stamp(m.header) * 1000)] = [o.x, o.y, o.z, o.w]

    def on_est(m) -> None:
        o = m.orientation
        est.append((_stamp(m.header), [o.x, o.y, o.z, o.w]))

    probe.create_subscription(Odometry, 'sim/ground_truth', on_truth, deep)
    probe.create_subscription(Imu, 'imu/data', on_est, deep)
    # the Fig. 10 profile lasts 2 + 6 x (slew + 2 s hold) = about 32 s of sim time
    assert rclpy_context.spin_until(lambda: bool(est) and est[-1][0] > 33.0, timeout=150.0), (
        f'sim time reached {est[-1][0] if est else None}\n{graph.log[-2000:]}')
    graph.check()

    rows = []
    for t, q in est:
        q_true = truth.get(round(t * 1000))
        if q_true is not None and t > 1.0:
            rows.append((t, math.degrees(tilt_between(q, q_true)),
                         *np.degrees(quat_to_euler(q_true)[:2])))
    data = np.array(rows)
    assert len(data) > 1500, len(data)
    t, err, roll, pitch = data.T
    rate = np.abs(np.gradient(np.hypot(roll, pitch), t))
    static = rate < 0.05  # deg/s: holds at 0, +-20 deg pitch and +-10 deg roll
    moving = rate > 2.0
    assert np.max(np.hypot(roll, pitch)[static]) > 15.0  # the holds include the big tilts
    static_max = float(np.max(err[static]))
    moving_rms = float(np.sqrt(np.mean(err[moving] ** 2)))
    summary = (f'static tilt error max {static_max:.3f} deg (n={static.sum()}), '
               f'moving RMS {moving_rms:.3f} deg (n={moving.sum()}), max {err.max():.3f} deg')
    assert static_max <= 0.5, summary
    assert moving_rms <= 1.0, summary
