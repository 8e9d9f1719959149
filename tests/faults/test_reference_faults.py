"""Fault matrix, references: posture_controller as a process, fed over DDS by a probe.

The probe plays the rest of the graph: a level, still IMU (``imu/data``), ideal servos
(``joint_states`` = the last ``joint_commands``) and an idle planner. Bad references
(a non-unit or NaN ``body_pose`` quaternion, a 10 m height, a 60 deg tilt), an ``imu/data``
stamped 2e9 s and an IMU that goes silent must never produce a command beyond the joint
limits or the servo speed, must be on ``/diagnostics`` at WARN or worse within 1 s, and OK
must return within 2 s of the fault's end; after the unreachable height the body returns to
the reachable reference.
"""

from __future__ import annotations

import math
import time

from geometry_msgs.msg import PoseStamped, TwistStamped
import numpy as np
import pytest
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState

from myrmex_bringup.graph import NodeLaunch
import myrmex_kinematics as mk
from myrmex_kinematics import JOINT_NAMES, load_model
from myrmex_kinematics.quaternion import quat_from_euler
from support.fault_matrix import DiagLog

pytestmark = pytest.mark.integration
NAME = 'posture_controller'
PERIOD = 0.075


def test_reference_fault_matrix(rclpy_context, launch_nodes):
    model = load_model()
    probe = rclpy_context.node('reference_probe')
    q = {'now': model.q_stand.reshape(18).astype(float).copy()}
    cmds: list[tuple[float, np.ndarray]] = []
    imu_on = {'on': True}

    def on_cmd(msg):
        pos = dict(zip(msg.name, msg.position, strict=True))
        q['now'] = np.array([pos[n] for n in JOINT_NAMES])
        cmds.append((time.monotonic(), q['now'].copy()))

    probe.create_subscription(JointState, 'joint_commands', on_cmd, 10)
    pub_imu = probe.create_publisher(Imu, 'imu/data', qos_profile_sensor_data)
    pub_js = probe.create_publisher(JointState, 'joint_states', qos_profile_sensor_data)
    pub_swing = probe.create_publisher(JointState, 'gait/swing_targets', 10)
    pub_twist = probe.create_publisher(TwistStamped, 'gait/body_twist', 10)
    pub_pose = probe.create_publisher(PoseStamped, 'body_pose', 10)

    def tick():
        stamp = probe.get_clock().now().to_msg()
        if imu_on['on']:
            imu = Imu()
            imu.header.stamp = stamp
            imu.orientation.w = 1.0
            pub_imu.publish(imu)
        js = JointState(name=list(JOINT_NAMES), position=[float(v) for v in q['now']])
        js.header.stamp = stamp
        pub_js.publish(js)
        swing = JointState()
        swing.header.stamp = stamp
        pub_swing.publish(swing)
        twist = TwistStamped()
        twist.header.stamp = stamp
        pub_twist.publish(twist)

    probe.create_timer(0.02, tick)
    diags = DiagLog((NAME,))
    diags.subscribe(probe)
    launch_nodes([NodeLaunch('myrmex_control', 'posture_controller', 'posture_controller',
                             ('posture_controller.yaml',),
                             {'imu_timeout': 0.3, 'joint_states_timeout': 0.3})],
                 wait_topics=['joint_commands'])
    assert rclpy_context.spin_until(lambda: diags.level(NAME) == 0, 15.0), diags.entries[-3:]

    def pose(height=0.1, quat=(0.0, 0.0, 0.0, 1.0)):
        msg = PoseStamped()
        msg.header.stamp = probe.get_clock().now().to_msg()
        msg.pose.position.z = height
        (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
         msg.pose.orientation.w) = quat
        return msg

    def phase(label, bad, fault_s=1.0, after=None):
        start = time.monotonic()
        bad()
        rclpy_context.spin_for(fault_s)
        if after is not None:
            after()
        end = time.monotonic()
        rclpy_context.spin_for(2.5)
        row = diags.phase(NAME, label, start, end, time.monotonic())
        seen = diags.since(NAME, start)
        assert row['detect_s'] <= 1.0 and row['worst'] >= 1, (label, row, seen)
        assert row['recover_s'] <= 2.0, (label, row, seen)
        return start, end

    level = (0.0, 0.0, 0.0, 1.0)
    s, e = phase('body_pose quaternion of norm 1.3',
                 lambda: pub_pose.publish(pose(quat=(0.3, 0.0, 0.0, 1.264))))
    moved = [np.abs(c - model.q_stand.reshape(18)).max() for t, c in cmds if s <= t]
    assert max(moved) < 0.01, max(moved)  # used as it is, it tilted the body by 28-30 deg
    phase('body_pose quaternion NaN', lambda: pub_pose.publish(pose(quat=(math.nan,) * 4)))
    phase('imu/data stamped 2e9 s', lambda: pub_imu.publish(_imu_at(2e9)))
    phase('imu/data silent 1 s', lambda: imu_on.update(on=False),
          after=lambda: imu_on.update(on=True))
    s, e = phase('body_pose height 10 m', lambda: pub_pose.publish(pose(height=10.0)),
                 fault_s=1.5, after=lambda: pub_pose.publish(pose(height=0.1, quat=level)))
    phase('body_pose tilt 60 deg', lambda: pub_pose.publish(
        pose(quat=tuple(float(v) for v in quat_from_euler(1.05, 0.0, 0.0)))),
        fault_s=1.0, after=lambda: pub_pose.publish(pose(height=0.1, quat=level)))
    rclpy_context.spin_for(2.0)

    # No command beyond the joint limits or the servo speed, ever.
    qs = np.array([c for _, c in cmds])
    lo, hi = model.q_lower.reshape(18), model.q_upper.reshape(18)
    assert np.all(qs >= lo - 1e-9) and np.all(qs <= hi + 1e-9)
    steps = np.abs(np.diff(qs, axis=0)).max()
    assert steps <= model.max_joint_speed * PERIOD + 1e-9, steps
    # The body came back to the reachable reference: 0.1 m, level.
    feet = np.asarray(mk.fk(model, qs[-1].reshape(6, 3)))
    assert -feet[:, 2].mean() == pytest.approx(0.1, abs=0.005)


def _imu_at(stamp_s):
    msg = Imu()
    msg.header.stamp.sec = int(stamp_s)
    msg.orientation.x, msg.orientation.w = 0.5, math.sqrt(0.75)  # 60 deg of roll
    return msg
