"""The ``sim`` node over real rclpy and DDS: parameters, topics, command checks, lockstep."""

from __future__ import annotations

import math
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, MagneticField

from myrmex_bringup.graph import NodeLaunch
from myrmex_ros_util.params import ParameterConfigError
from myrmex_sim.robot import JOINT_NAMES, load_robot_info
from myrmex_sim.scenarios import SCENARIOS

pytestmark = pytest.mark.integration


class Probe:
    """A test node that keeps the latest message of every sim output."""

    def __init__(self, harness: Any, namespace: str = '') -> None:
        self.node = harness.node('probe', namespace=namespace)
        self.last: dict[str, Any] = {}
        self.count: dict[str, int] = {}
        sensor = qos_profile_sensor_data
        reliable = QoSProfile(depth=10)
        for topic, kind, qos in (('joint_states', JointState, sensor),
                                 ('imu/data_raw', Imu, sensor),
                                 ('imu/mag', MagneticField, sensor),
                                 ('sim/ground_truth', Odometry, sensor),
                                 ('sim/foot_contacts', JointState, sensor),
                                 ('/clock', Clock, reliable),
                                 ('/diagnostics', DiagnosticArray, reliable)):
            self.node.create_subscription(kind, topic, self._keep(topic), qos)
        self.commands = self.node.create_publisher(JointState, 'joint_commands', reliable)

    def _keep(self, topic: str) -> Any:
        def callback(msg: Any) -> None:
            self.last[topic] = msg
            self.count[topic] = self.count.get(topic, 0) + 1
        return callback

    def clock(self) -> float:
        msg = self.last.get('/clock')
        return -1.0 if msg is None else msg.clock.sec + msg.clock.nanosec * 1e-9

    def diagnostics(self) -> dict[str, str]:
        msg = self.last.get('/diagnostics')
        if msg is None:
            return {}
        return {kv.key: kv.value for kv in msg.status[0].values}

    def command(self, q: np.ndarray, stamp_ns: int = 0, names: Any = None) -> None:
        msg = JointState()
        msg.header.stamp.sec = stamp_ns // 1_000_000_000
        msg.header.stamp.nanosec = stamp_ns % 1_000_000_000
        msg.name = list(names or JOINT_NAMES)
        msg.position = [float(v) for v in q]
        self.commands.publish(msg)


def _sim_node(harness: Any, **params: Any) -> Any:
    from myrmex_sim.nodes.sim_node import SimNode

    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return harness.add(SimNode(context=harness.context, parameter_overrides=overrides))


def test_invalid_start_parameters_raise_naming_them(rclpy_context: Any) -> None:
    from myrmex_sim.nodes.sim_node import SimNode

    with pytest.raises(ParameterConfigError,
                       match=r'joint_state_rate: 300 Hz must divide physics_rate \(400 Hz\)'):
        SimNode(context=rclpy_context.context,
                parameter_overrides=[Parameter('joint_state_rate', value=300)])
    with pytest.raises(ParameterConfigError, match=r"scenario: 'moon' is not one of"):
        SimNode(context=rclpy_context.context,
                parameter_overrides=[Parameter('scenario', value='moon')])


def test_lockstep_waits_for_each_tick_and_reports_timeouts(rclpy_context: Any) -> None:
    h = rclpy_context
    node = _sim_node(h, lockstep=True, lockstep_period=0.05, lockstep_timeout=30.0,
                     noise=False)
    probe = Probe(h)
    q = load_robot_info().q_stand
    # Held at t = 0 until a command for t >= 0 arrives.
    assert h.spin_until(lambda: probe.clock() == 0.0, 10.0)
    h.spin_for(0.3)
    assert probe.clock() == 0.0 and node._sim.t_ns == 0
    for k in range(1, 4):
        probe.command(q, stamp_ns=(k - 1) * 50_000_000)
        assert h.spin_until(lambda k=k: probe.clock() == pytest.approx(0.05 * k), 10.0)
        h.spin_for(0.2)
        assert node._sim.t_ns == k * 50_000_000          # stopped at the next tick
    # A stale command does not release the stop; a timeout does, and is reported.
    probe.command(q, stamp_ns=100_000_000)
    h.spin_for(0.2)
    assert node._sim.t_ns == 150_000_000
    node.set_parameters([Parameter('lockstep_timeout', value=0.2)])
    assert h.spin_until(lambda: node._sim.t_ns > 150_000_000, 10.0)
    assert h.spin_until(lambda: int(probe.diagnostics().get('lockstep_timeouts', 0)) >= 1,
                        10.0)
    status = probe.last['/diagnostics'].status[0]
    assert status.level == status.WARN
    assert probe.count['joint_states'] >= 3 * 5


def test_bad_commands_are_refused_and_never_move_the_robot(rclpy_context: Any) -> None:
    h = rclpy_context
    node = _sim_node(h, noise=False)
    probe = Probe(h)
    assert h.spin_until(lambda: 'joint_states' in probe.last, 10.0)
    targets = node._sim.servos.target.copy()
    q = load_robot_info().q_stand.copy()
    q[0] = math.nan
    probe.command(q)
    probe.command(np.zeros(2), names=['leg1_thigh', 'leg9_femur'])
    assert h.spin_until(lambda: node.rejected == 2, 10.0)
    assert np.array_equal(node._sim.servos.target, targets)
    assert h.spin_until(lambda: probe.diagnostics().get('commands_rejected') == '2', 10.0)


def test_sim_process_speaks_ros(launch_nodes: Any, rclpy_context: Any) -> None:
    h = rclpy_context
    probe = Probe(h, namespace='/robot')
    graph = launch_nodes([NodeLaunch('myrmex_sim', 'sim', 'sim', ('sim.yaml',),
                                     {'real_time': True, 'real_time_factor': 2.0,
                                      'use_sim_time': True})],
                         '/robot', wait_topics=['joint_states', 'imu/data_raw', 'imu/mag'])
    wanted = ['joint_states', 'imu/data_raw', 'imu/mag', 'sim/ground_truth',
              'sim/foot_contacts', '/clock']
    assert h.spin_until(lambda: all(t in probe.last for t in wanted), 20.0), probe.count
    js = probe.last['joint_states']
    assert list(js.name) == list(JOINT_NAMES)
    q = np.array(js.position)
    imu = probe.last['imu/data_raw']
    assert imu.orientation_covariance[0] == -1.0
    assert imu.header.frame_id == 'imu_link'
    assert imu.linear_acceleration.z == pytest.approx(9.81, abs=0.2)
    assert 1e-5 < math.hypot(probe.last['imu/mag'].magnetic_field.x,
                             probe.last['imu/mag'].magnetic_field.y) < 1e-4
    assert probe.last['sim/ground_truth'].child_frame_id == 'base_link'
    assert list(probe.last['sim/foot_contacts'].name) == [f'leg{i}_foot' for i in range(1, 7)]
    # Joint commands in, joint states out.
    target = q.copy()
    j = JOINT_NAMES.index('leg2_thigh')
    target[j] += 0.2

    def moved() -> bool:
        probe.command(target)
        return abs(probe.last['joint_states'].position[j] - target[j]) < 0.01

    assert h.spin_until(moved, 20.0)
    t0 = probe.clock()
    h.spin_for(1.0)
    assert probe.clock() > t0                          # /clock advances
    graph.check()


def _lockstep_run(harness: Any, delay: float) -> list[tuple[int, tuple[float, ...]]]:
    """Run 1.5 s in lockstep with a controller that answers each tick after ``delay`` s."""
    import time

    node = _sim_node(harness, lockstep=True, lockstep_period=0.075, lockstep_timeout=30.0,
                     seed=5)
    probe = Probe(harness)
    q0 = load_robot_info().q_stand.copy()
    j = JOINT_NAMES.index('leg2_thigh')
    answered = {'ns': -1}
    truth: list[tuple[int, tuple[float, ...]]] = []

    def on_clock(msg: Clock) -> None:
        ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        if ns % 75_000_000 or ns <= answered['ns']:
            return
        time.sleep(delay * ((ns // 75_000_000) % 3))          # uneven controller timing
        q = q0.copy()
        q[j] += 0.3 * math.sin(ns * 1e-9 * 4.0)
        probe.command(q, stamp_ns=ns)
        answered['ns'] = ns

    def on_truth(msg: Odometry) -> None:
        p = msg.pose.pose.position
        truth.append((msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec,
                      (p.x, p.y, p.z)))

    probe.node.create_subscription(Clock, '/clock', on_clock, QoSProfile(depth=10))
    probe.node.create_subscription(Odometry, 'sim/ground_truth', on_truth,
                                   QoSProfile(depth=1000))
    assert harness.spin_until(lambda: node._sim.t_ns >= 1_500_000_000, 60.0)
    assert node._gate is not None and node._gate.timeouts == 0
    harness.executor.remove_node(node)
    harness._nodes.remove(node)
    node.destroy_node()
    return truth


def test_lockstep_results_do_not_depend_on_timing(ros_domain: int) -> None:
    from support.ros import RclpyHarness

    runs = []
    for delay in (0.0, 0.02):
        harness = RclpyHarness(ros_domain)
        try:
            runs.append(dict(_lockstep_run(harness, delay)))
        finally:
            harness.close()
    stamps = sorted(set(runs[0]) & set(runs[1]))
    assert len(stamps) > 100
    assert [runs[0][s] for s in stamps] == [runs[1][s] for s in stamps]
    moved = np.ptp([runs[0][s][1] for s in stamps])
    assert moved > 0.0                                      # the commands did something


@pytest.mark.parametrize('scenario', [s for s in SCENARIOS if s != 'flat'])
def test_every_scenario_runs_in_the_node(rclpy_context: Any, scenario: str) -> None:
    h = rclpy_context
    node = _sim_node(h, scenario=scenario)
    probe = Probe(h)

    def stamped_after(seconds: float) -> bool:
        msg = probe.last.get('joint_states')
        return msg is not None and msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 \
            >= seconds

    assert h.spin_until(lambda: stamped_after(0.2) and 'sim/ground_truth' in probe.last
                        and 'sim/foot_contacts' in probe.last, 30.0)
    assert node._sim.config.scenario == scenario
    assert np.all(np.isfinite(probe.last['joint_states'].position))
    # The robot stands in every world: upright, its body above the ground it stands on, and
    # at least three feet carrying its 3.604 kg (35.3 N).
    pose = probe.last['sim/ground_truth'].pose.pose
    q = pose.orientation
    tilt = 2.0 * math.asin(min(1.0, math.hypot(q.x, q.y)))
    assert tilt < math.radians(45.0), f'{scenario}: body tilted {math.degrees(tilt):.1f} deg'
    forces = np.array(probe.last['sim/foot_contacts'].effort)
    assert np.count_nonzero(forces > 1.0) >= 3, f'{scenario}: contact forces {forces}'
    assert 0.5 * 35.3 < forces.sum() < 3.0 * 35.3, f'{scenario}: contact forces {forces}'


def test_bus_emulation_in_the_node(rclpy_context: Any) -> None:
    h = rclpy_context
    node = _sim_node(h, bus_emulation=True, lockstep=True, lockstep_period=0.075,
                     lockstep_timeout=30.0)
    probe = Probe(h)
    q = load_robot_info().q_stand.copy()
    j = JOINT_NAMES.index('leg6_tibia')                  # the last servo of each bus pass
    q[j] += 0.05
    assert node._sim.bus is not None
    probe.command(q, stamp_ns=0)
    assert h.spin_until(lambda: node._sim.t_ns == 75_000_000, 10.0)

    def stamp_ns(msg: Any) -> int:
        return -1 if msg is None else msg.header.stamp.sec * 1_000_000_000 + \
            msg.header.stamp.nanosec

    # The last joint_states before the stop (70 ms) may still be on its way to the probe.
    assert h.spin_until(lambda: stamp_ns(probe.last.get('joint_states')) == 70_000_000, 10.0)
    # The read-back of the last servo lags: its frame ends at 72.2 ms, after it began moving.
    js = probe.last['joint_states']
    assert js.position[j] < q[j] - 0.04
    probe.command(q, stamp_ns=75_000_000)
    probe_t = 150_000_000
    assert h.spin_until(lambda: node._sim.t_ns == probe_t, 10.0)
    h.spin_for(0.3)
    js = probe.last['joint_states']
    stamp = js.header.stamp.sec * 1_000_000_000 + js.header.stamp.nanosec
    assert stamp == probe_t
    # one pass later the read-back shows the move (a stance joint: the other feet resist)
    assert js.position[j] - (q[j] - 0.05) > 0.03


def test_executable_exits_non_zero_on_a_bad_parameter(ros_domain: int) -> None:
    import os
    from pathlib import Path
    import subprocess

    exe = (Path(__file__).resolve().parents[2] / 'ros2_ws' / 'install' / 'myrmex_sim' / 'lib'
           / 'myrmex_sim' / 'sim')
    env = {**os.environ, 'ROS_DOMAIN_ID': str(ros_domain)}
    done = subprocess.run([str(exe), '--ros-args', '-p', 'imu_rate:=300'], env=env,
                          capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 1
    assert 'cannot start: invalid parameters: imu_rate: 300 Hz must divide physics_rate' in (
        done.stderr + done.stdout)


def test_serialized_messages_match_rclpy_serialization() -> None:
    from array import array

    from rclpy.serialization import deserialize_message, serialize_message

    from myrmex_sim.nodes.cdr import SerializedMessage

    def reference(values: list[float]) -> Odometry:
        msg = Odometry(child_frame_id='base_link')
        msg.header.frame_id = 'world'
        msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345_000_000
        msg.pose.covariance[0] = 0.5
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        p.x, p.y, p.z = values[:3]
        o.x, o.y, o.z, o.w = values[3:7]
        msg.twist.twist.angular.z = values[7]
        return msg

    def store(m: Odometry, v: list[float]) -> None:
        m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z = v[:3]
        o = m.pose.pose.orientation
        o.x, o.y, o.z, o.w = v[3:]

    template = SerializedMessage(reference([0.0] * 8), [
        (7, store), (1, lambda m, v: setattr(m.twist.twist.angular, 'z', v[0]))])
    values = [0.1, -0.2, 0.3, 0.0, 0.0, 0.6, 0.8, -1.5]
    data = template.bytes(12, 345_000_000, values[:7], values[7:])
    # Same length and fields as rclpy's own serialization (whose padding bytes are arbitrary).
    assert len(data) == len(serialize_message(reference(values)))
    assert deserialize_message(data, Odometry) == reference(values)

    names = [f'leg{i}_foot' for i in range(1, 7)]
    contacts = SerializedMessage(JointState(name=names), [
        (6, lambda m, v: setattr(m, 'effort', array('d', v)))])
    decoded = deserialize_message(contacts.bytes(3, 7, [1.0, 2.0, 0.0, 4.5, 5.0, 6.0]),
                                  JointState)
    assert (decoded.header.stamp.sec, decoded.header.stamp.nanosec) == (3, 7)
    assert list(decoded.name) == names and list(decoded.position) == []
    assert list(decoded.effort) == [1.0, 2.0, 0.0, 4.5, 5.0, 6.0]
