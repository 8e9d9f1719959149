"""Offline re-run regression: a bag recorded live from the posture controller is reproduced.

The controller runs as a process; this test plays the robot (IMU attitude, a servo mirror
that echoes joint_commands as joint_states, gait inputs), changes a gain at runtime through
the parameter service, and records everything with ``myrmex_bag record``. The re-run of
the controller core over that bag must give the recorded joint_commands to 1e-9.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
import math
import os
from pathlib import Path
import signal
import subprocess
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, TwistStamped
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Imu, JointState

from myrmex_bag.errors import BagError
from myrmex_bringup.graph import NodeLaunch
from myrmex_bringup.launcher import find_executable
from myrmex_control.posture_attitude import roll_pitch_to_quat
from myrmex_control.posture_types import JOINT_NAMES
from myrmex_control.rerun import rerun_bag
from myrmex_kinematics import load_model

pytestmark = pytest.mark.integration

#: Ticks on new inputs before and after the runtime gain change (about 1 s each at 75 ms).
LIVE_TICKS = 12


def record_controller_run(rclpy_context: Any, launch_nodes: Any, bag: Path,
                          door: bool = False) -> None:
    """Record a controller run; with ``door`` the references make the door act: a
    ``body_pose`` 10 m high, then tilted beyond ``pose_max_tilt``, with a quaternion of norm
    1.004 (normalised, then clamped), and a swing target for leg 1 far enough to be rate-limited;
    the IMU and joint states then come at 25 Hz and their staleness never holds the
    controller (a loaded machine may leave it a second behind them), so the door decides."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(rclpy_context.domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    exe = str(find_executable('myrmex_bag', 'myrmex_bag', env))
    recorder = subprocess.Popen([exe, 'record', '--all', '-o', str(bag), '--exclude', '^/rosout$'],
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        node = rclpy_context.node('robot_stand_in')
        reliable = QoSProfile(depth=10)
        imu_pub = node.create_publisher(Imu, '/imu/data', reliable)
        js_pub = node.create_publisher(JointState, '/joint_states', reliable)
        swing_pub = node.create_publisher(JointState, '/gait/swing_targets', reliable)
        twist_pub = node.create_publisher(TwistStamped, '/gait/body_twist', reliable)
        pose_pub = node.create_publisher(PoseStamped, '/body_pose', reliable)
        q = list(load_model().q_stand.reshape(18))
        stand = list(q)
        tilt_from: float | None = None

        def on_command(msg: JointState) -> None:
            q[:] = list(msg.position)

        node.create_subscription(JointState, '/joint_commands', on_command, reliable)
        # Ticks that ran on a new IMU sample and new joint_states (not holding on stale
        # inputs, as a starved controller does): the re-run is only sensitive to the gains
        # on those, so each phase lasts until it has enough of them, however slow the machine.
        live = [0]
        last: dict[str, str] = {}

        def on_tick(msg: DiagnosticStatus) -> None:
            stamps = {kv.key: kv.value for kv in msg.values}
            if all(stamps.get(k, 'none') not in ('none', last.get(k)) for k in
                   ('imu', 'joint_states')):
                live[0] += 1
            last.update(stamps)

        node.create_subscription(DiagnosticStatus, '/posture/tick_inputs', on_tick, reliable)

        def publish_inputs() -> None:
            now = node.get_clock().now()
            t = now.nanoseconds * 1e-9
            imu = Imu()
            imu.header.stamp, imu.header.frame_id = now.to_msg(), 'imu_link'
            x, y, z, w = roll_pitch_to_quat(math.radians(3.0) * math.sin(2.0 * t),
                                            math.radians(2.0) * math.cos(1.3 * t))
            imu.orientation.x, imu.orientation.y, imu.orientation.z, imu.orientation.w = x, y, z, w
            imu_pub.publish(imu)
            js = JointState(name=list(JOINT_NAMES), position=[float(v) for v in q])
            js.header.stamp = now.to_msg()
            js_pub.publish(js)

        def publish_gait() -> None:
            now = node.get_clock().now().to_msg()
            swing = JointState()
            swing.header.stamp = now
            if door and int(now.sec * 2 + now.nanosec // 500_000_000) % 2:
                # Leg 1 in swing towards a target 1.2 rad away: more than a tick allows.
                swing.name = list(JOINT_NAMES[:3])
                swing.position = [stand[0], stand[1] + 1.2, stand[2] - 0.8]
            swing_pub.publish(swing)  # else no leg in swing: all six in stance
            if door:
                # First 10 m high (clamped to pose_max_height), then the default height with
                # a 0.3 rad roll (clamped to pose_max_tilt): each reachable once clamped.
                high = tilt_from is None or now.sec + 1e-9 * now.nanosec < tilt_from
                pose = PoseStamped()
                pose.header.stamp, pose.header.frame_id = now, 'base_link'
                pose.pose.position.z = 10.0 if high else math.nan
                x, y, z, w = (1.004 * c for c in roll_pitch_to_quat(0.0 if high else 0.3, 0.0))
                o = pose.pose.orientation
                o.x, o.y, o.z, o.w = x, y, z, w
                pose_pub.publish(pose)
            twist = TwistStamped()
            twist.header.stamp, twist.header.frame_id = now, 'base_link'
            twist.twist.linear.x = 0.01
            twist_pub.publish(twist)

        def recorder_listens() -> bool:
            return all(any(i.node_name == 'bag_recorder' for i in
                           node.get_subscriptions_info_by_topic(t))
                       for t in ('/joint_commands', '/posture/tick_inputs', '/imu/data',
                                 '/parameter_events'))

        # pose_max_tilt 0.1 rad: a clamped roll the body reaches step by step (at 0.35 rad the
        # stance cannot take it in one tick and holds, whatever the clamp).
        never_stale = ({'imu_timeout': 0.0, 'joint_states_timeout': 0.0, 'pose_max_tilt': 0.1}
                       if door else {})
        launch_nodes([NodeLaunch('myrmex_control', 'posture_controller', 'posture_controller',
                                 ('posture_controller.yaml',), never_stale)],
                     wait_topics=['/joint_commands', '/posture/tick_inputs'])
        assert rclpy_context.spin_until(recorder_listens, 30.0)
        node.create_timer(0.04 if door else 0.01, publish_inputs)
        node.create_timer(0.05, publish_gait)
        assert rclpy_context.spin_until(lambda: live[0] >= LIVE_TICKS, 120.0), live
        now = node.get_clock().now().nanoseconds * 1e-9
        tilt_from = now
        client = node.create_client(SetParameters, '/posture_controller/set_parameters')
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(SetParameters.Request(parameters=[Parameter(
            name='k_pitch', value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                 double_value=0.6))]))
        assert rclpy_context.spin_until(future.done, 10.0)
        assert future.result().results[0].successful
        live[0] = 0
        assert rclpy_context.spin_until(lambda: live[0] >= LIVE_TICKS, 120.0), live
    finally:
        recorder.send_signal(signal.SIGINT)
        code = recorder.wait(timeout=30)
        assert recorder.stdout is not None
        assert code == 0, recorder.stdout.read().decode(errors='replace')


@pytest.fixture
def controller_bag(rclpy_context: Any, launch_nodes: Any, tmp_path: Path) -> Path:
    bag = tmp_path / 'controller'
    record_controller_run(rclpy_context, launch_nodes, bag)
    return bag


def test_rerun_reproduces_the_recorded_commands(controller_bag: Path) -> None:
    report = rerun_bag(controller_bag)
    assert report.passed, report.summary()
    assert report.compared >= LIVE_TICKS
    assert report.max_error <= 1e-9
    assert report.parameter_events >= 1  # the k_pitch change was replayed
    assert report.snapshot  # the recorder asked the controller for its parameters
    assert report.unverified == 0

    # The check is sensitive: another gain, or ignoring the runtime change, is caught.
    assert not rerun_bag(controller_bag, overrides={'k_roll': 0.3}).passed
    assert not rerun_bag(controller_bag, overrides={'k_pitch': 0.25}).passed

    cli = subprocess.run([str(find_executable('myrmex_control', 'posture_rerun', os.environ)),
                          str(controller_bag)], capture_output=True, text=True,
                         timeout=120, check=False)
    assert cli.returncode == 0, cli.stdout + cli.stderr
    assert cli.stdout.strip().endswith('PASS')


def test_rerun_replays_the_door(rclpy_context: Any, launch_nodes: Any, tmp_path: Path) -> None:
    """The node's reference clamps, quaternion normalisation and rate limit are re-run too."""
    bag = tmp_path / 'door'
    record_controller_run(rclpy_context, launch_nodes, bag, door=True)
    report = rerun_bag(bag)
    assert report.passed, report.summary()
    assert report.compared >= 10
    # Each part of the door decided commands: with another clamp, or another servo speed,
    # the re-run no longer gives the recorded commands.
    assert not rerun_bag(bag, overrides={'pose_max_height': 0.15}).passed
    assert not rerun_bag(bag, overrides={'pose_max_tilt': 0.05}).passed
    model = load_model()
    assert not rerun_bag(bag, model=replace(model, max_joint_speed=3 * model.max_joint_speed)
                         ).passed


def copy_bag(bag: Path, dest: Path, skip_fraction: float = 0.0,
             extra: Sequence[tuple[str, bytes, int]] = (),
             snapshots: Sequence[tuple[int, str, dict[str, Any]]] | None = None) -> Path:
    """A copy of ``bag`` without its first messages (a recorder started late), with the
    ``extra`` ``(topic, data, time)`` messages written in among them and ``snapshots``
    ``(time, node, values)`` instead of the bag's if given."""
    from myrmex_bag.reader import BagReader
    from myrmex_bag.writer import BagWriter

    reader = BagReader(bag)
    messages = list(reader.messages())
    cut = messages[int(len(messages) * skip_fraction)].log_time_ns
    kept = [(m.log_time_ns, m.topic, m.data, m.publish_time_ns, m.sequence)
            for m in messages if m.log_time_ns >= cut]
    kept += [(t, topic, data, t, 0) for topic, data, t in extra]
    with BagWriter(dest) as writer:
        for info in reader.topics.values():
            writer.add_topic(info.name, info.type, info.offered_qos_profiles,
                             info.type_description_hash)
        for t, node, values in (reader.parameter_snapshots() if snapshots is None
                                else snapshots):
            writer.add_parameters(node, values, t)
        for log_time, topic, data, publish_time, sequence in sorted(kept, key=lambda m: m[0]):
            writer.write(topic, data, log_time, publish_time, sequence)
    return dest


def test_rerun_of_a_bag_that_starts_mid_run(controller_bag: Path, tmp_path: Path) -> None:
    # Cut before the runtime k_pitch change (half-way through the inputs), so that the
    # copied start-up snapshot plus the recorded change still describe the controller.
    report = rerun_bag(copy_bag(controller_bag, tmp_path / 'late', 0.3))
    assert report.passed, report.summary()
    assert report.resynced + report.outside_inputs >= 1 and report.compared >= 3


def parameter_event(time_ns: int, name: str, value: float, declared: bool) -> bytes:
    """A serialized /parameter_events message of the controller, sent at ``time_ns``."""
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.serialization import serialize_message

    parameter = Parameter(name=name, value=ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE, double_value=value))
    event = ParameterEvent(node='/posture_controller')
    (event.new_parameters if declared else event.changed_parameters).append(parameter)
    event.stamp.sec, event.stamp.nanosec = divmod(time_ns, 10**9)
    return bytes(serialize_message(event))


def controller_snapshot(bag: Path) -> tuple[int, dict[str, Any]]:
    from myrmex_bag.reader import BagReader

    (snapshot,) = [(t, v) for t, node, v in BagReader(bag).parameter_snapshots()
                   if node == '/posture_controller']
    return snapshot


def test_a_declaration_older_than_the_snapshot_does_not_undo_it(controller_bag: Path,
                                                                tmp_path: Path) -> None:
    # A /parameter_events declaration states a start-up value: one recorded before the
    # snapshot does not undo the snapshot's value (the bag may have missed a change in
    # between), and it is not a change.
    asked, _ = controller_snapshot(controller_bag)
    declared = copy_bag(controller_bag, tmp_path / 'declared', extra=[
        ('/parameter_events', parameter_event(asked - 1000, 'k_roll', 0.3, True), asked - 1000)])
    report = rerun_bag(declared)
    assert report.passed, report.summary()
    assert report.parameter_events == rerun_bag(controller_bag).parameter_events == 1


def test_a_snapshot_answered_after_a_recorded_change_keeps_it(controller_bag: Path,
                                                              tmp_path: Path) -> None:
    # Under load the recorder may ask for the snapshot only after the runtime k_pitch change;
    # the snapshot then holds the new value, the declarations the start one, and each
    # applies in its place.
    from myrmex_bag.decode import decoder
    from myrmex_bag.reader import BagReader

    reader = BagReader(controller_bag)
    decode = decoder('rcl_interfaces/msg/ParameterEvent')
    (change,) = [m.publish_time_ns for m in reader.messages(['/parameter_events'])
                 if decode(m.data).changed_parameters]
    _, values = controller_snapshot(controller_bag)
    first = next(iter(reader.messages())).log_time_ns - 1000
    late = copy_bag(controller_bag, tmp_path / 'late_snapshot', extra=[
        ('/parameter_events', parameter_event(first, name, float(values[name]), True), first)
        for name in ('k_pitch', 'k_roll')], snapshots=[
        (change + 1_000_000, '/posture_controller', {**values, 'k_pitch': 0.6})])
    report = rerun_bag(late)
    assert report.passed, report.summary()
    assert report.parameter_events == 1


def test_rerun_needs_tick_inputs(tmp_path: Path) -> None:
    from bagdata import serialized

    from myrmex_bag.writer import BagWriter

    with BagWriter(tmp_path / 'plain') as writer:
        writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState', [])
        writer.write('/joint_states', serialized('/joint_states', 0), 1)
    with pytest.raises(BagError, match='no /posture/tick_inputs'):
        rerun_bag(tmp_path / 'plain')
