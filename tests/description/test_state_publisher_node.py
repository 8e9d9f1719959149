"""The TF tree from the real nodes over DDS: description_publisher, state_publisher and
leg_odometry as processes, joint_states and imu/data from this test, transforms checked
against myrmex_kinematics FK."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from myrmex_bringup.graph import NodeLaunch
from myrmex_description.tf_tree import Transform, chain_pose
import myrmex_kinematics as mk

pytestmark = pytest.mark.integration
MODEL = mk.load_model()
URDF_LINKS = ['base_link'] + [f'leg{i}_{s}' for i in range(1, 7)
                              for s in ('coxa', 'femur', 'tibia', 'foot')]


def core(msg: Any) -> list[Transform]:
    out = []
    for t in msg.transforms:
        tr, q = t.transform.translation, t.transform.rotation
        out.append(Transform(t.header.frame_id, t.child_frame_id, np.array([tr.x, tr.y, tr.z]),
                             np.array([q.x, q.y, q.z, q.w])))
    return out


def stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def test_tf_tree_over_dds_equals_fk(launch_nodes: Any, rclpy_context: Any) -> None:
    from builtin_interfaces.msg import Time
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu, JointState
    from tf2_msgs.msg import TFMessage

    launch_nodes([
        NodeLaunch('myrmex_description', 'description_publisher', 'description_publisher'),
        NodeLaunch('myrmex_description', 'state_publisher', 'state_publisher',
                   ('state_publisher.yaml',)),
        NodeLaunch('myrmex_control', 'leg_odometry', 'leg_odometry', ('leg_odometry.yaml',)),
    ], wait_topics=['tf_static', 'tf', 'odom'])
    probe = rclpy_context.node('tf_probe')
    static: list[Any] = []
    moving: list[Any] = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    probe.create_subscription(TFMessage, 'tf_static', static.append, latched)
    probe.create_subscription(TFMessage, 'tf', moving.append,
                              QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    pub_js = probe.create_publisher(JointState, 'joint_states', 10)
    pub_imu = probe.create_publisher(Imu, 'imu/data', 10)
    assert rclpy_context.spin_until(lambda: static, timeout=20.0), 'no tf_static'

    # Wait until both subscriptions of the nodes have matched our publishers.
    assert rclpy_context.spin_until(
        lambda: pub_js.get_subscription_count() >= 2 and pub_imu.get_subscription_count() >= 1,
        timeout=20.0)
    rng = np.random.default_rng(19)
    sent: dict[int, np.ndarray] = {}
    for k in range(40):
        q = rng.uniform(MODEL.q_lower, MODEL.q_upper)
        stamp = Time(sec=100 + k // 10, nanosec=(k % 10) * 100_000_000)
        imu = Imu()
        imu.header.stamp = stamp
        imu.orientation.w = 1.0
        pub_imu.publish(imu)
        rclpy_context.spin_for(0.02)
        js = JointState(name=list(mk.JOINT_NAMES), position=[float(v) for v in q.ravel()])
        js.header.stamp = stamp
        pub_js.publish(js)
        sent[stamp.sec * 1_000_000_000 + stamp.nanosec] = q
        rclpy_context.spin_for(0.05)
    bad = JointState(name=list(mk.JOINT_NAMES), position=[math.nan] * 18)
    bad.header.stamp = Time(sec=200)
    pub_js.publish(bad)

    def joint_tf() -> list[Any]:
        return [m for m in moving if m.transforms and m.transforms[0].header.frame_id != 'odom']

    rclpy_context.spin_until(lambda: len(joint_tf()) >= len(sent), timeout=20.0)
    rclpy_context.spin_for(1.0)
    joint_msgs = joint_tf()
    odom_msgs = [m for m in moving if m.transforms and m.transforms[0].header.frame_id == 'odom']
    # joint_states is heard best effort (the sensor-data profile): on loopback nothing is lost.
    assert len(joint_msgs) == len(sent), f'{len(joint_msgs)} tf messages for {len(sent)} samples'
    assert odom_msgs, 'no odom -> base_link on tf'
    assert all(stamp_ns(m.transforms[0].header) in sent for m in joint_msgs)  # NaN refused

    static_tf = [t for m in static for t in core(m)]
    worst = 0.0
    for m in joint_msgs:
        q = sent[stamp_ns(m.transforms[0].header)]
        assert {t.header.stamp.sec for t in m.transforms} == {m.transforms[0].header.stamp.sec}
        tree = static_tf + core(m) + core(odom_msgs[-1])
        feet = mk.fk(MODEL, q)
        for link in URDF_LINKS:
            chain_pose(tree, 'odom', link)  # every URDF link is reachable from odom
        for i in range(6):
            _, p = chain_pose(tree, 'base_link', f'leg{i + 1}_foot')
            worst = max(worst, float(np.max(np.abs(p - feet[i]))))
    assert worst < 1e-9, f'worst foot error {worst:.3e} m'
