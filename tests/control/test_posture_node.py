"""posture_controller node in-process over real rclpy: wiring, stamps, tick inputs, parameters."""

from __future__ import annotations

import math

import pytest

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import TwistStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from myrmex_control.nodes.posture_node import PostureControllerNode  # noqa: E402
from myrmex_control.posture_types import JOINT_NAMES  # noqa: E402
from myrmex_kinematics import load_model  # noqa: E402
from myrmex_ros_util.params import ParameterConfigError  # noqa: E402

MODEL = load_model()
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def test_commands_all_joints_stamped_with_the_tick_and_reports_inputs(rclpy_context) -> None:
    node = rclpy_context.add(PostureControllerNode(
        context=rclpy_context.context,
        parameter_overrides=[Parameter('period', value=0.02)]))
    probe = rclpy_context.node('probe')
    cmds: list[JointState] = []
    ticks: list[DiagnosticStatus] = []
    margins: list[float] = []
    probe.create_subscription(JointState, 'joint_commands', cmds.append, RELIABLE)
    probe.create_subscription(DiagnosticStatus, 'posture/tick_inputs', ticks.append, RELIABLE)
    probe.create_subscription(Float64, 'posture/stability_margin',
                              lambda m: margins.append(m.data), RELIABLE)
    pub_imu = probe.create_publisher(Imu, 'imu/data', RELIABLE)
    pub_js = probe.create_publisher(JointState, 'joint_states', RELIABLE)
    pub_swing = probe.create_publisher(JointState, 'gait/swing_targets', RELIABLE)
    pub_tw = probe.create_publisher(TwistStamped, 'gait/body_twist', RELIABLE)

    def feed() -> None:
        now = probe.get_clock().now().to_msg()
        imu = Imu()
        imu.header.stamp = now
        imu.orientation.w = 1.0
        pub_imu.publish(imu)
        js = JointState()
        js.header.stamp = now
        js.name = list(JOINT_NAMES)
        js.position = [float(x) for x in MODEL.q_stand.reshape(18)]
        pub_js.publish(js)
        sw = JointState()
        sw.header.stamp = now
        sw.name = ['leg2_thigh', 'leg2_femur', 'leg2_tibia']
        sw.position = [0.0, -0.8, 1.9]
        pub_swing.publish(sw)
        tw = TwistStamped()
        tw.header.stamp = now
        pub_tw.publish(tw)

    timer = probe.create_timer(0.01, feed)
    assert rclpy_context.spin_until(lambda: len(cmds) >= 5 and len(margins) >= 3, 10.0)
    probe.destroy_timer(timer)
    cmd = cmds[-1]
    assert list(cmd.name) == list(JOINT_NAMES)
    assert len(cmd.position) == 18 and len(cmd.velocity) == 18
    assert cmd.position[4] == pytest.approx(-0.8)  # leg2_femur follows the swing target
    assert all(math.isfinite(m) and m > 0 for m in margins)
    rclpy_context.spin_for(0.2)
    tick_ns = {int(t.message) for t in ticks}
    stamps_ns = {c.header.stamp.sec * 10**9 + c.header.stamp.nanosec for c in cmds[:5]}
    assert stamps_ns <= tick_ns  # every command carries the stamp of its tick
    last = {kv.key: kv.value for kv in ticks[-1].values}
    assert set(last) == {'imu', 'joint_states', 'swing_targets', 'body_twist', 'body_pose'}
    assert last['body_pose'] == 'none' and last['imu'].isdigit()
    assert node.get_parameter('k_roll').value == 0.5


def test_holds_and_publishes_nothing_without_inputs(rclpy_context) -> None:
    rclpy_context.add(PostureControllerNode(
        context=rclpy_context.context, parameter_overrides=[Parameter('period', value=0.02)]))
    probe = rclpy_context.node('probe')
    cmds: list[JointState] = []
    ticks: list[DiagnosticStatus] = []
    probe.create_subscription(JointState, 'joint_commands', cmds.append, RELIABLE)
    probe.create_subscription(DiagnosticStatus, 'posture/tick_inputs', ticks.append, RELIABLE)
    assert rclpy_context.spin_until(lambda: len(ticks) >= 3, 10.0)
    assert cmds == []


def test_invalid_parameters_are_refused_naming_them(rclpy_context) -> None:
    with pytest.raises(ParameterConfigError, match=r"wbk_form: 'fast' is not one of"):
        PostureControllerNode(context=rclpy_context.context,
                              parameter_overrides=[Parameter('wbk_form', value='fast')])
    node = rclpy_context.add(PostureControllerNode(context=rclpy_context.context))
    result = node.set_parameters([Parameter('k_roll', value=1.4)])[0]
    assert not result.successful
    assert 'k_roll: 1.4 x period' in result.reason
    assert node.set_parameters([Parameter('k_roll', value=0.3)])[0].successful
    assert node._core.config.k_roll == 0.3
