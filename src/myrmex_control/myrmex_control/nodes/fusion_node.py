"""``imu_fusion``: rclpy adapter over :class:`myrmex_control.fusion.MahonyFilter`.

Subscribes ``imu/data_raw`` (sensor_msgs/Imu, no orientation) and ``imu/mag``
(sensor_msgs/MagneticField), both with the sensor-data QoS (best effort, volatile) and a
history of 200 samples (2 s) instead of 5. Publishes ``imu/data``
(sensor_msgs/Imu: the raw message with ``orientation`` = ``q_world_imu`` in ENU,
``orientation_covariance`` filled, ``angular_velocity`` bias-corrected) for every accepted
raw sample, with the raw sample's header, and ``/diagnostics`` every ``diagnostics_period``.

Time steps come from the samples' header stamps (the sensor's clock, sim time in sim), so the
filter is independent of message delivery jitter. The latest ``imu/mag`` sample is used if its
stamp is within ``mag_timeout`` of the raw sample's. Stamps follow the time rule of
:mod:`myrmex_ros_util.stamps`: a sample stamped more than ``future_tolerance`` ahead
of the node clock or more than ``max_age`` behind it, or not after the last accepted one, is
refused and never becomes the reference for the next step. Rejected samples (those, a
non-finite gyro, a rate beyond ``max_rate``) are dropped, counted in the diagnostics and
logged with a throttle.

Diagnostics (checked every 0.1 s wall, published on change): ERROR when no sample was
accepted for ``input_timeout`` (node clock) or every sample of the last second was refused,
WARN when some were, OK otherwise.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu, MagneticField

from myrmex_control.errors import FusionInputError
from myrmex_control.fusion import MahonyFilter, orientation_covariance
from myrmex_control.fusion_params import TABLE, config_from_params
from myrmex_kinematics.quaternion import quat_to_euler
from myrmex_ros_util.diagnostics import DiagnosticsReporter, Status, input_status
from myrmex_ros_util.health import ERROR, OK, WARN, WindowedRate
from myrmex_ros_util.params import ParameterConfigError
from myrmex_ros_util.spinning import run_node
from myrmex_ros_util.stamps import StampGate

NOMINAL_DT = 0.01  # s, the IMU board's 100 Hz; used only for the very first sample
SENSOR_DEPTH = 200  # samples kept for the callback: 2 s at 100 Hz


def _stamp_s(header: Any) -> float:
    return float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)


class ImuFusionNode(Node):
    """Attitude estimation node: ``imu/data_raw`` + ``imu/mag`` -> ``imu/data``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('imu_fusion', **kwargs)
        self._params = TABLE.declare(self, on_change=self._on_params)
        self._filter = MahonyFilter(config_from_params(self._params.values))
        self._gate = StampGate(float(self._params['future_tolerance']),
                               float(self._params['max_age']), ordered=True)
        self._mag: np.ndarray | None = None
        self._mag_stamp = -math.inf
        self._last_ok_ns: int | None = None
        self._counts = {'published': 0, 'rejected': 0, 'accel_skipped': 0, 'mag_skipped': 0,
                        'reinitialized': 0}
        self._last_reject = ''
        self._window = WindowedRate(1.0)

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._pub = self.create_publisher(Imu, 'imu/data', reliable)
        # The sensor-data profile (best effort, volatile) with a deeper history: a process
        # starved of CPU for a moment must not lose gyro samples, which nothing can replace.
        sensor = QoSProfile(depth=SENSOR_DEPTH, reliability=qos_profile_sensor_data.reliability,
                            durability=qos_profile_sensor_data.durability,
                            history=qos_profile_sensor_data.history)
        self.create_subscription(Imu, 'imu/data_raw', self._on_raw, sensor)
        self.create_subscription(MagneticField, 'imu/mag', self._on_mag, sensor)
        self._diagnostics = DiagnosticsReporter(self, 'imu_fusion', 'myrmex', self._status,
                                                float(self._params['diagnostics_period']))
        self.get_logger().info(
            f'imu_fusion: Mahony kp {self._params["kp"]}, ki {self._params["ki"]}, '
            f'magnetometer {"on" if self._params["use_mag"] else "off"}')

    def _on_params(self, values: Any) -> None:
        self._filter.config = config_from_params(values)
        self._gate.future_tolerance = float(values['future_tolerance'])
        self._gate.max_age = float(values['max_age'])

    def _on_mag(self, msg: MagneticField) -> None:
        stamp = _stamp_s(msg.header)
        now = self.get_clock().now().nanoseconds * 1e-9
        if not (now - float(self._params['max_age']) <= stamp
                <= now + float(self._params['future_tolerance'])):
            self.get_logger().warning(f'imu/mag sample refused: stamp {stamp:.6f} s, clock '
                                      f'{now:.6f} s', throttle_duration_sec=2.0)
            return
        f = msg.magnetic_field
        self._mag = np.array([f.x, f.y, f.z], dtype=float)
        self._mag_stamp = stamp

    def _reject(self, reason: str) -> None:
        self._counts['rejected'] += 1
        self._last_reject = reason
        self._window.add(time.monotonic(), bad=1)
        self.get_logger().warning(f'imu/data_raw sample rejected: {reason}',
                                  throttle_duration_sec=2.0)

    def _on_raw(self, msg: Imu) -> None:
        now_ns = self.get_clock().now().nanoseconds
        stamp = _stamp_s(msg.header)
        previous = self._gate.last
        reason = self._gate.check(stamp, now_ns * 1e-9)
        if reason:
            self._reject(reason)
            return
        dt = NOMINAL_DT if self._gate.step is None else self._gate.step
        g, a = msg.angular_velocity, msg.linear_acceleration
        mag = None
        if (self._params['use_mag'] and self._mag is not None
                and abs(stamp - self._mag_stamp) <= float(self._params['mag_timeout'])):
            mag = self._mag
        try:
            q = self._filter.update([g.x, g.y, g.z], [a.x, a.y, a.z], mag, dt)
        except FusionInputError as exc:
            self._gate.last = previous  # a refused sample is no reference either
            self._reject(str(exc))
            return
        self._last_ok_ns = now_ns
        self._window.add(time.monotonic(), good=1)
        status = self._filter.status
        if status.accel_rejected:
            self._counts['accel_skipped'] += 1
            self.get_logger().warning('accelerometer sample not finite: gyro only',
                                      throttle_duration_sec=2.0)
        if status.mag_rejected:
            self._counts['mag_skipped'] += 1
        if status.reinitialized:
            self._counts['reinitialized'] += 1

        out = Imu()
        out.header = msg.header
        out.orientation.x, out.orientation.y, out.orientation.z, out.orientation.w = (
            float(x) for x in q)
        out.orientation_covariance = orientation_covariance(
            status, mag is not None, float(self._params['orientation_stddev']),
            float(self._params['yaw_stddev']), float(self._params['yaw_stddev_without_mag']))
        w = self._filter.corrected_rate([g.x, g.y, g.z])
        out.angular_velocity.x, out.angular_velocity.y, out.angular_velocity.z = (
            float(x) for x in w)
        out.angular_velocity_covariance = msg.angular_velocity_covariance
        out.linear_acceleration = msg.linear_acceleration
        out.linear_acceleration_covariance = msg.linear_acceleration_covariance
        self._pub.publish(out)
        self._counts['published'] += 1

    def _status(self, now_ns: int) -> Status:
        good, bad = self._window.counts(time.monotonic())
        level, message = input_status(now_ns, self._last_ok_ns,
                                      float(self._params['input_timeout']), 'imu/data_raw')
        if level != OK:  # none accepted yet, or none for input_timeout: not publishing
            if bad:
                level = ERROR
                message += f'; last refused: {self._last_reject}'
        elif bad:
            level = ERROR if not good else WARN
            message = f'{bad} of {good + bad} samples refused in 1 s; last: {self._last_reject}'
        values: dict[str, object] = dict(self._counts)
        values['refused_last_1s'] = bad
        bias = self._filter.bias
        values['gyro_bias_rad_s'] = f'{bias[0]:.5f} {bias[1]:.5f} {bias[2]:.5f}'
        if self._filter.q is not None:
            roll, pitch, yaw = (math.degrees(x) for x in quat_to_euler(self._filter.q))
            values['rpy_deg'] = f'{roll:.2f} {pitch:.2f} {yaw:.2f}'
        return level, message, values


def main(args: list[str] | None = None) -> int:
    """Run the fusion node until shutdown; returns 1 on a configuration error."""
    return run_node('imu_fusion', ImuFusionNode, (ParameterConfigError,), args)


if __name__ == '__main__':
    sys.exit(main())
