"""``imu_fusion``: rclpy adapter over :class:`myrmex_control.fusion.MahonyFilter`.

Subscribes ``imu/data_raw`` (sensor_msgs/Imu, no orientation) and ``imu/mag``
(sensor_msgs/MagneticField), both with the sensor-data QoS (best effort, volatile) and a
history of 200 samples (2 s) instead of 5. Publishes ``imu/data``
(sensor_msgs/Imu: the raw message with ``orientation`` = ``q_world_imu`` in ENU,
``orientation_covariance`` filled, ``angular_velocity`` bias-corrected) for every accepted
raw sample, with the raw sample's header, and ``/diagnostics`` every ``diagnostics_period``.

Time steps come from the samples' header stamps (the sensor's clock, sim time in sim), so the
filter is independent of message delivery jitter. The latest ``imu/mag`` sample is used if its
stamp is within ``mag_timeout`` of the raw sample's. Rejected samples (non-finite gyro,
out-of-order or repeated stamps) are dropped, counted in the diagnostics and logged with a
throttle.
"""

from __future__ import annotations

import math
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu, MagneticField
from std_msgs.msg import Header

from myrmex_control.errors import FusionInputError
from myrmex_control.fusion import MahonyFilter, orientation_covariance
from myrmex_control.fusion_params import TABLE, config_from_params
from myrmex_kinematics.quaternion import quat_to_euler
from myrmex_ros_util.params import ParameterConfigError
from myrmex_ros_util.spinning import run_node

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
        self._last_stamp: float | None = None
        self._mag: np.ndarray | None = None
        self._mag_stamp = -math.inf
        self._last_rx_ns: int | None = None
        self._counts = {'published': 0, 'rejected': 0, 'accel_skipped': 0, 'mag_skipped': 0,
                        'reinitialized': 0}
        self._last_reject = ''

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._pub = self.create_publisher(Imu, 'imu/data', reliable)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', reliable)
        # The sensor-data profile (best effort, volatile) with a deeper history: a process
        # starved of CPU for a moment must not lose gyro samples, which nothing can replace.
        sensor = QoSProfile(depth=SENSOR_DEPTH, reliability=qos_profile_sensor_data.reliability,
                            durability=qos_profile_sensor_data.durability,
                            history=qos_profile_sensor_data.history)
        self.create_subscription(Imu, 'imu/data_raw', self._on_raw, sensor)
        self.create_subscription(MagneticField, 'imu/mag', self._on_mag, sensor)
        self.create_timer(float(self._params['diagnostics_period']), self._on_diagnostics)
        self.get_logger().info(
            f'imu_fusion: Mahony kp {self._params["kp"]}, ki {self._params["ki"]}, '
            f'magnetometer {"on" if self._params["use_mag"] else "off"}')

    def _on_params(self, values: Any) -> None:
        self._filter.config = config_from_params(values)

    def _on_mag(self, msg: MagneticField) -> None:
        f = msg.magnetic_field
        self._mag = np.array([f.x, f.y, f.z], dtype=float)
        self._mag_stamp = _stamp_s(msg.header)

    def _reject(self, reason: str) -> None:
        self._counts['rejected'] += 1
        self._last_reject = reason
        self.get_logger().warning(f'imu/data_raw sample rejected: {reason}',
                                  throttle_duration_sec=2.0)

    def _on_raw(self, msg: Imu) -> None:
        self._last_rx_ns = self.get_clock().now().nanoseconds
        stamp = _stamp_s(msg.header)
        if self._last_stamp is not None and stamp <= self._last_stamp:
            self._reject(f'stamp {stamp:.6f} s not after the previous {self._last_stamp:.6f} s')
            return
        dt = NOMINAL_DT if self._last_stamp is None else stamp - self._last_stamp
        g, a = msg.angular_velocity, msg.linear_acceleration
        mag = None
        if (self._params['use_mag'] and self._mag is not None
                and abs(stamp - self._mag_stamp) <= float(self._params['mag_timeout'])):
            mag = self._mag
        try:
            q = self._filter.update([g.x, g.y, g.z], [a.x, a.y, a.z], mag, dt)
        except FusionInputError as exc:
            self._reject(str(exc))
            return
        self._last_stamp = stamp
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

    def _on_diagnostics(self) -> None:
        now = self.get_clock().now()
        timeout_ns = float(self._params['input_timeout']) * 1e9
        level, message = DiagnosticStatus.OK, 'ok'
        if self._last_rx_ns is None:
            level, message = DiagnosticStatus.WARN, 'no imu/data_raw received yet'
        elif now.nanoseconds - self._last_rx_ns > timeout_ns:
            age = (now.nanoseconds - self._last_rx_ns) * 1e-9
            level, message = DiagnosticStatus.ERROR, f'imu/data_raw stale: last {age:.2f} s ago'

        elif self._last_reject:
            level, message = DiagnosticStatus.WARN, f'rejected samples; last: {self._last_reject}'
        self._last_reject = ''
        status = DiagnosticStatus(level=level, name='imu_fusion', hardware_id='myrmex',
                                  message=message)
        values = [KeyValue(key=k, value=str(v)) for k, v in self._counts.items()]
        bias = self._filter.bias
        values.append(KeyValue(key='gyro_bias_rad_s',
                               value=f'{bias[0]:.5f} {bias[1]:.5f} {bias[2]:.5f}'))
        if self._filter.q is not None:
            roll, pitch, yaw = (math.degrees(x) for x in quat_to_euler(self._filter.q))
            values.append(KeyValue(key='rpy_deg', value=f'{roll:.2f} {pitch:.2f} {yaw:.2f}'))
        status.values = values
        self._pub_diag.publish(DiagnosticArray(header=Header(stamp=now.to_msg()),
                                               status=[status]))


def main(args: list[str] | None = None) -> int:
    """Run the fusion node until shutdown; returns 1 on a configuration error."""
    return run_node('imu_fusion', ImuFusionNode, (ParameterConfigError,), args)


if __name__ == '__main__':
    sys.exit(main())
