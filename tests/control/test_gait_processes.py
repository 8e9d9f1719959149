"""``imu_fusion`` and ``gait_planner`` as installed executables, over DDS between processes."""

from __future__ import annotations

import math
import subprocess

import numpy as np
import pytest

from myrmex_bringup.env import find_executable, node_env
from myrmex_bringup.graph import NodeLaunch
from myrmex_kinematics.quaternion import quat_from_euler, quat_to_matrix, tilt_between

pytestmark = pytest.mark.integration

FUSION = NodeLaunch('myrmex_control', 'imu_fusion', 'imu_fusion', ('imu_fusion.yaml',))
GAIT = NodeLaunch('myrmex_control', 'gait_planner', 'gait_planner', ('gait_planner.yaml',))


def test_fusion_and_gait_processes_answer_their_inputs(launch_nodes, rclpy_context):
    from geometry_msgs.msg import Twist, TwistStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from sensor_msgs.msg import Imu, JointState

    graph = launch_nodes([FUSION, GAIT], wait_topics=['imu/data', 'gait/swing_targets',
                                                      'gait/body_twist'])
    probe = rclpy_context.node('process_probe')
    reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    fused, swings, twists = [], [], []
    probe.create_subscription(Imu, 'imu/data', fused.append, reliable)
    probe.create_subscription(JointState, 'gait/swing_targets', swings.append, reliable)
    probe.create_subscription(TwistStamped, 'gait/body_twist', twists.append, reliable)
    pub_raw = probe.create_publisher(Imu, 'imu/data_raw', qos_profile_sensor_data)
    pub_cmd = probe.create_publisher(Twist, 'cmd_vel', reliable)
    assert rclpy_context.spin_until(lambda: pub_raw.get_subscription_count() > 0
                                    and pub_cmd.get_subscription_count() > 0, timeout=20.0)
    q_true = quat_from_euler(math.radians(-6.0), math.radians(9.0), 0.0)
    accel = quat_to_matrix(q_true).T @ [0.0, 0.0, 9.80665]
    t0 = 50.0
    for k in range(150):  # 1.5 s of samples, paced at about 100 Hz
        raw = Imu()
        t = t0 + 0.01 * k
        raw.header.stamp.sec, raw.header.stamp.nanosec = int(t), round((t % 1.0) * 1e9)
        raw.header.frame_id = 'imu_link'
        raw.linear_acceleration.x, raw.linear_acceleration.y, raw.linear_acceleration.z = (
            float(x) for x in accel)
        raw.orientation_covariance[0] = -1.0
        pub_raw.publish(raw)
        cmd = Twist()
        cmd.linear.x = 0.04
        pub_cmd.publish(cmd)
        rclpy_context.spin_for(0.01)
    assert rclpy_context.spin_until(lambda: len(fused) > 50, timeout=10.0), graph.log

    def walking_seen() -> bool:
        cmd = Twist()
        cmd.linear.x = 0.04
        pub_cmd.publish(cmd)
        return any(m.name for m in swings)

    assert rclpy_context.spin_until(walking_seen, timeout=15.0), graph.log
    rclpy_context.spin_for(0.5)
    last = fused[-1]
    q = [last.orientation.x, last.orientation.y, last.orientation.z, last.orientation.w]
    assert math.degrees(tilt_between(q, q_true)) < 0.5
    walking = [m for m in swings if m.name]
    assert walking, graph.log
    legs = {frozenset(int(n[3]) for n in m.name) for m in walking}
    assert legs <= {frozenset({1, 3, 5}), frozenset({2, 4, 6})}
    assert any(abs(m.twist.linear.x - 0.04) < 1e-9 for m in twists)
    assert all(np.isfinite(m.position).all() for m in walking)
    graph.check()


@pytest.mark.parametrize(('executable', 'override', 'message'), [
    ('imu_fusion', 'kp:=-1.0', 'kp'),
    ('gait_planner', 'tripod_duty_factor:=0.3', 'tripod_duty_factor'),
])
def test_invalid_parameters_end_the_process_non_zero_with_a_reason(ros_domain, executable,
                                                                   override, message):
    command = [str(find_executable('myrmex_control', executable)), '--ros-args', '-p',
               override]
    result = subprocess.run(command, env=node_env(ros_domain), capture_output=True, text=True,
                            timeout=60, check=False)
    assert result.returncode != 0
    output = result.stdout + result.stderr
    assert 'cannot start' in output and message in output, output
    assert 'Traceback' not in output


def test_with_tick_source_joint_states_the_planner_ticks_every_period_of_sample_stamps(
        launch_nodes, rclpy_context):
    """tick_source joint_states: one tick on the first sample at least 1 / rate (20 ms) after
    the last, stamped with that sample's stamp, even when the samples come in a burst."""
    from dataclasses import replace

    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    gait = replace(GAIT, parameters={'tick_source': 'joint_states'})
    graph = launch_nodes([gait])
    probe = rclpy_context.node('tick_probe')
    stamps: list[float] = []
    probe.create_subscription(
        JointState, 'gait/swing_targets',
        lambda m: stamps.append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec),
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    pub = probe.create_publisher(JointState, 'joint_states', qos_profile_sensor_data)

    def sample(t_ns: int) -> JointState:
        msg = JointState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        return msg

    # Discovery matches the two ends of each topic at different moments, and best-effort
    # samples sent before the planner has matched are lost: feed samples until an output
    # has come back through both topics.
    # Stamps near the node clock (the planner refuses samples outside the time rule), on a
    # 10 ms grid in integer nanoseconds.
    ms10 = 10_000_000

    def now_ns() -> int:
        return probe.get_clock().now().nanoseconds // ms10 * ms10

    assert rclpy_context.spin_until(lambda: pub.get_subscription_count() > 0, timeout=20.0)
    k = 0
    base = now_ns()
    while not stamps and k < 2000:
        pub.publish(sample(base + ms10 * k))
        rclpy_context.spin_for(0.01)
        k += 1
    assert stamps, graph.log
    t0_ns = max(now_ns(), base + ms10 * k) + 5 * ms10
    t0 = t0_ns * 1e-9
    for burst in range(6):  # bursts of eight 10 ms samples, as after a lockstep stop
        for k in range(8):
            pub.publish(sample(t0_ns + ms10 * (8 * burst + k)))
        rclpy_context.spin_for(0.1)

    def measured() -> list[float]:
        return [s for s in stamps if s >= t0 - 1e-6]

    assert rclpy_context.spin_until(lambda: len(measured()) >= 24, timeout=10.0), graph.log
    ticks = measured()[:24]
    assert ticks[0] == pytest.approx(t0, abs=1e-6)
    np.testing.assert_allclose(np.diff(ticks), 0.02, atol=1e-6)
    graph.check()
