"""servo_bridge lifecycle states, start-up errors and the emulated hardware graph."""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys

import pytest
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState

from myrmex_bringup import graph
from myrmex_hw.emulator.servo_emulator import ServoEmulator
from myrmex_hw.nodes.servo_bridge_node import ServoBridgeNode

pytestmark = pytest.mark.integration
REPO = Path(__file__).resolve().parents[2]


def bridge(harness, **params):
    overrides = [Parameter(k, value=v) for k, v in {'autostart': False, **params}.items()]
    return harness.add(ServoBridgeNode(context=harness.context, parameter_overrides=overrides))


def test_configure_requires_every_servo(rclpy_context, capfd):
    emu = ServoEmulator('hmi', range(1, 18)).start()  # servo 18 (leg6_tibia) is missing
    try:
        node = bridge(rclpy_context, port=emu.path)
        assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
        assert node.bus is not None and not node.bus.transport.is_open
        err = capfd.readouterr().err
        assert '1 servos do not answer a ping' in err and 'leg6_tibia (id 18)' in err
    finally:
        emu.stop()


def test_configure_fails_on_missing_port(rclpy_context):
    node = bridge(rclpy_context, port='/nonexistent/ttyUSB9')
    assert node.trigger_configure() == TransitionCallbackReturn.FAILURE


def test_transitions(rclpy_context):
    emu = ServoEmulator('dynamixel', range(1, 19)).start()
    try:
        node = bridge(rclpy_context, port=emu.path, protocol='dynamixel', cycle_rate=100.0)
        states: list[JointState] = []
        probe = rclpy_context.node('probe')
        probe.create_subscription(JointState, 'joint_states', states.append,
                                  qos_profile_sensor_data)
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        rclpy_context.spin_for(0.3)
        assert states == []  # configured: port open, no data flow
        assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
        assert rclpy_context.spin_until(lambda: len(states) > 5, 5.0)
        assert len(states[-1].name) == 18
        assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
        rclpy_context.spin_for(0.2)
        frames = emu.frames
        n = len(states)
        rclpy_context.spin_for(0.3)
        assert emu.frames == frames and len(states) == n  # inactive: bus idle
        assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
        assert not node.bus.transport.is_open
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
        assert rclpy_context.spin_until(lambda: len(states) > n + 5, 5.0)
        assert node.trigger_shutdown() == TransitionCallbackReturn.SUCCESS
    finally:
        emu.stop()


def run_bridge(ros_domain, *ros_args):
    exe = REPO / 'ros2_ws/install/myrmex_hw/lib/myrmex_hw/servo_bridge'
    env = {**os.environ, 'ROS_DOMAIN_ID': str(ros_domain)}
    return subprocess.run([sys.executable, str(exe), '--ros-args', *ros_args], env=env,
                          capture_output=True, text=True, timeout=60, check=False)


def test_bad_parameter_exits_nonzero(ros_domain):
    done = run_bridge(ros_domain, '-p', 'protocol:=pwm')
    assert done.returncode == 1
    assert "protocol: 'pwm' is not one of hmi, dynamixel, mock" in done.stderr + done.stdout


def test_autostart_failure_exits_nonzero(ros_domain):
    done = run_bridge(ros_domain, '-p', 'port:=/nonexistent/ttyUSB9')
    assert done.returncode == 1
    assert 'cannot open serial port /nonexistent/ttyUSB9' in done.stderr + done.stdout


def test_emulated_hardware_graph(rclpy_context, launch_nodes):
    """The lead's hardware:=emulated processes: emulators, then bridge and driver on ptys."""
    nodes = graph.build_graph('emulated', '/hwtest', control=False,
                              domain_id=rclpy_context.domain_id)
    probe = rclpy_context.node('probe', namespace='/hwtest')
    states: list[JointState] = []
    imu: list[Imu] = []
    probe.create_subscription(JointState, 'joint_states', states.append,
                              qos_profile_sensor_data)
    probe.create_subscription(Imu, 'imu/data_raw', imu.append, qos_profile_sensor_data)
    launch_nodes(nodes, namespace='/hwtest', wait_topics=['joint_states', 'imu/data_raw'])
    assert rclpy_context.spin_until(lambda: len(states) > 5 and len(imu) > 50, 15.0)
    assert len(states[-1].name) == 18


def test_mock_protocol_follows_commands(rclpy_context):
    from myrmex_hw.calibration import JOINT_NAMES

    node = bridge(rclpy_context, protocol='mock', port='none')
    states: list[JointState] = []
    probe = rclpy_context.node('probe')
    probe.create_subscription(JointState, 'joint_states', states.append,
                              qos_profile_sensor_data)
    pub = probe.create_publisher(JointState, 'joint_commands', 10)
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS

    def there():
        pub.publish(JointState(name=list(JOINT_NAMES), position=[0.2] * 18))
        return bool(states) and all(abs(p - 0.2) < 2e-3 for p in states[-1].position)

    assert rclpy_context.spin_until(there, 10.0)
    assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS


def test_configure_fails_on_bad_robot_description(rclpy_context, capfd):
    node = bridge(rclpy_context, protocol='mock', robot_description_file='/nonexistent.yaml')
    assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
    assert 'configure failed: robot description: cannot read /nonexistent.yaml' in (
        capfd.readouterr().err)
