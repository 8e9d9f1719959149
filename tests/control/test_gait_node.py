"""``gait_planner`` over real rclpy: in-process on a private context, and as its executable."""

from __future__ import annotations

import math
import time

import pytest
from rclpy.parameter import Parameter

from myrmex_kinematics import JOINT_NAMES, load_model

MODEL = load_model()


@pytest.fixture
def gait(rclpy_context):
    from geometry_msgs.msg import Twist, TwistStamped
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    from myrmex_control.nodes.gait_node import GaitPlannerNode

    node = rclpy_context.add(GaitPlannerNode(context=rclpy_context.context, parameter_overrides=[
        Parameter('cycle_time', value=0.6), Parameter('cmd_timeout', value=0.2)]))
    probe = rclpy_context.node('gait_probe')
    got = {'swing': [], 'twist': []}
    probe.create_subscription(JointState, 'gait/swing_targets', got['swing'].append, 100)
    probe.create_subscription(TwistStamped, 'gait/body_twist', got['twist'].append, 100)
    pub_cmd = probe.create_publisher(Twist, 'cmd_vel', 10)
    pub_js = probe.create_publisher(JointState, 'joint_states', qos_profile_sensor_data)
    assert rclpy_context.spin_until(lambda: pub_cmd.get_subscription_count() > 0
                                    and len(got['twist']) > 0)

    def joint_states():
        msg = JointState(name=list(JOINT_NAMES),
                         position=[float(x) for x in MODEL.q_stand.reshape(18)])
        pub_js.publish(msg)

    def command(vx=0.0, vy=0.0, wz=0.0):
        msg = Twist()
        msg.linear.x, msg.linear.y, msg.angular.z = vx, vy, wz
        pub_cmd.publish(msg)

    return node, got, command, joint_states


def _legs(msg):
    return sorted({int(n[3]) for n in msg.name})


def test_walks_on_a_tripod_and_stops_on_six_legs_when_cmd_vel_goes_stale(rclpy_context, gait):
    node, got, command, joint_states = gait
    assert _legs(got['swing'][-1]) == []  # standing: empty swing targets
    def walk_for(seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            command(vx=0.06)
            joint_states()
            rclpy_context.spin_for(0.02)

    def walking_started() -> bool:
        walk_for(0.02)
        return bool(_legs(got['swing'][-1]))

    assert rclpy_context.spin_until(walking_started, timeout=10.0)
    start = len(got['swing'])
    walk_for(1.2)  # two cycles of 0.6 s
    walking = got['swing'][start:]
    assert len(walking) > 10
    # a tripod in the air (none only in double-support phases, with a duty factor above 0.5)
    assert all(_legs(m) in ([1, 3, 5], [2, 4, 6], []) for m in walking)
    assert {tuple(_legs(m)) for m in walking} >= {(1, 3, 5), (2, 4, 6)}
    msg = next(m for m in reversed(walking) if _legs(m))
    assert len(msg.position) == len(msg.velocity) == 9
    assert all(math.isfinite(x) for x in msg.position)
    twist = got['twist'][-1]
    assert twist.header.frame_id == 'base_link'
    assert twist.twist.linear.x == pytest.approx(0.06)
    # no more commands: after cmd_timeout the robot re-centres its feet and stands
    assert rclpy_context.spin_until(lambda: node._planner.mode.value == 'standing', timeout=5.0)
    rclpy_context.spin_for(0.1)
    assert _legs(got['swing'][-1]) == []
    assert got['twist'][-1].twist.linear.x == 0.0


def test_nan_command_is_refused(rclpy_context, gait):
    node, got, command, _ = gait
    command(vx=math.nan)
    assert rclpy_context.spin_until(lambda: node._rejected == 1)
    rclpy_context.spin_for(0.1)
    assert node._cmd is None
    assert _legs(got['swing'][-1]) == []


def test_runtime_parameters_are_checked(rclpy_context, gait):
    node = gait[0]
    assert node.set_parameters([Parameter('gait', value='wave')])[0].successful
    assert node._planner.config.gait == 'wave'
    bad = node.set_parameters([Parameter('ripple_duty_factor', value=0.5)])[0]
    assert not bad.successful and 'ripple_duty_factor' in bad.reason
    bad = node.set_parameters([Parameter('gait', value='gallop')])[0]
    assert not bad.successful and 'not one of' in bad.reason
    bad = node.set_parameters([Parameter('stride_length', value=0.2)])[0]
    assert not bad.successful and 'stride_length' in bad.reason


def test_invalid_start_parameters_are_refused(rclpy_context):
    from myrmex_control.nodes.gait_node import GaitPlannerNode
    from myrmex_ros_util.params import ParameterConfigError

    with pytest.raises(ParameterConfigError, match=r'wave_duty_factor: .*out of range'):
        GaitPlannerNode(context=rclpy_context.context, parameter_overrides=[
            Parameter('wave_duty_factor', value=0.5)])


def test_joint_state_efforts_reach_the_planner_only_when_every_joint_has_one(rclpy_context,
                                                                             gait):
    """The lift-off wait uses the feet's loads from ``joint_states.effort``; a message whose
    effort list does not match its names (none, as from the HMI bus) gives unknown loads."""
    import numpy as np
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    node, _, _, _ = gait
    q = [float(x) for x in MODEL.q_stand.reshape(18)]
    tau = [0.01 * k for k in range(18)]
    now = node.get_clock().now().to_msg()
    node._on_joint_states(JointState(name=list(JOINT_NAMES), position=q, effort=tau))
    assert np.isnan(node._effort).all()  # unstamped (stamp 0): refused by the time rule
    node._on_joint_states(JointState(header=Header(stamp=now), name=list(JOINT_NAMES),
                                     position=q, effort=tau))
    np.testing.assert_allclose(node._effort.reshape(18), tau)
    node._on_joint_states(JointState(header=Header(stamp=now), name=list(JOINT_NAMES),
                                     position=q, effort=tau[:6]))
    assert np.isnan(node._effort).all()


def test_foot_contacts_are_published_every_tick_from_the_efforts(rclpy_context, gait):
    """Standing on six feet that share the weight (efforts from ``tau = -J^T F``), every foot
    reads its share and the contact code 1; without efforts and without ``joint_commands``
    the estimate is unknown (-1, NaN)."""
    import numpy as np
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    from myrmex_kinematics import jacobian

    node, _, _, _ = gait
    probe = rclpy_context.node('contacts_probe')
    got: list[JointState] = []
    probe.create_subscription(JointState, 'gait/foot_contacts', got.append, 100)
    F = np.zeros((6, 3))
    F[:, 2] = 35.0 / 6
    tau = -np.einsum('lji,lj->li', jacobian(MODEL, MODEL.q_stand), F)
    q = [float(x) for x in MODEL.q_stand.reshape(18)]
    pub = probe.create_publisher(JointState, 'joint_states', 10)

    def loaded() -> bool:
        pub.publish(JointState(header=Header(stamp=node.get_clock().now().to_msg()),
                               name=list(JOINT_NAMES), position=q,
                               effort=[float(x) for x in tau.reshape(18)]))
        return bool(got) and list(got[-1].position) == [1.0] * 6

    assert rclpy_context.spin_until(loaded, timeout=10.0)
    msg = got[-1]
    assert list(msg.name) == [f'leg{i}_foot' for i in range(1, 7)]
    np.testing.assert_allclose(msg.effort, 35.0 / 6, rtol=1e-6)

    def unknown() -> bool:
        pub.publish(JointState(header=Header(stamp=node.get_clock().now().to_msg()),
                               name=list(JOINT_NAMES), position=q))
        return bool(got) and list(got[-1].position) == [-1.0] * 6

    assert rclpy_context.spin_until(unknown, timeout=10.0)
    assert all(math.isnan(x) for x in got[-1].effort)


def test_joint_commands_are_the_tracking_reference_and_partial_ones_are_refused(
        rclpy_context, gait):
    import numpy as np
    from sensor_msgs.msg import JointState

    node, _, _, _ = gait
    q = [float(x) for x in MODEL.q_stand.reshape(18)]
    node._on_joint_commands(JointState(name=list(JOINT_NAMES), position=q,
                                       velocity=[-0.5] * 18))
    assert node._command is not None
    np.testing.assert_allclose(node._command.position, MODEL.q_stand)
    np.testing.assert_allclose(node._command.speed, 0.5)
    node._on_joint_commands(JointState(name=list(JOINT_NAMES[:6]), position=q[:6]))
    assert node._commands_refused == 1
