"""``imu_fusion`` over real rclpy: in-process on a private context, and as its executable."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.parameter import Parameter

from myrmex_kinematics.quaternion import quat_from_euler, quat_to_matrix, tilt_between

G = 9.80665
MAG_WORLD = np.array([0.0, 22e-6, -40e-6])


def _imu_msgs(q, n, t0=100.0, rate=100.0, bias=(0.01, -0.02, 0.005), seed=0):
    from sensor_msgs.msg import Imu, MagneticField

    rng = np.random.default_rng(seed)
    R = quat_to_matrix(q)
    out = []
    for k in range(n):
        t = t0 + k / rate
        raw = Imu()
        raw.header.frame_id = 'imu_link'
        raw.header.stamp.sec = int(t)
        raw.header.stamp.nanosec = round((t - int(t)) * 1e9)
        w = np.asarray(bias) + rng.normal(0.0, 0.0066, 3)
        a = R.T @ [0.0, 0.0, G] + rng.normal(0.0, 0.04, 3)
        raw.angular_velocity.x, raw.angular_velocity.y, raw.angular_velocity.z = map(float, w)
        raw.linear_acceleration.x, raw.linear_acceleration.y, raw.linear_acceleration.z = (
            map(float, a))
        raw.orientation_covariance[0] = -1.0
        mag = MagneticField()
        mag.header = raw.header
        m = R.T @ MAG_WORLD
        mag.magnetic_field.x, mag.magnetic_field.y, mag.magnetic_field.z = map(float, m)
        out.append((raw, mag))
    return out


@pytest.fixture
def fusion(rclpy_context):
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu, MagneticField

    from myrmex_control.nodes.fusion_node import ImuFusionNode

    # The samples carry stamps of their own time line (t0 = 100 s), not the node clock's:
    # these tests are about the filter, so the time rule is opened wide
    # (tests/faults/test_time_rule.py tests the rule).
    node = rclpy_context.add(ImuFusionNode(context=rclpy_context.context, parameter_overrides=[
        Parameter('future_tolerance', value=10.0), Parameter('max_age', value=0.0)]))
    probe = rclpy_context.node('fusion_probe')
    received = []
    probe.create_subscription(Imu, 'imu/data', received.append, 10)
    pub_raw = probe.create_publisher(Imu, 'imu/data_raw', qos_profile_sensor_data)
    pub_mag = probe.create_publisher(MagneticField, 'imu/mag', qos_profile_sensor_data)
    assert rclpy_context.spin_until(
        lambda: pub_raw.get_subscription_count() and probe.count_publishers('imu/data'))
    return node, pub_raw, pub_mag, received


def _feed(harness, node, pub_raw, pub_mag, msgs):
    """Publish sample by sample, each after the node handled the previous (best-effort QoS)."""
    for raw, mag in msgs:
        pub_mag.publish(mag)
        handled = node._counts['published'] + node._counts['rejected']
        pub_raw.publish(raw)
        harness.spin_until(
            lambda h=handled: node._counts['published'] + node._counts['rejected'] > h,
            timeout=1.0)


def test_static_tilt_is_estimated_with_covariance(rclpy_context, fusion):
    node, pub_raw, pub_mag, received = fusion
    q_true = quat_from_euler(math.radians(12.0), math.radians(-8.0), math.radians(40.0))
    msgs = _imu_msgs(q_true, 1000)
    _feed(rclpy_context, node, pub_raw, pub_mag, msgs)
    assert rclpy_context.spin_until(lambda: len(received) >= 1000, timeout=10.0)
    last = received[-1]
    q = [last.orientation.x, last.orientation.y, last.orientation.z, last.orientation.w]
    assert math.degrees(tilt_between(q, q_true)) < 0.5
    assert last.header.frame_id == 'imu_link'
    cov = np.reshape(last.orientation_covariance, (3, 3))
    assert cov[0, 0] > 0.0 and cov[1, 1] > 0.0 and cov[2, 2] > 0.0
    assert cov[0, 0] != -1.0


def test_nan_and_out_of_order_samples_are_dropped(rclpy_context, fusion):
    node, pub_raw, pub_mag, received = fusion
    msgs = _imu_msgs(quat_from_euler(0.0, 0.0, 0.0), 20)
    bad = msgs[10][0]
    bad.angular_velocity.x = math.nan
    repeated = msgs[15][0]
    repeated.header.stamp = msgs[14][0].header.stamp
    _feed(rclpy_context, node, pub_raw, pub_mag, msgs)
    rclpy_context.spin_until(lambda: len(received) >= 18, timeout=5.0)
    rclpy_context.spin_for(0.3)
    assert len(received) == 18
    assert all(math.isfinite(m.orientation.w) for m in received)
    assert node._counts['rejected'] == 2


def test_invalid_start_parameters_are_refused(rclpy_context):
    from myrmex_control.nodes.fusion_node import ImuFusionNode
    from myrmex_ros_util.params import ParameterConfigError

    with pytest.raises(ParameterConfigError, match=r'accel_gate_high: 0.05 must be greater'):
        ImuFusionNode(context=rclpy_context.context, parameter_overrides=[
            Parameter('accel_gate_high', value=0.05)])
    with pytest.raises(ParameterConfigError, match=r'kp'):
        ImuFusionNode(context=rclpy_context.context, parameter_overrides=[
            Parameter('kp', value=-1.0)])


def test_runtime_gain_change_is_checked(rclpy_context, fusion):
    node = fusion[0]
    result = node.set_parameters([Parameter('ki', value=0.0)])[0]
    assert result.successful
    assert node._filter.config.ki == 0.0
    result = node.set_parameters([Parameter('accel_gate_low', value=0.5)])[0]
    assert not result.successful
    assert 'accel_gate_high' in result.reason


class _FakeContext:
    def __init__(self, ticks: int) -> None:
        self.ticks = ticks

    def ok(self) -> bool:
        return self.ticks > 0


class _FakeLogger:
    def __init__(self) -> None:
        self.errors: list[str] = []

    def error(self, text, throttle_duration_sec=None) -> None:
        self.errors.append(text)


class _FakeNode:
    def __init__(self, ticks: int) -> None:
        self.context = _FakeContext(ticks)
        self.logger = _FakeLogger()

    def get_logger(self):
        return self.logger


class _FakeExecutor:
    def __init__(self, node, failures) -> None:
        self.node, self.failures, self.removed = node, list(failures), False

    def add_node(self, node) -> None:
        assert node is self.node

    def remove_node(self, node) -> None:
        self.removed = True

    def spin_once(self, timeout_sec=None) -> None:
        self.node.context.ticks -= 1
        if self.failures:
            raise self.failures.pop(0)


def test_resilient_spin_with_a_fake_executor_drops_unconvertible_messages_only():
    # A real executor cannot be made to fail a take on demand; the fakes raise it.
    from myrmex_ros_util.spinning import TAKE_FAILURE, spin

    take = RuntimeError(f"{TAKE_FAILURE} '0' to Python object (#define PYBIND11_...)")
    node = _FakeNode(ticks=5)
    executor = _FakeExecutor(node, [take, take])
    assert spin(node, executor) == 2
    assert executor.removed and len(node.logger.errors) == 2
    assert 'dropped (2 so far)' in node.logger.errors[-1]

    node = _FakeNode(ticks=5)
    executor = _FakeExecutor(node, [RuntimeError('a real bug in a callback')])
    with pytest.raises(RuntimeError, match='a real bug in a callback'):
        spin(node, executor)
    assert executor.removed


def test_spin_returns_when_a_callback_publishes_as_the_context_shuts_down():
    """The race of Ctrl-C or SIGTERM (src/myrmex_kinematics/.../spinning.py): real rclpy, a
    timer callback whose context is shut down before it publishes."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64

    from myrmex_ros_util.spinning import spin

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('shutdown_race', context=context)
    pub = node.create_publisher(Float64, 'shutdown_race', 1)
    published = []

    def on_timer() -> None:
        rclpy.shutdown(context=context)
        pub.publish(Float64(data=1.0))
        published.append(True)

    node.create_timer(0.01, on_timer)
    try:
        assert spin(node, SingleThreadedExecutor(context=context)) == 0
        assert published == []
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
