"""``imu_fusion`` against pybullet ground truth: the robot on the Fig. 10 tilting platform.

Real parts only: the ``sim`` process (pybullet, noisy and biased IMU model) and the
``imu_fusion`` process talk over DDS; the probe compares ``imu/data`` with
``sim/ground_truth`` sample by sample (matched on header stamps). The sim runs in lockstep
with the probe as its controller: at every 0.25 s stop the probe sends the (constant)
standing joint command only once ``imu_fusion`` has answered every IMU sample up to the stop,
so the result does not depend on how loaded the machine is (a process starved of CPU for
half a second would otherwise lose gyro samples, which no filter can make up for). The
platform pitches to +-20 deg and rolls to +-10 deg at 10 deg/s with 1.5 s holds, so the run
has both static tilts and motion.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

from myrmex_bringup.graph import NodeLaunch, build_graph
from myrmex_kinematics.quaternion import angle_between, quat_to_euler, tilt_between
from myrmex_sim.sim import MAG_FIELD_WORLD

pytestmark = pytest.mark.integration
LOG = logging.getLogger(__name__)

DECLINATION = math.atan2(MAG_FIELD_WORLD[0], MAG_FIELD_WORLD[1])  # the sim's default field
FUSION = NodeLaunch('myrmex_control', 'imu_fusion', 'imu_fusion', ('imu_fusion.yaml',),
                    {'use_sim_time': True, 'declination': DECLINATION})


def _stamp(header) -> float:
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


def test_tilt_error_on_the_tilting_platform(launch_nodes, rclpy_context):
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState

    from myrmex_kinematics import JOINT_NAMES, load_model

    sim = {'lockstep': True, 'lockstep_period': 0.25, 'lockstep_timeout': 30.0,
           'platform_hold': 1.5}
    nodes = [*build_graph('sim', scenario='platform6', control=False,
                          overrides={'sim': sim}), FUSION]
    graph = launch_nodes(nodes, wait_topics=['imu/data_raw', 'sim/ground_truth', '/clock'],
                         timeout=60.0)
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
    pub_cmd = probe.create_publisher(JointState, 'joint_commands', deep)
    stand = [float(x) for x in load_model().q_stand.reshape(18)]
    sent = [-1.0]

    def on_clock(m) -> None:
        t_stop = m.clock.sec + 1e-9 * m.clock.nanosec
        caught_up = t_stop < 0.02 or (est and est[-1][0] >= t_stop - 0.0101)
        if caught_up and t_stop > sent[0]:
            cmd = JointState(name=list(JOINT_NAMES), position=stand)
            cmd.header.stamp = m.clock
            pub_cmd.publish(cmd)
            sent[0] = t_stop

    probe.create_subscription(Clock, '/clock', on_clock, deep)
    # the Fig. 10 profile lasts 2 s + 12 s of slews at 10 deg/s + 6 holds of 1.5 s = 23 s
    assert rclpy_context.spin_until(lambda: bool(est) and est[-1][0] > 24.0, timeout=200.0), (
        f'sim time reached {est[-1][0] if est else None}\n{graph.log[-2000:]}')
    graph.check()

    rows = []
    for t, q in est:
        q_true = truth.get(round(t * 1000))
        if q_true is not None and t > 1.0:
            rows.append((t, math.degrees(tilt_between(q, q_true)),
                         *np.degrees(quat_to_euler(q_true)[:2]),
                         math.degrees(angle_between(q, q_true))))
    data = np.array(rows)
    assert len(data) > 1500, len(data)
    gaps = int(np.sum(np.diff(data[:, 0]) > 0.015))
    t, err, roll, pitch, full = data.T
    rate = np.abs(np.gradient(np.hypot(roll, pitch), t))
    static = rate < 0.05  # deg/s: holds at 0, +-20 deg pitch and +-10 deg roll
    moving = rate > 2.0
    assert np.max(np.hypot(roll, pitch)[static]) > 15.0  # the holds include the big tilts
    static_max = float(np.max(err[static]))
    moving_rms = float(np.sqrt(np.mean(err[moving] ** 2)))
    summary = (f'static tilt error max {static_max:.3f} deg (n={static.sum()}), '
               f'moving RMS {moving_rms:.3f} deg (n={moving.sum()}), max {err.max():.3f} deg, '
               f'{gaps} gaps in imu/data; full attitude error (with heading) median '
               f'{np.median(full):.2f} deg, max {full.max():.2f} deg')
    LOG.info(summary)
    assert static_max <= 0.5, summary
    assert moving_rms <= 1.0, summary
    # the heading carries the sim's hard-iron offsets (10 mG sigma against a 177 mG horizontal
    # field); a frame or declination mistake would show tens of degrees
    assert np.median(full) < 8.0, summary
